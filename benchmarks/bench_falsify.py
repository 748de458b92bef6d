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

Run:  python benchmarks/bench_falsify.py [--count 400] [--plants "paper z=1.281" ...]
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=400, help="controllers per plant (default 400)")
    ap.add_argument("--plants", nargs="*", default=sorted(FALSIFY_PLANTS), help="plant names (default: all eight)")
    args = ap.parse_args(argv)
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
