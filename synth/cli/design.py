"""``synth design``: maximize the delay margin of a stable controller under a sensitivity bound."""

from __future__ import annotations

import argparse
import sys

from ..design import STRUCTURES, design
from ..errors import SynthError
from ..lti import coeffs_to_lists
from ..problems import load
from ._common import print_json

# keys of a problem file's [design] table read here
DESIGN_KEYS = ("order", "structure", "max_sensitivity", "starts", "seed", "strictly_proper", "time_limit")


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="maximize the delay margin of a low-order stable controller (CasADi/IPOPT)",
        description="Design a stable controller maximizing the exact delay margin, optionally "
        "under ||S||_inf <= M. Settings come from the problem's [design] table; options override "
        "them. Exit status 2 when M is below the Nevanlinna-Pick bound.",
    )
    p.add_argument("problem", help="problem file (TOML) with a [plant] (and optionally [design])")
    p.add_argument("--order", type=int, help="controller order (default 3)")
    p.add_argument("--structure", choices=STRUCTURES, help="parameterization (default general)")
    p.add_argument("--max-sensitivity", type=float, help="bound M on ||S||_inf")
    p.add_argument("--starts", type=int, help="number of starts (default 6)")
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--strictly-proper", action="store_true", default=None, help="strictly proper controller")
    p.add_argument("--time-limit", type=float, help="wall-time budget in seconds (default 60)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _setting(args, table: dict, key: str, default):
    v = getattr(args, key)
    if v is not None:
        return v
    return table.get(key, default)


def run(args: argparse.Namespace) -> int:
    prob = load(args.problem)
    table = dict(prob.design or {})
    unknown = set(table) - set(DESIGN_KEYS)
    if unknown:
        raise SynthError(f"{args.problem}: [design] has unknown keys {sorted(unknown)}; "
                         f"allowed: {', '.join(DESIGN_KEYS)}")
    order = int(_setting(args, table, "order", 3))
    structure = str(_setting(args, table, "structure", "general"))
    M = _setting(args, table, "max_sensitivity", None)
    starts = int(_setting(args, table, "starts", 6))
    seed = int(_setting(args, table, "seed", 0))
    sp = bool(_setting(args, table, "strictly_proper", False))
    tl = float(_setting(args, table, "time_limit", 60.0))
    extra = [(f"problem controller", prob.controller)] if prob.controller is not None else []

    def progress(msg: str) -> None:
        sys.stderr.write(f"synth design: {msg}\n")
        sys.stderr.flush()

    progress(f"{prob.name}: structure {structure}, order {order}, "
             f"M = {M if M is not None else 'none'}, {starts} starts, seed {seed}")
    res = design(prob.plant, order=order, structure=structure, max_sensitivity=M, starts=starts,
                 seed=seed, strictly_proper=sp, extra_seeds=extra, time_limit=tl, progress=progress)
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
            c = coeffs_to_lists(res.controller)
            print(f"controller num   {c['num']}")
            print(f"controller den   {c['den']}")
        print(f"ko               {res.ko}")
        print(f"best seed        {res.best_seed}; {res.stats['nlp_solves']} NLP solves, "
              f"{res.stats['ipopt_iterations']} IPOPT iterations, {res.wall_time:.1f} s")
    return 0 if res.status == "verified" else 1
