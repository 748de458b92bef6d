"""
A batch run on a tiny suite
===========================

``synth batch`` expands a suite file (problems x parameters) into runs, executes
the ones not yet in its SQLite store and can resume after an interruption. Here:
the delay margin of ``kappa C3`` for four gains, run in this process.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from synth.batch.runner import run_batch
from synth.batch.store import ResultStore
from synth.report.paths import problem_path

C3_FILE = problem_path("c3.toml")  # the paper's C3, shipped in the repository's problems/
work = Path(tempfile.mkdtemp(prefix="synth-batch-"))
suite = work / "tiny.toml"
suite.write_text(f"""
[suite]
name = "tiny-kappa"
task = "margin"
description = "kappa * C3 at four gains"

[grid]
problems = ["{C3_FILE.as_posix()}"]
kappa = [1.0, 1.05, 1.1, 1.15]
delay = [0.0]

[params]
h_max = 1.0
""")

summary = run_batch(suite, work / "runs.sqlite", workers=0, progress=False)
print(summary)

# %%
# The results live in the store; a second run finds them and does nothing.
with ResultStore(work / "runs.sqlite", readonly=True) as store:
    rows = store.rows(suite="tiny-kappa")
for r in rows:
    print({k: r[k] for k in sorted(r) if k in ("status", "params", "delay_margin")})

# %%
# The delay margin falls as the gain of C3 grows (the paper's Fig. 8, four points).
fig, ax = plt.subplots(figsize=(5, 3.5), layout="constrained")
ax.plot([r["params"]["kappa"] for r in rows], [r["delay_margin"] for r in rows], "o-")
ax.set_xlabel("gain kappa")
ax.set_ylabel("delay margin of kappa C3 (s)")
ax.grid(True, alpha=0.3)
