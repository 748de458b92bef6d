"""``synth margin``: delay margin, stability intervals and peak sensitivity of a loop."""

from __future__ import annotations

import argparse
import math
import sys

from ..errors import SynthError
from ._common import (
    EXIT_OK,
    EXIT_STATUS_HELP,
    check_outputs,
    emit,
    finite_float,
    output_options,
    parse_float_list,
    print_json,
)

#: Most delay crossings (over all crossover frequencies) ``--horizon`` may span: each is an exact
#: event of the stability-interval walk, and their number, not the horizon in seconds, is what
#: costs time (so the bound does not depend on the time unit).
MAX_CROSSING_EVENTS = 100_000


def register(sub) -> None:
    p = sub.add_parser(
        "margin",
        help="exact delay margin, stability intervals and peak sensitivity of a loop",
        description="Analyse the loop P C with a feedback delay: exact delay margin, every delay "
        "interval of stability up to a horizon, and the peak sensitivity. The plant and controller "
        "come from a problem file, or from coefficients on the command line.",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(plot=True, plot_help="write the Nyquist plot of the loop (at --delay) to PATH "
                                "(PNG, PDF, SVG, ...)")],
    )
    p.add_argument("problem", nargs="?", help="problem file (TOML) with [plant] and [controller]")
    p.add_argument("--plant-num", help="plant numerator coefficients, highest power first: '1,0,-1.64'")
    p.add_argument("--plant-den", help="plant denominator coefficients")
    p.add_argument("--controller-num", help="controller numerator coefficients")
    p.add_argument("--controller-den", help="controller denominator coefficients")
    p.add_argument("--scale", type=finite_float(), default=1.0, help="analyse kappa * C (default 1)")
    p.add_argument("--horizon", type=finite_float(0.0, lo_open=True),
                   help="largest delay (s) analysed for the stability intervals (default: the problem's "
                   "analysis.horizon, else 1); refused when it would need more than "
                   "synth.analysis.MAX_CROSSING_EVENTS crossing events")
    p.add_argument("--delay", type=finite_float(0.0), default=0.0, help="also report ||S|| at this delay (s)")
    p.set_defaults(func=run)


def _system(num: str | None, den: str | None, what: str):
    """Validated ``(num, den)`` from the command line (coefficients: python-control stays unloaded)."""
    from ..lti import as_rational
    from ..problems import MAX_COEFFICIENTS

    if num is None or den is None:
        raise SynthError(f"give both --{what}-num and --{what}-den")
    r = as_rational((parse_float_list(num, f"--{what}-num", MAX_COEFFICIENTS),
                     parse_float_list(den, f"--{what}-den", MAX_COEFFICIENTS)), what)
    return r.num, r.den


def _nyquist_figure(loop, delay: float, title: str, path: str) -> None:
    """Save the Nyquist plot of ``loop`` at ``delay`` (drawn by :func:`synth.plots.nyquist_plot`)."""
    from ..plots import new_figure, nyquist_plot

    # drawn on a figure of its own (no pyplot: nothing global, no GUI backend)
    nyquist_plot(loop, delay, ax=new_figure().add_subplot(), title=title).figure.savefig(path, dpi=120)


def _check_horizon(dm, horizon: float, flag: str) -> None:
    """Refuse a horizon spanning more than MAX_CROSSING_EVENTS exact crossing delays."""
    events = 0.0
    for c in dm.crossings:
        if c.delay <= horizon and c.frequency > 0:
            events += math.floor((horizon - c.delay) / c.period) + 1
    if events > MAX_CROSSING_EVENTS:
        raise SynthError(f"{flag} {horizon:g} s spans {events:.3g} crossing delays of the loop "
                         f"(at most {MAX_CROSSING_EVENTS} are analysed); give a smaller horizon")


def run(args: argparse.Namespace) -> int:
    check_outputs(args)
    if args.scale == 0:
        raise SynthError("--scale must be nonzero (the controller would vanish)")
    from ..analysis import delay_margin, peak_sensitivity, stability_intervals
    from ..core.serialize import controller_dict
    from ..loop import series_loop
    from ..lti import coeffs_to_lists
    from ..problems import load

    cli_plant = args.plant_num is not None or args.plant_den is not None
    cli_ctrl = args.controller_num is not None or args.controller_den is not None
    name, ko, horizon, horizon_flag = "loop", 1.0, 1.0, "--horizon"
    plant = controller = None
    if args.problem:
        prob = load(args.problem)
        name, plant, controller, ko, horizon = (prob.name, prob.plant_coeffs, prob.controller_coeffs, prob.ko,
                                                prob.horizon)
        horizon_flag = f"{prob.source}: key 'analysis.horizon':"
    if cli_plant:
        plant = _system(args.plant_num, args.plant_den, "plant")
    if cli_ctrl:
        controller = _system(args.controller_num, args.controller_den, "controller")
    if plant is None:
        raise SynthError("no plant: give a problem file or --plant-num/--plant-den")
    if controller is None:
        raise SynthError("no controller: the problem file has no [controller]; give --controller-num/--controller-den")
    if args.scale != 1.0:
        controller = (args.scale * controller[0], controller[1])
    if args.horizon is not None:
        horizon = args.horizon
    loop = series_loop(plant, controller)  # coefficient systems: no python-control import
    dm = delay_margin(loop)
    _check_horizon(dm, horizon, "--horizon" if args.horizon is not None else horizon_flag)
    iv = stability_intervals(loop, horizon)
    ps = peak_sensitivity(loop)
    ps_h = peak_sensitivity(loop, args.delay) if args.delay else None
    if args.plot:
        _nyquist_figure(loop, args.delay, name, args.plot)
        if not args.quiet:
            sys.stderr.write(f"wrote {args.plot}\n")
    set_margins = None
    if args.problem and not cli_plant and prob.plant_set is not None:  # a plant set: every plant, worst case
        from ..plantset import set_delay_margins

        set_margins = set_delay_margins(prob.plant_set, controller)
    if args.json:
        zero = ps.to_dict()
        out = {
            "problem": name,
            "ko": ko,
            "scale": args.scale,
            "controller": controller_dict(coeffs_to_lists(controller), ko),
            "delay_margin": dm.margin,
            "stable_at_zero": dm.stable_at_zero,
            "unstable_poles_at_zero": dm.unstable_poles_at_zero,
            "critical_frequency": dm.critical_frequency,
            "crossings": [c.to_dict() for c in dm.crossings],
            "stability_intervals": iv.to_dict(),
            "peak_sensitivity": zero["peak_sensitivity"],
            "peak_frequency": zero["peak_frequency"],
            "stable": zero["stable"],
        }
        if ps_h is not None:
            out["with_delay"] = ps_h.to_dict()
        if args.plot:
            out["plot"] = args.plot
        if set_margins is not None:
            out["plant_set"] = set_margins.to_dict()
        print_json(out, args)
        return EXIT_OK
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
    if set_margins is not None:
        lines.append(f"  plant set of {len(set_margins.margins)}: worst-case delay margin {set_margins.worst:.4f} s "
                     f"({set_margins.worst_label}), nominal {set_margins.nominal:.4f} s")
        lines += [f"    {lab}: {m:.4f} s" for lab, m in zip(set_margins.labels, set_margins.margins)]
    emit("\n".join(lines), args)
    return EXIT_OK
