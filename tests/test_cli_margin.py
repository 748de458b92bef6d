"""The `synth margin` command: text, JSON and one-line errors with exit status 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def synth(*args):
    return subprocess.run([sys.executable, "-m", "synth.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_margin_of_c3_text():
    r = synth("margin", "problems/c3.toml")
    assert r.returncode == 0, r.stderr
    assert "delay margin: 0.1602 s" in r.stdout
    assert "stable for delays in [0, 0.1602)" in r.stdout


def test_margin_json_parses():
    r = synth("margin", "problems/c3.toml", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["delay_margin"] == pytest.approx(0.1602, abs=1e-4)
    assert d["stability_intervals"]["intervals"][0][0] == 0.0
    assert d["peak_sensitivity"] == pytest.approx(740.6, rel=1e-3) and d["stable"] is True
    assert d["controller"]["den"][0] == pytest.approx(1.0)
    assert d["ko"] == 1.0


def test_margin_from_coefficients():
    r = synth("margin", "--plant-num", "1", "--plant-den", "1,-1", "--controller-num", "2",
              "--controller-den", "1", "--json")
    d = json.loads(r.stdout)
    assert d["delay_margin"] == pytest.approx(0.604599788078, rel=1e-9)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["margin", "problems/none.toml"], "no such problem file"),
        (["margin", "--plant-num", "1,2,3", "--plant-den", "1,1", "--controller-num", "1",
          "--controller-den", "1"], "improper"),
        (["margin", "--plant-num", "nan", "--plant-den", "1,1", "--controller-num", "1",
          "--controller-den", "1"], "NaN"),
        (["margin", "--plant-num", "1,0", "--plant-den", "1,1", "--controller-num", "2",
          "--controller-den", "1"], "|L(inf)|"),
        (["margin", "--plant-num", "1", "--plant-den", "1,1"], "no controller"),
        (["margin", "--nope"], "unrecognized arguments"),
    ],
)
def test_bad_input_one_line_exit_2(args, fragment):
    r = synth(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert fragment in lines[0]
    assert "Traceback" not in r.stderr


def test_margin_out_file_matches_stdout(tmp_path):
    target = tmp_path / "m.txt"
    r = synth("margin", "problems/c3.toml", "--out", str(target))
    assert r.returncode == 0 and r.stdout == ""
    assert "delay margin: 0.1602 s" in target.read_text()


def test_margin_nyquist_plot(tmp_path):
    """--plot writes a readable PNG of the Nyquist curve; the JSON names it."""
    png = tmp_path / "nyquist.png"
    r = synth("margin", "problems/c3.toml", "--delay", "0.1", "--plot", str(png), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["plot"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
