"""``synth hmax``, ``synth hmax-curve``, ``synth sensor``: maximal tolerable delay and sensor placement."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from ..errors import SynthError
from ..plants import DEFAULT_P1, DEFAULT_P2
from ._common import (
    EXIT_STATUS_HELP,
    POSITIVE,
    bounded_int,
    check_outputs,
    emit,
    output_options,
    parse_float_list,
    parse_range,
    print_json,
)

#: Most points of a sweep (``--points``).
MAX_POINTS = 100_000


LEVEL_HELP = ("level L of the condition gamma_h < L (default 1, the small-gain bound; "
              "the paper's printed numbers match 0.95)")


def register(sub) -> None:
    p = sub.add_parser(
        "hmax",
        help="maximal tolerable delay h_max of the paper's construction at a zero z",
        description="Exact largest delay h for which gamma_h = inf_Q ||R - e^{-hs} N Q|| stays below the "
        "level (paper eqs. 4-9), for the plant with right-half-plane zero z. The weight is the paper's "
        "(eqs. 10-12) unless --weight A,B gives Wo = (s+A)/(s+B) (or A,B,K for K (s+A)/(s+B)).",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options()],
    )
    p.add_argument("--z", type=POSITIVE, required=True, help="right-half-plane zero (0 < z < p1 or z > p2)")
    p.add_argument("--p1", type=POSITIVE, default=DEFAULT_P1, help=f"first unstable pole (default {DEFAULT_P1:g})")
    p.add_argument("--p2", type=POSITIVE, default=DEFAULT_P2, help=f"second unstable pole (default {DEFAULT_P2:g})")
    p.add_argument("--level", type=POSITIVE, default=1.0, help=LEVEL_HELP)
    p.add_argument("--weight", help="A,B for Wo = (s+A)/(s+B), or A,B,K for K (s+A)/(s+B)")
    p.add_argument("--optimize-weight", type=int, choices=(1, 2), metavar="ORDER",
                   help="also optimize a monic weight of order 1 or 2 and report its h_max")
    p.add_argument("--method", choices=("exact", "pade", "convex"), default="exact",
                   help="exact (default), pade (Padé-Nehari cross-check) or convex (upper bound on gamma_h, slow)")
    p.set_defaults(func=run_hmax)

    c = sub.add_parser(
        "hmax-curve",
        help="h_max against the zero z (paper Figs. 4 and 5) and the best z",
        description="Sweep h_max(z) over a range of zeros with the paper's weight; report the refined best z.",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(plot=True, plot_help="write the curve h_max(z) to PATH (PNG, PDF, SVG, ...)")],
    )
    c.add_argument("--z-range", default="0.1:2.05", help="START:STOP of the zeros (default 0.1:2.05, Fig. 5)")
    c.add_argument("--points", type=bounded_int(2, MAX_POINTS), default=200,
                   help=f"number of zeros, 2 to {MAX_POINTS} (default 200)")
    c.add_argument("--p1", type=POSITIVE, default=DEFAULT_P1, help=f"first unstable pole (default {DEFAULT_P1:g})")
    c.add_argument("--p2", type=POSITIVE, default=DEFAULT_P2, help=f"second unstable pole (default {DEFAULT_P2:g})")
    c.add_argument("--level", type=POSITIVE, default=1.0, help=LEVEL_HELP)
    c.set_defaults(func=run_curve)

    s = sub.add_parser(
        "sensor",
        help="h_max against the acrobot sensor position lr and the best position",
        description="Map the sensor position lr on link 2 to the plant's zero (Fig. 3) and to h_max "
        "(Figs. 4-5); name the best position. Positions with imaginary zeros or without parity "
        "interlacing are reported as not applicable.",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(plot=True, plot_help="write h_max(lr) and z(lr) to PATH (PNG, PDF, SVG, ...)")],
    )
    s.add_argument("--lr-range", default="0:0.6667", help="START:STOP of lr in metres (default 0:0.6667; "
                   "the whole link is 0:2)")
    s.add_argument("--points", type=bounded_int(2, MAX_POINTS), default=200,
                   help=f"number of positions, 2 to {MAX_POINTS} (default 200)")
    s.add_argument("--level", type=POSITIVE, default=1.0, help=LEVEL_HELP)
    s.set_defaults(func=run_sensor)


def _weight(text: str | None):
    if text is None:
        return None
    from ..strong import first_order_weight

    vals = parse_float_list(text, "--weight")
    if len(vals) not in (2, 3):
        raise SynthError(f"--weight needs A,B or A,B,K, got {len(vals)} numbers")
    return first_order_weight(*vals)


def _say(args: argparse.Namespace, message: str) -> None:
    if not args.quiet:
        sys.stderr.write(message + "\n")


def _check_poles(p1: float, p2: float) -> None:
    if not p1 < p2:
        raise SynthError(f"--p1 must be below --p2, got p1 = {p1:g}, p2 = {p2:g}")


def run_hmax(args: argparse.Namespace) -> int:
    check_outputs(args)
    _check_poles(args.p1, args.p2)
    weight = _weight(args.weight)
    from ..strong import strong_problem

    sp = strong_problem(args.z, args.p1, args.p2, weight)
    res = sp.h_max(args.level, method=args.method)
    out = {"z": sp.z, "p1": sp.p1, "p2": sp.p2, "level": res.level, "h_max": res.h_max, "status": res.status,
           "reason": res.reason, "method": res.method, "gamma0": res.gamma0, "R_at_z": sp.r_at_z,
           "weight": sp.weight.to_dict()}
    opt = None
    if args.optimize_weight:
        from ..weights import optimize_weight

        opt = optimize_weight(sp.z, sp.p1, sp.p2, res.level, args.optimize_weight)
        out["optimized_weight"] = opt.to_dict()
    if args.json:
        print_json(out, args)
        return 0
    w = sp.weight
    wtxt = ", ".join(f"{k} = {v:.6g}" for k, v in w.params.items()) or "user"
    lines = [f"z = {sp.z:g}, p1 = {sp.p1:g}, p2 = {sp.p2:g}; weight {w.label} ({wtxt}); R(z) = {sp.r_at_z:.3g}"]
    if res.status == "ok":
        lines.append(f"h_max = {res.h_max:.6g} s at level {res.level:g} ({res.method})")
    else:
        lines.append(f"h_max = {res.h_max:g} s at level {res.level:g}: {res.status} ({res.reason})")
    if opt is not None:
        wp = ", ".join(f"{k} = {v:.6g}" for k, v in opt.weight.params.items())
        lines.append(f"optimized order-{opt.order} weight {opt.weight.label} ({wp}): h_max = {opt.h_max:.6g} s "
                     f"(+{opt.gain_s:.4g} s, {100 * opt.relative_gain:.1f}% over the paper's weight)")
    emit("\n".join(lines), args)
    return 0


def run_curve(args: argparse.Namespace) -> int:
    check_outputs(args)
    _check_poles(args.p1, args.p2)
    lo, hi = parse_range(args.z_range, "--z-range")
    n = args.points
    if lo <= 0:
        raise SynthError(f"--z-range must be positive (right-half-plane zeros), got {args.z_range}")
    if lo < args.p1 < hi or lo < args.p2 < hi:
        raise SynthError(f"--z-range {args.z_range} crosses a pole (p1 = {args.p1:g}, p2 = {args.p2:g}); "
                         "sweep (0, p1) and (p2, ...) separately")
    if args.p1 <= lo and hi <= args.p2:
        raise SynthError(f"--z-range {args.z_range} lies between p1 and p2: parity interlacing fails there")
    from ..placement import hmax_curve

    _say(args, f"h_max(z) on {n} zeros in [{lo:g}, {hi:g}] at level {args.level:g} ...")
    curve = hmax_curve(np.linspace(lo, hi, n), args.p1, args.p2, args.level)
    if args.plot:
        _plot_curve(curve, args.plot)
        _say(args, f"wrote {args.plot}")
    if args.json:
        print_json(curve.to_dict() | ({"plot": args.plot} if args.plot else {}), args)
        return 0
    b = curve.best
    ok = np.isfinite(curve.h_max)
    lines = [f"h_max(z) at level {curve.level:g}: {int(ok.sum())} of {curve.z.size} zeros admissible"]
    if b is not None:
        lines.append(f"best z = {b.z:.6g}: h_max = {b.h_max:.6g} s"
                     + (" (at the end of the range)" if b.at_boundary else ""))
    emit("\n".join(lines), args)
    return 0


def _plot_curve(curve, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(curve.z, curve.h_max, lw=1.6)
    if curve.best is not None:
        ax.plot([curve.best.z], [curve.best.h_max], "o", color="C3",
                label=f"best z = {curve.best.z:.4g}, h_max = {curve.best.h_max:.4g} s")
        ax.legend()
    ax.set_xlabel("zero z")
    ax.set_ylabel("h_max (s)")
    ax.set_title(f"maximal tolerable delay, level {curve.level:g}")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_sensor(args: argparse.Namespace) -> int:
    check_outputs(args)
    lo, hi = parse_range(args.lr_range, "--lr-range")
    n = args.points
    from ..placement import sensor_curve
    from ..plants import AcrobotParams

    l2 = AcrobotParams().l2
    if lo < 0 or hi > l2:
        raise SynthError(f"--lr-range {args.lr_range} leaves link 2: positions must lie in [0, {l2:g}] m")

    _say(args, f"h_max(lr) on {n} sensor positions in [{lo:g}, {hi:g}] at level {args.level:g} ...")
    sc = sensor_curve(level=args.level, lr_range=(lo, hi), points=n)
    if args.plot:
        _plot_sensor(sc, args.plot)
        _say(args, f"wrote {args.plot}")
    if args.json:
        print_json(sc.to_dict() | ({"plot": args.plot} if args.plot else {}), args)
        return 0
    ok = np.isfinite(sc.h_max)
    ztxt = "infinity" if math.isinf(sc.best_z) else f"{sc.best_z:.6g}"
    note = " (a supremum at the end of an admissible run)" if sc.best_is_supremum else ""
    emit(f"h_max(lr) at level {sc.level:g}: {int(ok.sum())} of {sc.lr.size} positions admissible "
         f"(p1 = {sc.p1:.5g}, p2 = {sc.p2:.5g})\n"
         f"best sensor position lr = {sc.best_lr:.6g} m (zero z = {ztxt}): h_max = {sc.best_h_max:.6g} s{note}",
         args)
    return 0


def _plot_sensor(sc, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    a1.plot(sc.lr, np.where(np.isfinite(sc.z), sc.z, np.nan), lw=1.4)
    a1.set_ylabel("zero z")
    a1.set_yscale("log")
    a1.grid(True, alpha=0.3)
    a2.plot(sc.lr, sc.h_max, lw=1.6)
    a2.plot([sc.best_lr], [sc.best_h_max], "o", color="C3", label=f"best lr = {sc.best_lr:.4g} m")
    a2.set_xlabel("sensor position lr on link 2 (m)")
    a2.set_ylabel("h_max (s)")
    a2.grid(True, alpha=0.3)
    a2.legend()
    fig.suptitle(f"acrobot: zero and maximal tolerable delay vs sensor position (level {sc.level:g})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
