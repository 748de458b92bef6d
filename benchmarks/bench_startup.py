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


#: Modules whose cumulative import time is printed for ``synth margin`` (absent ones are not imported).
WATCHED = ("numpy", "scipy.linalg", "scipy.optimize", "scipy.signal", "control", "matplotlib", "tomllib",
           "synth.cli", "synth.problems", "synth.lti", "synth.loop", "synth.analysis")


def import_times(args: list[str], env: dict) -> dict[str, float]:
    """Cumulative import time (s) of every module ``python -X importtime`` reports for ``args``."""
    r = subprocess.run([sys.executable, "-X", "importtime", *args], cwd=ROOT, env=env, capture_output=True,
                       text=True, check=True)
    out: dict[str, float] = {}
    for line in r.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cum, name = line.split("|")
            if cum.strip().isdigit():
                out[name.strip()] = int(cum) / 1e6
    return out


def top_imports(args: list[str], env: dict, count: int = 8) -> list[tuple[float, str]]:
    rows = [(t, name) for name, t in import_times(args, env).items() if "." not in name]  # packages, any depth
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
    margin = ["-m", "synth.cli", "margin", "problems/c3.toml"]
    print("\nlargest package imports of `synth margin problems/c3.toml` (cumulative s):")
    for secs, name in top_imports(margin, env):
        print(f"  {secs:7.3f}  {name}")
    times = import_times(margin, env)
    print("\nwatched modules (cumulative s; 'not imported' is the goal for control, matplotlib, scipy.signal):")
    for name in WATCHED:
        print(f"  {name:<18} " + (f"{times[name]:7.3f}" if name in times else "not imported"))


if __name__ == "__main__":
    main()
