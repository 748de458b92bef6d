"""``synth simulate``: the nonlinear acrobot under a controller through an exact delay."""

from __future__ import annotations

import argparse
import math
import sys

from ..errors import SynthError
from ._common import (
    EXIT_OK,
    EXIT_STATUS_HELP,
    NONNEGATIVE,
    POSITIVE,
    check_outputs,
    emit,
    output_options,
    parse_float_list,
    print_json,
    seed_type,
)



def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate Spong's nonlinear acrobot under the problem's controller through a delay",
        description="Simulate Spong's nonlinear acrobot (family = \"acrobot\" problems) under the problem's "
        "[controller], the sensor output y = (l1 + lr) theta1 + lr theta2 fed back through an exact delay "
        "(method of steps). Prints the verdict (balanced or fell, and why); --sweep-delay estimates, at each "
        "delay of a grid, the largest initial angle that is recovered.",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(plot=True, plot_help="save a figure to PATH (angles, torque, output; or the "
                                "sweep; PNG, PDF, SVG, ...)")],
    )
    p.add_argument("problem", help="problem file (TOML) with an acrobot [plant] and a [controller]")
    p.add_argument("--delay", type=NONNEGATIVE, default=0.0, help="feedback delay h in seconds (default 0)")
    p.add_argument("--torque-limit", type=POSITIVE, help="saturate |torque| at U (N m)")
    p.add_argument("--noise", type=NONNEGATIVE, default=0.0, help="standard deviation of the sensor noise (m)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--x0", help="initial theta1,theta2,theta1',theta2' (default 0.01,0,0,0)")
    p.add_argument("--duration", type=POSITIVE, default=20.0, help="simulated time in seconds (default 20)")
    p.add_argument("--fall-angle", type=POSITIVE, default=1.0,
                   help="fallen once |theta1| or |theta2| exceeds this (rad, default 1)")
    p.add_argument("--settle-tolerance", type=POSITIVE,
                   help="balanced needs both angles within this over the last tenth of the run (rad, default "
                   "1e-3; with --sweep-delay a tenth of the initial angle)")
    p.add_argument("--sweep-delay", metavar="START:STOP:COUNT",
                   help="largest recovered initial angle at COUNT delays from START to STOP")
    p.set_defaults(func=run)


def _grid(text: str) -> list[float]:
    parts = text.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise SynthError(f"--sweep-delay must look like START:STOP:COUNT, got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or start < 0 or stop <= start or count < 2:
        raise SynthError(f"--sweep-delay needs 0 <= START < STOP and COUNT >= 2, got {text!r}")
    return [start + (stop - start) * i / (count - 1) for i in range(count)]


def _save(fig, path: str) -> None:
    try:
        fig.savefig(path, dpi=130)
    except (OSError, ValueError) as exc:
        raise SynthError(f"cannot write the figure {path!r}: {exc}") from None


def _say(args: argparse.Namespace, message: str) -> None:
    if not args.quiet:
        sys.stderr.write(message + "\n")


def _with_ko(d: dict, ko: float) -> dict:
    """The result's JSON with the problem's plant gain beside the controller."""
    if d.get("controller") is not None:
        d["controller"]["ko"] = float(ko)
    return d


def run(args: argparse.Namespace) -> int:
    check_outputs(args)
    from ..problems import load
    from ..simulate import plot_delay_sweep, plot_simulation, simulate, sweep_delay

    prob = load(args.problem)
    if prob.family != "acrobot":
        raise SynthError(f"{prob.source}: synth simulate needs an acrobot plant (family = \"acrobot\"), "
                         f"got family = \"{prob.family}\"")
    if prob.controller is None:
        raise SynthError(f"{prob.source}: the problem has no [controller] to simulate")
    for name in ("delay", "noise", "duration", "fall_angle", "settle_tolerance"):
        v = getattr(args, name)
        if v is None:
            continue
        positive = name not in ("delay", "noise")
        if not math.isfinite(v) or v < 0 or (positive and v == 0):
            flag = name.replace("_", "-")
            raise SynthError(f"--{flag} must be a finite number {'> 0' if positive else '>= 0'}, got {v}")
    if args.torque_limit is not None and not (math.isfinite(args.torque_limit) and args.torque_limit > 0):
        raise SynthError(f"--torque-limit must be a positive number, got {args.torque_limit}")
    settings = dict(lr=prob.lr, params=prob.params, duration=args.duration, torque_limit=args.torque_limit,
                    noise=args.noise, seed=args.seed, fall_angle=args.fall_angle)
    if args.settle_tolerance is not None:
        settings["settle_tolerance"] = args.settle_tolerance
    if args.sweep_delay is not None:
        if args.x0 is not None:
            raise SynthError("--sweep-delay chooses the initial angles itself: drop --x0")
        res = sweep_delay(prob.controller, _grid(args.sweep_delay), **settings)
        if args.plot:
            _save(plot_delay_sweep(res, title=f"{prob.name}: region of attraction along theta1"), args.plot)
            _say(args, f"wrote {args.plot}")
        if args.json:
            print_json({"problem": prob.name, **_with_ko(res.to_dict(), prob.ko)}, args)
            return EXIT_OK
        head = (f"{prob.name}: largest initial theta1 recovered (lr = {prob.lr:g} m, "
                f"linear delay margin {res.delay_margin:.4f} s)")
        lines = [head]
        for h, a, slow in zip(res.delays, res.largest_angle, res.unsettled):
            mark = ">= " if a >= res.max_angle else ""
            note = f" (not settled within {args.duration:g} s, did not fall)" if slow else ""
            lines.append(f"  h = {h:.4f} s: {mark}{a:.4f} rad{note}")
        emit("\n".join(lines), args)
        return EXIT_OK
    x0 = (0.01, 0.0, 0.0, 0.0)
    if args.x0 is not None:
        x0 = tuple(parse_float_list(args.x0, "--x0"))
        if len(x0) != 4:
            raise SynthError(f"--x0 needs four numbers theta1,theta2,theta1',theta2', got {len(x0)}")
    res = simulate(prob.controller, delay=args.delay, x0=x0, **settings)
    if args.plot:
        _save(plot_simulation(res, title=prob.name), args.plot)
        _say(args, f"wrote {args.plot}")
    if args.json:
        print_json({"problem": prob.name, **_with_ko(res.to_dict(), prob.ko)}, args)
        return EXIT_OK
    emit(f"{prob.name}: {res.status} at delay {res.delay:g} s ({res.criterion}); "
         f"peak torque {res.peak_torque:.4g} N m", args)
    return EXIT_OK
