"""``synth design``: maximize the delay margin of a stable controller under a sensitivity bound."""

from __future__ import annotations

import argparse
import sys

from ..design.settings import STRUCTURES, DesignSettings

_DEFAULTS = DesignSettings()

# flags that set a field of DesignSettings (flag dest == field name); defaults come from it
SETTING_FLAGS = ("order", "structure", "max_sensitivity", "starts", "seed", "strictly_proper", "time_limit",
                 "start_time_limit", "max_rounds", "workers", "stop_on_convergence")


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="maximize the delay margin of a low-order stable controller (CasADi/IPOPT)",
        description="Design a stable controller maximizing the exact delay margin, optionally "
        "under ||S||_inf <= M. Settings come from the problem's [design] table (any field of "
        "synth.design.DesignSettings); options override them. Exit status 2 on bad input, when M is "
        "below the Nevanlinna-Pick bound or when no stable controller can stabilize the plant.",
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
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def settings_from(args: argparse.Namespace, table: dict, source: str) -> DesignSettings:
    """The problem's ``[design]`` table, overridden by the flags given (validated, before any work)."""
    base = DesignSettings.from_mapping(table, source=source)
    flags = {k: getattr(args, k) for k in SETTING_FLAGS if getattr(args, k, None) is not None}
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

    M = st.max_sensitivity
    # every check (settings, parity interlacing, the Nevanlinna-Pick floor) before the first line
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
        if res.ceiling is not None:
            print(f"ceiling          {res.ceiling.ceiling:.6g} s (no LTI controller does better under this bound); "
                  f"margin / ceiling {res.ceiling_ratio:.4f}")
        if res.controller is not None:
            c = coefficient_lists(res.controller)
            print(f"controller num   {c['num']}")
            print(f"controller den   {c['den']}")
        print(f"ko               {res.ko}")
        errors = sum(1 for s in res.starts if s.status == "error")
        print(f"best seed        {res.best_seed}; {res.stats['nlp_solves']} NLP solves, "
              f"{res.stats['ipopt_iterations']} IPOPT iterations, {res.wall_time:.1f} s ({res.stop_reason})"
              + (f"; {errors} start(s) failed (see --json)" if errors else ""))
    return 0 if res.status == "verified" else 1
