"""``synth limits``: what no LTI controller can beat for a plant (norm floors, delay-margin ceiling)."""

from __future__ import annotations

import argparse
import math

from ..errors import SynthError
from ._common import (
    EXIT_OK,
    EXIT_STATUS_HELP,
    POSITIVE,
    check_outputs,
    emit,
    finite_float,
    output_options,
    parse_float_list,
    print_json,
)



def register(sub) -> None:
    p = sub.add_parser(
        "limits",
        help="certified floors of ||S||, ||T||, ||KS|| and a ceiling on the delay margin of any LTI controller",
        description="Limits of feedback for a SISO plant: Nevanlinna-Pick floors of ||S||_inf and ||T||_inf, "
        "Glover's floor of ||KS||_inf, and a certified upper bound on the delay margin any finite-dimensional "
        "LTI controller (stable or not) can reach, optionally under ||S|| <= M and ||KS|| <= K. The plant comes "
        "from a problem file, the paper's family (--z/--p1/--p2/--ko) or coefficients (--plant-num/--plant-den).",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options()],
    )
    p.add_argument("problem", nargs="?", help="problem file (TOML) with a [plant] table")
    p.add_argument("--z", type=POSITIVE, help="the paper's plant with right-half-plane zero z")
    p.add_argument("--p1", type=POSITIVE, default=2.24, help="first unstable pole of the paper's plant (default 2.24)")
    p.add_argument("--p2", type=POSITIVE, default=6.101, help="second unstable pole of the paper's plant (default 6.101)")
    p.add_argument("--ko", type=finite_float(), default=1.0, help="gain of the paper's plant (default 1)")
    p.add_argument("--plant-num", help="plant numerator coefficients, highest power first: '1,-5'")
    p.add_argument("--plant-den", help="plant denominator coefficients")
    p.add_argument("--max-sensitivity", type=finite_float(1.0), metavar="M", help="also the ceiling under ||S||_inf <= M")
    p.add_argument("--max-control-sensitivity", type=POSITIVE, metavar="K",
                   help="also the ceiling under ||KS||_inf <= K")
    p.set_defaults(func=run)


def _plant(args: argparse.Namespace):
    sources = [args.problem is not None, args.z is not None,
               args.plant_num is not None or args.plant_den is not None]
    if sum(sources) != 1:
        raise SynthError("give exactly one plant: a problem file, --z (the paper's plant) or --plant-num/--plant-den")
    if args.problem is not None:
        from ..problems import load

        prob = load(args.problem)
        return prob.name, prob.plant
    if args.z is not None:
        from ..plants import paper_plant

        return f"paper plant z = {args.z:g}", paper_plant(args.z, args.p1, args.p2, args.ko)
    from ..lti import as_tf

    if args.plant_num is None or args.plant_den is None:
        raise SynthError("give both --plant-num and --plant-den")
    return "plant", as_tf((parse_float_list(args.plant_num, "--plant-num"),
                           parse_float_list(args.plant_den, "--plant-den")), "plant")


def _pts(v) -> str:
    if not v:
        return "none"
    return ", ".join(f"{c.real:.6g}" if c.imag == 0 else f"{c.real:.6g}{c.imag:+.6g}j" for c in v)


def _ceiling_line(c, label: str) -> str:
    if c.status == "infeasible":
        return f"  delay-margin ceiling {label}: none ({c.reason})"
    if math.isinf(c.ceiling):
        return f"  delay-margin ceiling {label}: inf ({c.reason})"
    extra = ""
    if c.weight:
        extra = f", weight w0 h = {c.weight['w0_h']:.4g}, kappa = {c.weight['kappa']:g}"
    if c.sigma is not None:
        extra = f", at sigma = {c.sigma:.6g}"
    if c.binding.startswith("joint") and c.pointwise_ceiling is not None:
        extra = f"; the pointwise test alone gives {c.pointwise_ceiling:.6g} s"
    return (f"  delay-margin ceiling {label}: {c.ceiling:.6g} s (binding: {c.binding}{extra}; "
            f"bracket [{c.lower:.10g}, {c.ceiling:.10g}])")


def run(args: argparse.Namespace) -> int:
    check_outputs(args)
    from ..limits import limits

    name, plant = _plant(args)
    res = limits(plant, max_sensitivity=args.max_sensitivity, max_control_sensitivity=args.max_control_sensitivity)
    if args.json:
        print_json({"problem": name, **res.to_dict()}, args)
        return EXIT_OK
    d = res.data
    lines = [f"{name}: unstable poles {_pts(d.poles)}; right-half-plane zeros {_pts(d.zeros)}"]
    if d.axis_poles or d.axis_zeros:
        lines.append(f"  imaginary-axis poles {_pts(d.axis_poles)}, zeros {_pts(d.axis_zeros)} (not used: "
                     "the limits stay valid, possibly loose)")
    lines.append(f"  floors over all stabilizing controllers: ||S|| >= {res.sensitivity.floor:.6g}, "
                 f"||T|| >= {res.complementary.floor:.6g}, ||KS|| >= {res.control_sensitivity.floor:.6g}")
    lines.append(_ceiling_line(res.ceiling, "(any LTI controller)"))
    if res.bounded_ceiling is not None:
        b = res.bounded_ceiling
        parts = []
        if b.max_sensitivity is not None:
            parts.append(f"||S|| <= {b.max_sensitivity:g}")
        if b.max_control_sensitivity is not None:
            parts.append(f"||KS|| <= {b.max_control_sensitivity:g}")
        lines.append(_ceiling_line(b, "under " + " and ".join(parts)))
    emit("\n".join(lines), args)
    return EXIT_OK
