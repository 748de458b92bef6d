"""Nonlinear acrobot simulations: the closed-form Jacobian against finite differences (same process).

    python benchmarks/bench_simulate.py [--cases z1.281/o3,z1.281-M13/o3] [--duration 3]

The stored margin-optimal designs of ``benchmarks/results/orders.json`` (controller poles
near 5e5 rad/s: a stiff loop for the implicit solver) run the nonlinear acrobot at the sensor
position of their zero, at 0.5x and 1.5x their exact delay margin, with the report's settings
(``x0 = 1e-3`` rad, ``rtol = 1e-6``, ``atol = 1e-12``), once with the finite-difference Jacobian
of scipy's Radau (``synth.simulate.JACOBIAN = False``, the previous behaviour) and once with the
closed-form one.  Printed: CPU seconds of each, their ratio, both verdicts and the largest
difference of ``theta1`` relative to its peak.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import synth.simulate as sim
from synth.analysis import delay_margin
from synth.lti import Rational, series
from synth.plants import acrobot, sensor_positions_for_zero

ROWS = Path(__file__).resolve().parent / "results" / "orders.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="z1.281/o3,z1.281-M13/o3")
    ap.add_argument("--duration", type=float, default=3.0)
    args = ap.parse_args(argv)
    rows = json.loads(ROWS.read_text())["rows"]
    print(f"{'design':16s} {'delay':>7s} | {'fd cpu':>7s} {'closed':>7s} {'ratio':>6s} | verdicts (fd, closed) | "
          f"{'max dtheta1':>11s}")
    total = [0.0, 0.0]
    for name in args.cases.split(","):
        row = rows[name]
        (lr,) = sensor_positions_for_zero(row["z"])
        ko = acrobot(lr).num[0][0][0]
        C = Rational(np.array(row["controller"]["num"]) / ko, np.array(row["controller"]["den"]))
        dm = delay_margin(series(acrobot(lr), C)).margin
        for f in (0.5, 1.5):
            kw = dict(lr=lr, delay=f * dm, duration=args.duration, x0=(1e-3, 0.0, 0.0, 0.0), samples=301,
                      settle_tolerance=0.05, settle_window=0.3, rtol=1e-6, atol=1e-12)
            out, cpu = [], []
            for flag in (False, True):
                sim.JACOBIAN = flag
                c0 = time.process_time()
                out.append(sim.simulate(C, **kw))
                cpu.append(time.process_time() - c0)
            sim.JACOBIAN = True
            total[0] += cpu[0]
            total[1] += cpu[1]
            n = min(out[0].t.size, out[1].t.size)
            d = float(np.max(np.abs(out[0].theta1[:n] - out[1].theta1[:n])) / np.max(np.abs(out[0].theta1)))
            print(f"{name:16s} {f * dm:7.4f} | {cpu[0]:7.2f} {cpu[1]:7.2f} {cpu[1] / cpu[0]:6.2f} | "
                  f"{out[0].status.value}, {out[1].status.value} | {d:11.2e}", flush=True)
    print(f"total CPU: finite differences {total[0]:.1f} s, closed form {total[1]:.1f} s, "
          f"ratio {total[1] / total[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
