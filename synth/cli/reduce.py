"""``synth reduce``: finite-order approximations of the delay-maximizing optimal controller."""

from __future__ import annotations

import argparse
import sys

from ..reduce import DEFAULT_BAND, DEFAULT_METHOD, METHODS, reduce_optimal
from ..lti import coeffs_to_lists
from ..plants import DEFAULT_P1, DEFAULT_P2
from ._common import parse_range, print_json


def register(sub) -> None:
    p = sub.add_parser(
        "reduce",
        help="finite-order controllers from the exact delay-maximizing optimal controller",
        description="Build the exact optimal Q of the one-block delay problem at h = h_max - dh, the "
        "controller of eq. (2) with a roll-off, and rational approximations of every requested order; "
        "analyse each exactly (controller stability, delay margin, stability intervals, ||S||_inf).",
    )
    p.add_argument("--z", type=float, default=1.281, help="right-half-plane zero (default 1.281)")
    p.add_argument("--p1", type=float, default=DEFAULT_P1, help=f"first unstable pole (default {DEFAULT_P1:g})")
    p.add_argument("--p2", type=float, default=DEFAULT_P2, help=f"second unstable pole (default {DEFAULT_P2:g})")
    p.add_argument("--ko", type=float, default=1.0, help="plant gain (controllers are for this ko)")
    p.add_argument("--orders", default="1:13", help="orders, '1:13' (inclusive) or '3,5,13'")
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD, help=f"reduction (default {DEFAULT_METHOD})")
    p.add_argument("--h", type=float, help="design delay (default h_max - dh)")
    p.add_argument("--dh", type=float, default=1e-3, help="distance below h_max (default 1e-3 s)")
    p.add_argument("--level", type=float, default=1.0, help="level of h_max (default 1)")
    p.add_argument("--tau", type=float, default=1e-3, help="roll-off 1/(tau s+1)^2 of the target (default 1e-3)")
    p.add_argument("--band", default=f"{DEFAULT_BAND[0]:g}:{DEFAULT_BAND[1]:g}", help="fit band W_LO:W_HI (rad/s)")
    p.add_argument("--s-max", type=float, default=100.0, help="||S|| bound of the gain tuning (default 100)")
    p.add_argument("--no-tune", action="store_true", help="skip the gain tuning")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="Bode plot (PNG) of the highest- and 3rd-order controllers")
    p.set_defaults(func=run)


def _fmt(x: float, d: int = 4) -> str:
    return "inf" if x == float("inf") else f"{x:.{d}g}"


def run(args: argparse.Namespace) -> int:
    band = parse_range(args.band, "--band")
    say = (lambda m: None) if args.json else (lambda m: sys.stderr.write(f"[reduce] {m}\n"))
    res = reduce_optimal(args.z, args.orders, args.method, p1=args.p1, p2=args.p2, ko=args.ko, h=args.h,
                         dh=args.dh, level=args.level, tau=args.tau, band=band, tune=not args.no_tune,
                         s_max=args.s_max, progress=say)
    opt = res.optimal
    if args.plot:
        from ..report.reduce_section import bode_figure

        fig = bode_figure(res)
        fig.savefig(args.plot, dpi=120)
    if args.json:
        entries = []
        for e in res.entries:
            d = {"order": e.order, "status": e.status, "ko": e.ko, "delay_margin": e.delay_margin,
                 "peak_sensitivity": e.peak_sensitivity, "stable": e.stable, "stable_at_zero": e.stable_at_zero,
                 "intervals": [list(iv) for iv in e.intervals], "fit_error": e.fit_error}
            if e.controller is not None:
                d.update(coeffs_to_lists(e.controller))
            if e.tuned is not None:
                t = e.tuned
                d["tuned"] = {"gain": t.gain, "delay_margin": t.delay_margin, "peak_sensitivity": t.peak_sensitivity,
                              "stable": t.stable, "intervals": [list(iv) for iv in t.intervals],
                              **coeffs_to_lists(t.controller)}
            entries.append(d)
        print_json({"status": res.status, "z": args.z, "p1": args.p1, "p2": args.p2, "ko": args.ko,
                    "method": res.method, "h": opt.h, "dh": opt.dh, "h_max": opt.h_max, "level": opt.level,
                    "gamma_h": opt.gamma, "tau": res.tau, "band": list(res.band),
                    "rolled_off_level": res.rolled_off_level, "allpass_residual": opt.allpass_residual(),
                    "entries": entries})
        return 0
    print(f"z = {args.z:g}: h_max({opt.level:g}) = {opt.h_max:.6f} s, design h = {opt.h:.6f} s (dh = {opt.dh:g}), "
          f"gamma_h = {opt.gamma:.6f}, all-pass residual {opt.allpass_residual():.1e}")
    print(f"target C_opt/(tau s+1)^2, tau = {res.tau:g}: level ||R - e^-hs N Q|| = {res.rolled_off_level:.4f}; "
          f"method {res.method}, band {res.band[0]:g}..{res.band[1]:g} rad/s")
    print(f"{'order':>5} {'C stable':>8} {'fit err':>9} {'DM':>8} {'||S||':>9}  {'stable delay intervals':<28}"
          f" {'gain':>6} {'DM tuned':>8} {'||S|| tuned':>11}")
    for e in res.entries:
        iv = ", ".join(f"({a:.4f}, {b:.4f})" for a, b in e.intervals) or "-"
        t = e.tuned
        tail = f" {t.gain:6.3f} {_fmt(t.delay_margin):>8} {_fmt(t.peak_sensitivity):>11}" if t else ""
        print(f"{e.order:>5} {str(e.stable):>8} {_fmt(e.fit_error, 3):>9} {_fmt(e.delay_margin):>8} "
              f"{_fmt(e.peak_sensitivity):>9}  {iv:<28}{tail}")
    best = res.best(5)
    if best is not None:
        print(f"best stable controller of order <= 5: order {best.order} ({best.method}), delay margin "
              f"{best.delay_margin:.4f} s, ||S|| = {_fmt(best.peak_sensitivity)}")
    return 0
