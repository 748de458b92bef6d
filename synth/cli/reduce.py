"""``synth reduce``: finite-order approximations of the delay-maximizing optimal controller."""

from __future__ import annotations

import argparse
import math

from ..errors import SynthError
from ..plants import DEFAULT_P1, DEFAULT_P2
from ..progress import silent, stderr_progress
from ..reduce import DEFAULT_BAND, DEFAULT_METHOD, METHODS, reduce_optimal
from ._common import (
    EXIT_OK,
    EXIT_PARTIAL,
    EXIT_STATUS_HELP,
    POSITIVE,
    check_outputs,
    emit,
    finite_float,
    output_options,
    parse_range,
    print_json,
)

#: Highest controller order ``--orders`` accepts.
MAX_ORDER = 60



def register(sub) -> None:
    p = sub.add_parser(
        "reduce",
        help="finite-order controllers from the exact delay-maximizing optimal controller",
        description="Build the exact optimal Q of the one-block delay problem at h = h_max - dh, the "
        "controller of eq. (2) with a roll-off, and rational approximations of every requested order; "
        "analyse each exactly (controller stability, delay margin, stability intervals, ||S||_inf).",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(plot=True, plot_help="Bode plot of the highest- and 3rd-order controllers "
                                "(PNG, PDF, SVG, ...)")],
    )
    p.add_argument("--z", type=POSITIVE, default=1.281, help="right-half-plane zero (default 1.281)")
    p.add_argument("--p1", type=POSITIVE, default=DEFAULT_P1, help=f"first unstable pole (default {DEFAULT_P1:g})")
    p.add_argument("--p2", type=POSITIVE, default=DEFAULT_P2, help=f"second unstable pole (default {DEFAULT_P2:g})")
    p.add_argument("--ko", type=finite_float(), default=1.0, help="plant gain (controllers are for this ko)")
    p.add_argument("--orders", default="1:13", help=f"orders, '1:13' (inclusive) or '3,5,13', each 1 to {MAX_ORDER}")
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD, help=f"reduction (default {DEFAULT_METHOD})")
    p.add_argument("--h", type=POSITIVE, help="design delay (default h_max - dh)")
    p.add_argument("--dh", type=POSITIVE, default=1e-3, help="distance below h_max (default 1e-3 s)")
    p.add_argument("--level", type=POSITIVE, default=1.0, help="level of h_max (default 1)")
    p.add_argument("--tau", type=POSITIVE, default=1e-3, help="roll-off 1/(tau s+1)^2 of the target (default 1e-3)")
    p.add_argument("--band", default=f"{DEFAULT_BAND[0]:g}:{DEFAULT_BAND[1]:g}", help="fit band W_LO:W_HI (rad/s)")
    p.add_argument("--max-sensitivity", type=finite_float(1.0), default=100.0, metavar="M",
                   help="bound M on ||S||_inf of the gain tuning, >= 1 (default 100)")
    # the former name of --max-sensitivity, kept working but no longer listed
    p.add_argument("--s-max", dest="max_sensitivity", type=finite_float(1.0), default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)
    p.add_argument("--no-tune", action="store_true", help="skip the gain tuning")
    p.set_defaults(func=run)


def _fmt(x: float, d: int = 4) -> str:
    return "inf" if x == float("inf") else f"{x:.{d}g}"


def parse_order_list(text: str) -> list[int]:
    """Parse ``--orders`` (``"1:13"`` inclusive or ``"3,5,13"``) into orders 1 to :data:`MAX_ORDER`.

    Parameters
    ----------
    text : str
        The flag's value.

    Returns
    -------
    list of int

    Raises
    ------
    SynthError
        On a malformed value or an order outside ``[1, MAX_ORDER]``.
    """
    t = text.strip()
    try:
        if ":" in t:
            ends = [int(x) for x in t.split(":")]
            if len(ends) != 2:
                raise ValueError(text)
        else:
            ends = [int(x) for x in t.replace(",", " ").split()]
    except ValueError:
        raise SynthError(f"--orders must look like 1:13 or 3,5,13 (integers), got {text!r}") from None
    if not ends:
        raise SynthError("--orders is empty")
    if ":" in t and ends[0] > ends[1]:
        raise SynthError(f"--orders {text}: START must not exceed STOP")
    if min(ends) < 1 or max(ends) > MAX_ORDER:
        raise SynthError(f"--orders {text}: every order must be 1 to {MAX_ORDER}")
    return list(range(ends[0], ends[1] + 1)) if ":" in t else ends


def _check_design_delay(args: argparse.Namespace) -> None:
    """Refuse a design delay ``--h`` (or ``h_max - dh``) outside ``(0, h_max(level))``."""
    from ..strong import strong_problem

    res = strong_problem(args.z, args.p1, args.p2, ko=args.ko).h_max(args.level)
    if not (res.h_max > 0 and math.isfinite(res.h_max)):
        return  # reduce_optimal reports why no h_max exists
    if args.h is not None and args.h >= res.h_max:
        raise SynthError(f"--h {args.h:g} s is not below h_max = {res.h_max:.6g} s at level {args.level:g}: "
                         "no controller of the construction exists there")
    if args.h is None and args.dh >= res.h_max:
        raise SynthError(f"--dh {args.dh:g} s is not below h_max = {res.h_max:.6g} s at level {args.level:g}")


def run(args: argparse.Namespace) -> int:
    check_outputs(args)
    orders = parse_order_list(args.orders)
    band = parse_range(args.band, "--band")
    if band[0] <= 0:
        raise SynthError(f"--band {args.band}: frequencies must be positive")
    if not args.p1 < args.p2:
        raise SynthError(f"--p1 must be below --p2, got p1 = {args.p1:g}, p2 = {args.p2:g}")
    if args.ko == 0:
        raise SynthError("--ko must be nonzero")
    _check_design_delay(args)
    say = silent if (args.json or args.quiet) else stderr_progress("reduce")
    res = reduce_optimal(args.z, orders, args.method, p1=args.p1, p2=args.p2, ko=args.ko, h=args.h,
                         dh=args.dh, level=args.level, tau=args.tau, band=band, tune=not args.no_tune,
                         s_max=args.max_sensitivity, progress=say)
    opt = res.optimal
    if args.plot:
        from ..report.reduce_section import bode_figure

        fig = bode_figure(res)
        fig.savefig(args.plot, dpi=120)
        say(f"wrote {args.plot}")
    if args.json:
        keys = ("order", "status", "ko", "controller", "controller_stable", "delay_margin", "peak_sensitivity",
                "stable", "stable_at_zero", "intervals", "fit_error")
        entries = []
        for e in res.entries:
            d = {k: v for k, v in e.to_dict().items() if k in keys}
            if e.tuned is not None:
                t = e.tuned.to_dict()
                d["tuned"] = {k: t[k] for k in ("gain", "controller", "controller_stable", "delay_margin",
                                                "peak_sensitivity", "stable", "intervals")}
            entries.append(d)
        print_json({"status": res.status, "z": args.z, "p1": args.p1, "p2": args.p2, "ko": args.ko,
                    "method": res.method, "h": opt.h, "dh": opt.dh, "h_max": opt.h_max, "level": opt.level,
                    "gamma_h": opt.gamma, "tau": res.tau, "band": list(res.band),
                    "rolled_off_level": res.rolled_off_level, "allpass_residual": opt.allpass_residual(),
                    "entries": entries}, args)
        return _status(res)
    lines = []
    lines.append(f"z = {args.z:g}: h_max({opt.level:g}) = {opt.h_max:.6f} s, design h = {opt.h:.6f} s (dh = {opt.dh:g}), "
                 f"gamma_h = {opt.gamma:.6f}, all-pass residual {opt.allpass_residual():.1e}")
    lines.append(f"target C_opt/(tau s+1)^2, tau = {res.tau:g}: level ||R - e^-hs N Q|| = {res.rolled_off_level:.4f}; "
                 f"method {res.method}, band {res.band[0]:g}..{res.band[1]:g} rad/s")
    lines.append(f"{'order':>5} {'C stable':>8} {'fit err':>9} {'DM':>8} {'||S||':>9}  {'stable delay intervals':<28}"
                 f" {'gain':>6} {'DM tuned':>8} {'||S|| tuned':>11}")
    for e in res.entries:
        iv = ", ".join(f"({a:.4f}, {b:.4f})" for a, b in e.intervals) or "-"
        t = e.tuned
        tail = f" {t.gain:6.3f} {_fmt(t.delay_margin):>8} {_fmt(t.peak_sensitivity):>11}" if t else ""
        lines.append(f"{e.order:>5} {str(e.stable):>8} {_fmt(e.fit_error, 3):>9} {_fmt(e.delay_margin):>8} "
                     f"{_fmt(e.peak_sensitivity):>9}  {iv:<28}{tail}")
    best = res.best(5)
    if best is not None:
        lines.append(f"best stable controller of order <= 5: order {best.order} ({best.method}), delay margin "
                     f"{best.delay_margin:.4f} s, ||S|| = {_fmt(best.peak_sensitivity)}")
    emit("\n".join(lines), args)
    return _status(res)


def _status(res) -> int:
    """Exit status 1 when the analysis of some order failed (a partial table), else 0."""
    return EXIT_PARTIAL if any(e.status != "ok" for e in res.entries) else EXIT_OK
