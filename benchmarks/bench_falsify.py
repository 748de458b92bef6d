"""Falsification study of the delay-margin ceiling: many random stabilizing controllers per plant.

The tests (``tests/test_limits.py::test_random_controllers_never_beat_the_ceiling_many``) run
the first ``125`` controllers of each plant's seeded stream; this benchmark runs the full study
(``--count 400`` per plant by default, the same seeds, so the test's loops are the first ones
here) for the eight plants of ``FALSIFY_PLANTS`` (the paper plant at z = 0.5, 1.281, 1.7321 and
10, one pole, a pole and a zero, complex poles with and without a RHP zero), controllers of
orders n - 1 to 8 by random pole placement, stable and unstable.

For every loop that is stable at zero delay the exact delay margin
(:func:`synth.analysis.delay_margin`) is compared with the certified ceiling
(:func:`synth.limits.delay_margin_ceiling`, no bound).  Printed per plant: the controllers
drawn, the loops stable at zero delay, the largest ``margin / ceiling`` and the number of loops
above the ceiling (must be 0); the exit status is 1 if any loop beats its ceiling.

``--joint-ks N`` runs the second study instead: the loops of
``tests/test_limits_joint_ks.py::test_random_stabilizing_controllers_fit_the_joint_ks_test`` with
``N`` candidates per plant (``N`` pole-placement controllers of orders 1 to 6 and ``N / 2`` random
ones, the test's seeds; the test runs ``N = 20``, the first of them), each loop through the test's
own check (the joint test at its margin and ``||KS||``, the block data against the loop, every
joint matrix semidefinite), and the KS-bounded ceiling at ``K = 1.0001 ||KS||`` of the three loops
of smallest ``||KS||``; printed: loops, checks failed (must be 0), the largest margin / ceiling.

Run:  python benchmarks/bench_falsify.py [--count 400] [--plants "paper z=1.281" ...]
      python benchmarks/bench_falsify.py --joint-ks 40
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_limits import FALSIFY_PLANTS, _random_controllers  # noqa: E402

from synth.analysis import delay_margin  # noqa: E402
from synth.errors import SynthError  # noqa: E402
from synth.limits import delay_margin_ceiling  # noqa: E402
from synth.lti import series  # noqa: E402


def study(name: str, count: int) -> dict:
    """Draw ``count`` controllers for plant ``name`` (the test's seed) and compare each margin with the ceiling."""
    P = FALSIFY_PLANTS[name]
    ceiling = delay_margin_ceiling(P).ceiling
    seed = 1 + zlib.crc32(name.encode()) % 1000  # the seed of the "many" test
    stable = refused = above = 0
    worst = 0.0
    for C in _random_controllers(P, count, seed):
        try:
            dm = delay_margin(series(P, C))
        except SynthError:  # |L(inf)| >= 1: not a delay-robust loop
            refused += 1
            continue
        if not dm.stable_at_zero:
            continue
        stable += 1
        worst = max(worst, dm.margin / ceiling)
        above += dm.margin > ceiling
    return {"ceiling": ceiling, "drawn": count, "stable": stable, "refused": refused, "worst": worst, "above": above}


def joint_ks_study(count: int) -> int:
    """The loops of the joint KS test, ``count`` candidates per plant; returns the number of failed checks."""
    from test_limits_joint_ks import COMPLEX_PLANT, PAPER, _check_ks_loop, _loops

    failed = 0
    print(f"{'plant':<10} {'loops':>6} {'failed':>7} {'worst m/c (3 smallest ||KS||)':>30} {'CPU s':>7}")
    for name, plant, seed in (("paper", PAPER, 11), ("complex", COMPLEX_PLANT, 12)):
        t0 = time.process_time()
        loops = _loops(plant, seed, count)
        bad = 0
        for i, (C, margin, peak, ks) in enumerate(loops):
            try:
                _check_ks_loop(plant, C, margin, peak, ks, with_s=i % 2 == 0)
            except AssertionError:
                bad += 1
        worst = 0.0
        for C, margin, peak, ks in sorted(loops, key=lambda row: row[3])[:3]:
            res = delay_margin_ceiling(plant, max_control_sensitivity=ks * 1.0001)
            worst = max(worst, margin / res.ceiling)
            bad += not margin <= res.ceiling <= res.pointwise_ceiling
        failed += bad
        print(f"{name:<10} {len(loops):>6} {bad:>7} {worst:>30.4f} {time.process_time() - t0:>7.1f}")
    return failed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=400, help="controllers per plant (default 400)")
    ap.add_argument("--plants", nargs="*", default=sorted(FALSIFY_PLANTS), help="plant names (default: all eight)")
    ap.add_argument("--joint-ks", type=int, default=0, metavar="N",
                    help="run the joint KS study with N candidates per plant instead")
    args = ap.parse_args(argv)
    if args.joint_ks:
        return 1 if joint_ks_study(args.joint_ks) else 0
    print(f"{'plant':<22} {'ceiling (s)':>12} {'drawn':>6} {'stable':>7} {'refused':>8} {'worst m/c':>10} "
          f"{'above':>6} {'CPU s':>7}")
    total = stable = above = 0
    worst = 0.0
    for name in args.plants:
        t0 = time.process_time()
        r = study(name, args.count)
        dt = time.process_time() - t0
        total += r["drawn"]
        stable += r["stable"]
        above += r["above"]
        worst = max(worst, r["worst"])
        print(f"{name:<22} {r['ceiling']:>12.6g} {r['drawn']:>6} {r['stable']:>7} {r['refused']:>8} "
              f"{r['worst']:>10.4f} {r['above']:>6} {dt:>7.1f}")
    print(f"total: {total} controllers, {stable} loops stable at zero delay, worst margin / ceiling "
          f"{worst:.4f}, {above} above the ceiling")
    return 1 if above or not math.isfinite(worst) else 0


if __name__ == "__main__":
    raise SystemExit(main())
