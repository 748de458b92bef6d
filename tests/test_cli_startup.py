"""Start-up structure of the CLI: ``synth --help`` imports no heavy library and no command module.

Structural checks (``sys.modules`` in a fresh interpreter), not timings: the
times are printed by ``benchmarks/bench_startup.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("matplotlib", "cvxpy", "casadi", "dask", "distributed")

PROBE = """
import contextlib, io, json, sys
import synth.cli
from synth.cli import main
argv = json.loads(sys.argv[1])
if argv is not None:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    assert code == 0, code
print(json.dumps(sorted(sys.modules)))
"""


def imported_after(argv) -> set[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv)], check=False, capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    return set(json.loads(r.stdout))


def top_level(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


@pytest.mark.parametrize("argv", [None, ["--help"]], ids=["import", "help"])
def test_import_and_help_load_no_heavy_library(argv):
    mods = imported_after(argv)
    assert not top_level(mods) & {*HEAVY, "control", "scipy", "numpy"}
    commands = {m for m in mods if m.startswith("synth.cli.")} - {"synth.cli._common"}
    assert commands == set(), commands  # no command module for the top-level help


def test_help_lists_every_command_of_the_table(capsys):
    from synth.cli import COMMANDS, main

    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in COMMANDS)
    assert "exit status: 0 ok; 1" in " ".join(out.split())


def test_margin_loads_no_optimizer_or_cluster():
    mods = top_level(imported_after(["margin", str(ROOT / "problems" / "c3.toml")]))
    assert not mods & {"cvxpy", "casadi", "dask", "distributed"}


@pytest.mark.parametrize("argv", [["margin", "problems/c3.toml"], ["margin", "problems/c3.toml", "--json"],
                                  ["margin", "--plant-num", "1,0,-1.64", "--plant-den", "1,0,-42.2,0,186.8",
                                   "--controller-num", "1", "--controller-den", "1"]],
                         ids=["text", "json", "coefficients"])
def test_margin_does_not_import_python_control(argv):
    # python-control loads matplotlib and scipy.signal at import (about a second): the analysis of a
    # coefficient loop needs none of them, nor scipy.optimize (its brackets are bisected)
    mods = imported_after([str(ROOT / a) if a.endswith(".toml") else a for a in argv])
    assert not top_level(mods) & {*HEAVY, "control"}
    assert not {m for m in mods if m.split(".")[:2] in (["scipy", "signal"], ["scipy", "optimize"])}


def test_command_help_imports_only_its_module():
    mods = imported_after(["margin", "--help"])
    assert {m for m in mods if m.startswith("synth.cli.")} == {"synth.cli._common", "synth.cli.margin"}
    assert not top_level(mods) & set(HEAVY)
