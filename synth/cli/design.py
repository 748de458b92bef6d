"""``synth design``: maximize the delay margin of a stable controller under a sensitivity bound."""

from __future__ import annotations

import argparse
import sys

from ..design.settings import STRUCTURES, DesignSettings
from ._common import finite_float

_DEFAULTS = DesignSettings()

# flags that set a field of DesignSettings (flag dest == field name); defaults come from it
SETTING_FLAGS = ("order", "structure", "max_sensitivity", "objective", "min_delay_margin", "starts", "seed", "strictly_proper", "time_limit",
                 "start_time_limit", "max_rounds", "workers", "stop_on_convergence")


# flags that set a key of the [design.goals] table (flag dest == goal key)
GOAL_FLAGS = ("max_control_sensitivity", "max_complementary_sensitivity", "rolloff", "max_controller_gain",
              "max_controller_bandwidth", "min_gain_margin", "min_phase_margin", "nominal_delay")


def rolloff_type(text: str) -> dict:
    """``W:G`` (rad/s and gain, both finite and positive) as the ``rolloff`` table of a goal."""
    parts = text.split(":")
    pos = finite_float(0.0, lo_open=True)
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected FREQUENCY:GAIN (e.g. 100:0.5), got {text!r}")
    return {"frequency": pos(parts[0]), "gain": pos(parts[1])}


def add_goal_flags(p: argparse.ArgumentParser) -> None:
    """The goal flags shared by ``synth design`` and ``synth pareto``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    """
    pos = finite_float(0.0, lo_open=True)
    g = p.add_argument_group("tuning goals (synth.design.goals; override the problem's [design.goals])")
    g.add_argument("--max-control-sensitivity", type=pos, metavar="K", help="bound on ||C S||_inf")
    g.add_argument("--max-complementary-sensitivity", type=pos, metavar="T", help="bound on ||P C S||_inf")
    g.add_argument("--rolloff", type=rolloff_type, metavar="W:G", help="|L(jw)| <= G for every w >= W rad/s")
    g.add_argument("--max-controller-gain", type=pos, metavar="G", help="bound on ||C||_inf")
    g.add_argument("--max-controller-bandwidth", type=pos, metavar="W",
                   help="every controller pole in |s| <= W rad/s")
    g.add_argument("--min-gain-margin", type=finite_float(1.0, lo_open=True), metavar="G",
                   help="stable for every loop gain in [1/G, G] at the nominal delay")
    g.add_argument("--min-phase-margin", type=finite_float(0.0, 180.0, lo_open=True, hi_open=True), metavar="DEG",
                   help="phase margin (degrees) at every gain crossover at the nominal delay")
    g.add_argument("--nominal-delay", type=finite_float(0.0), metavar="H",
                   help="delay (s) at which the gain and phase margins are required (default 0)")


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="maximize the delay margin of a low-order stable controller (CasADi/IPOPT)",
        description="Design a stable controller maximizing the exact delay margin, optionally "
        "under ||S||_inf <= M. Settings come from the problem's [design] table (any field of "
        "synth.design.DesignSettings); options override them. Exit status 2 on bad input, when M is "
        "below the Nevanlinna-Pick bound (a goal below its floor: exit 3) or when no stable controller can stabilize the plant.",
    )
    p.add_argument("problem", help="problem file (TOML) with a [plant] (and optionally [design])")
    p.add_argument("--order", type=int, help=f"controller order (default {_DEFAULTS.order})")
    p.add_argument("--structure", choices=STRUCTURES, help=f"parameterization (default {_DEFAULTS.structure})")
    p.add_argument("--max-sensitivity", type=float, help="bound M on ||S||_inf (default none)")
    p.add_argument("--starts", type=int, help=f"number of starts (default {_DEFAULTS.starts})")
    p.add_argument("--seed", type=int, help=f"random seed, >= 0 (default {_DEFAULTS.seed})")
    p.add_argument("--strictly-proper", action="store_true", default=None, help="strictly proper controller")
    p.add_argument("--time-limit", type=float,
                   help=f"wall-time budget in seconds (default {_DEFAULTS.time_limit:g})")
    p.add_argument("--start-time-limit", type=float,
                   help=f"wall-time budget of one start in seconds (default {_DEFAULTS.start_time_limit:g})")
    p.add_argument("--max-rounds", type=int,
                   help=f"trust-region rounds per start (default {_DEFAULTS.max_rounds})")
    p.add_argument("--workers", type=int,
                   help="processes running the starts (same result as 1; default 1)")
    p.add_argument("--no-stop", dest="stop_on_convergence", action="store_false", default=None,
                   help="run every start within the budget instead of stopping when the starts agree")
    add_goal_flags(p)
    p.add_argument("--minimize", dest="objective", choices=("s", "ks", "t", "controller_gain"),
                   help="minimize this norm subject to --min-delay-margin instead of maximizing the margin")
    p.add_argument("--min-delay-margin", type=finite_float(0.0, lo_open=True), metavar="H",
                   help="required delay margin (s) with --minimize")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def settings_from(args: argparse.Namespace, table: dict, source: str) -> DesignSettings:
    """The problem's ``[design]`` table, overridden by the flags given (validated, before any work)."""
    from ..design.goals import goals_from_table, goals_to_table

    base = DesignSettings.from_mapping(table, source=source)
    flags = {k: getattr(args, k) for k in SETTING_FLAGS if getattr(args, k, None) is not None}
    goal_flags = {k: getattr(args, k) for k in GOAL_FLAGS if getattr(args, k, None) is not None}
    if goal_flags:
        merged = goals_to_table(base.goals)
        merged.update(goal_flags)
        flags["goals"] = goals_from_table(merged)
    return base.replace(**flags)


def run(args: argparse.Namespace) -> int:
    from ..design import MultiStartSolver
    from ..design.scaling import coefficient_lists
    from ..problems import load
    from ._common import print_json

    prob = load(args.problem)
    st = settings_from(args, dict(prob.design or {}), str(args.problem))
    extra = [("problem controller", prob.controller)] if prob.controller is not None else []

    def progress(msg: str) -> None:
        sys.stderr.write(f"synth design: {msg}\n")
        sys.stderr.flush()

    M = st.sensitivity_bound
    # every check (settings, parity interlacing, the Nevanlinna-Pick floor) before the first line
    if st.objective != "delay_margin":
        from ..design.objective import minimize_norm

        MultiStartSolver(prob.plant, st.replace(objective="delay_margin", min_delay_margin=None),
                         extra_seeds=extra)  # validation before the work
        progress(f"{prob.name}: minimize {st.objective} with delay margin >= {st.min_delay_margin:g} s")
        res = minimize_norm(prob.plant, st, extra_seeds=extra, progress=progress)
    else:
        solver = MultiStartSolver(prob.plant, st, extra_seeds=extra, progress=progress)
        progress(f"{prob.name}: structure {st.structure}, order {st.order}, "
                 f"M = {M if M is not None else 'none'}, {st.starts} starts, seed {st.seed}")
        res = solver.solve()
    if args.json:
        out = res.to_dict()
        out["problem"] = prob.name
        print_json(out)
    else:
        print(f"problem          {prob.name}")
        print(f"status           {res.status}{' (' + res.reason + ')' if res.reason else ''}")
        print(f"delay margin     {res.delay_margin:.6g} s")
        print(f"||S||_inf        {res.peak_sensitivity:.6g}  (bound {M if M is not None else 'none'}, "
              f"Nevanlinna-Pick floor {res.sensitivity_floor:.6g})")
        if res.controller is not None:
            c = coefficient_lists(res.controller)
            print(f"controller num   {c['num']}")
            print(f"controller den   {c['den']}")
        print(f"ko               {res.ko}")
        for line in figure_lines(res.figures):
            print(line)
        errors = sum(1 for s in res.starts if s.status == "error")
        print(f"best seed        {res.best_seed}; {res.stats['nlp_solves']} NLP solves, "
              f"{res.stats['ipopt_iterations']} IPOPT iterations, {res.wall_time:.1f} s ({res.stop_reason})"
              + (f"; {errors} start(s) failed (see --json)" if errors else ""))
    return 0 if res.status == "verified" else 1


def figure_lines(fig) -> list[str]:
    """The text lines of every figure of a result and of every goal check.

    Parameters
    ----------
    fig : LoopFigureSet or None
        The figures (``DesignResult.figures``).

    Returns
    -------
    list of str
    """
    if fig is None:
        return []
    wc = ", ".join(f"{w:.4g}" for w in fig.gain_crossover_frequencies)
    out = [
        f"||T||_inf        {fig.complementary_sensitivity:.6g}",
        f"||KS||_inf       {fig.control_sensitivity:.6g}",
        f"|C(inf)|         {fig.controller_high_frequency_gain:.6g}",
        f"||C||_inf        {fig.controller_norm:.6g}",
        f"largest C pole   {fig.controller_pole_magnitude:.6g} rad/s",
        f"gain crossovers  {wc or 'none'} rad/s",
        f"gain margin      {fig.gain_margin:.6g}  (smallest destabilizing gain factor)",
        f"phase margin     {fig.phase_margin_deg:.6g} deg",
    ]
    for g in fig.goals:
        out.append(f"goal             {g.goal}: {g.value:.6g} {'met' if g.met else 'NOT MET'}"
                   f"{' (active)' if g.active else ''}")
    return out
