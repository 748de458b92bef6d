"""Start-up time of the ``synth`` command line (not a timed test: it prints the times).

Each command runs ``--repeat`` times in a fresh interpreter; the median and the
minimum wall times are printed, with the modules that cost the most to import
(from ``python -X importtime``) of ``synth margin``.

    python benchmarks/bench_startup.py [--repeat 5]

Timings on a shared machine vary with its load; compare commands within one run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COMMANDS = (
    ("python -c pass", ["-c", "pass"]),
    ("import synth.cli", ["-c", "import synth.cli"]),
    ("synth --help", ["-m", "synth.cli", "--help"]),
    ("synth margin --help", ["-m", "synth.cli", "margin", "--help"]),
    ("import control (floor of every analysis command)", ["-c", "import control"]),
    ("synth margin problems/c3.toml", ["-m", "synth.cli", "margin", "problems/c3.toml"]),
)


def wall_times(args: list[str], repeat: int, env: dict) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], cwd=ROOT, env=env, check=True, capture_output=True)
        out.append(time.perf_counter() - t0)
    return out


def top_imports(args: list[str], env: dict, count: int = 8) -> list[tuple[float, str]]:
    r = subprocess.run([sys.executable, "-X", "importtime", *args], cwd=ROOT, env=env, capture_output=True,
                       text=True, check=True)
    rows = []
    for line in r.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cum, name = line.split("|")
            if cum.strip().isdigit() and "." not in name.strip():  # packages, at any depth
                rows.append((int(cum) / 1e6, name.strip()))
    return sorted(rows, reverse=True)[:count]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per command (default 5)")
    opts = ap.parse_args()
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    print(f"{'command':<52} {'median s':>9} {'min s':>7}")
    for label, args in COMMANDS:
        t = wall_times(args, opts.repeat, env)
        print(f"{label:<52} {statistics.median(t):9.3f} {min(t):7.3f}")
    print("\nlargest package imports of `synth margin problems/c3.toml` (cumulative s):")
    for secs, name in top_imports(["-m", "synth.cli", "margin", "problems/c3.toml"], env):
        print(f"  {secs:7.3f}  {name}")


if __name__ == "__main__":
    main()
