"""``synth margin``: delay margin, stability intervals and peak sensitivity of a loop."""

from __future__ import annotations

import argparse

from ..errors import SynthError
from ._common import parse_float_list, print_json


def register(sub) -> None:
    p = sub.add_parser(
        "margin",
        help="exact delay margin, stability intervals and peak sensitivity of a loop",
        description="Analyse the loop P C with a feedback delay: exact delay margin, every delay "
        "interval of stability up to a horizon, and the peak sensitivity. The plant and controller "
        "come from a problem file, or from coefficients on the command line.",
    )
    p.add_argument("problem", nargs="?", help="problem file (TOML) with [plant] and [controller]")
    p.add_argument("--plant-num", help="plant numerator coefficients, highest power first: '1,0,-1.64'")
    p.add_argument("--plant-den", help="plant denominator coefficients")
    p.add_argument("--controller-num", help="controller numerator coefficients")
    p.add_argument("--controller-den", help="controller denominator coefficients")
    p.add_argument("--scale", type=float, default=1.0, help="analyse kappa * C (default 1)")
    p.add_argument("--horizon", type=float,
                   help="largest delay (s) analysed for the stability intervals (default: the problem's "
                   "analysis.horizon, else 1); refused when it would need more than "
                   "synth.analysis.MAX_CROSSING_EVENTS crossing events")
    p.add_argument("--delay", type=float, default=0.0, help="also report ||S|| at this delay (s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _system(num: str | None, den: str | None, what: str):
    from ..lti import as_tf

    if num is None or den is None:
        raise SynthError(f"give both --{what}-num and --{what}-den")
    return as_tf((parse_float_list(num, f"--{what}-num"), parse_float_list(den, f"--{what}-den")), what)


def run(args: argparse.Namespace) -> int:
    from ..analysis import delay_margin, peak_sensitivity, stability_intervals
    from ..lti import coeffs_to_lists, series
    from ..problems import load

    cli_plant = args.plant_num is not None or args.plant_den is not None
    cli_ctrl = args.controller_num is not None or args.controller_den is not None
    name, ko, horizon = "loop", 1.0, 1.0
    plant = controller = None
    if args.problem:
        prob = load(args.problem)
        name, plant, controller, ko, horizon = prob.name, prob.plant, prob.controller, prob.ko, prob.horizon
    if cli_plant:
        plant = _system(args.plant_num, args.plant_den, "plant")
    if cli_ctrl:
        controller = _system(args.controller_num, args.controller_den, "controller")
    if plant is None:
        raise SynthError("no plant: give a problem file or --plant-num/--plant-den")
    if controller is None:
        raise SynthError("no controller: the problem file has no [controller]; give --controller-num/--controller-den")
    if args.scale != 1.0:
        controller = args.scale * controller
    if args.horizon is not None:
        horizon = args.horizon
    loop = series(plant, controller)
    dm = delay_margin(loop)
    iv = stability_intervals(loop, horizon)
    ps = peak_sensitivity(loop)
    ps_h = peak_sensitivity(loop, args.delay) if args.delay else None
    if args.json:
        out = {
            "name": name,
            "ko": ko,
            "scale": args.scale,
            "controller": coeffs_to_lists(controller),
            "delay_margin": dm.margin,
            "stable_at_zero": dm.stable_at_zero,
            "unstable_poles_at_zero": dm.unstable_poles_at_zero,
            "critical_frequency": dm.critical_frequency,
            "crossings": [c.to_dict() for c in dm.crossings],
            "stability_intervals": iv.to_dict(),
            "peak_sensitivity": ps.to_dict(),
        }
        if ps_h is not None:
            out["peak_sensitivity_with_delay"] = ps_h.to_dict()
        print_json(out)
        return 0
    lines = [f"{name}" + (f" (controller scaled by {args.scale:g})" if args.scale != 1.0 else "")]
    if dm.stable_at_zero:
        lines.append("  closed loop without delay: stable")
    else:
        lines.append(f"  closed loop without delay: UNSTABLE ({dm.unstable_poles_at_zero} poles in the right half plane)")
    crit = f" (roots cross at {dm.critical_frequency:.6g} rad/s)" if dm.critical_frequency else ""
    lines.append(f"  delay margin: {dm.margin:.4f} s{crit}")
    for c in dm.crossings:
        kind = "destabilizing" if c.direction > 0 else "stabilizing"
        lines.append(
            f"    crossover {c.frequency:.6g} rad/s: phase {c.phase:+.4f} rad, first crossing at "
            f"{c.delay:.6g} s, then every {c.period:.6g} s ({kind})"
        )
    if iv.intervals:
        spans = ", ".join(
            ("[0" if v.lower == 0 else f"({v.lower:.4f}") + f", {v.upper:.4f}" + (")" if v.upper < horizon else "]")
            for v in iv.intervals
        )
        lines.append(f"  stable for delays in {spans}  (analysed up to {horizon:g} s)")
    else:
        lines.append(f"  stable for no delay in [0, {horizon:g}] s")
    if ps.stable:
        lines.append(f"  peak sensitivity ||S||_inf = {ps.peak:.6g} at {ps.frequency:.6g} rad/s (no delay)")
    else:
        lines.append("  peak sensitivity ||S||_inf = inf (closed loop unstable without delay)")
    if ps_h is not None:
        if ps_h.stable:
            lines.append(f"  peak sensitivity with delay {args.delay:g} s = {ps_h.peak:.6g} at {ps_h.frequency:.6g} rad/s")
        else:
            lines.append(f"  peak sensitivity with delay {args.delay:g} s = inf (unstable at that delay)")
    print("\n".join(lines))
    return 0
