"""synth hmax / hmax-curve / sensor."""

from __future__ import annotations

import json

import pytest

from synth.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_hmax_json_paper_number(capsys):
    code, out, _ = run(capsys, "hmax", "--z", "1.35", "--level", "0.95", "--json")
    assert code == 0
    d = json.loads(out)
    assert round(d["h_max"], 4) == 0.1728
    assert d["status"] == "ok" and d["weight"]["label"].startswith("paper")


def test_hmax_user_weight_and_text(capsys):
    code, out, _ = run(capsys, "hmax", "--z", "1.281", "--weight", "16.81,2.827")
    assert code == 0 and "h_max = 0.181" in out
    code, out, _ = run(capsys, "hmax", "--z", "1.281", "--weight", "10,2,0.0001", "--level", "0.95")
    assert code == 0 and "infeasible" in out


def test_hmax_curve_and_plot(capsys, tmp_path):
    png = tmp_path / "c.png"
    code, out, _ = run(capsys, "hmax-curve", "--z-range", "1.0:1.7", "--points", "15", "--level", "0.95",
                       "--plot", str(png), "--json")
    assert code == 0 and png.stat().st_size > 1000
    d = json.loads(out)
    assert len(d["z"]) == 15 and 1.33 < d["best"]["z"] < 1.38


def test_sensor(capsys):
    code, out, _ = run(capsys, "sensor", "--points", "31")
    assert code == 0 and "best sensor position lr = 0.5" in out


@pytest.mark.parametrize("argv, text", [
    (["hmax", "--z", "2.24"], "equals the pole p1"),
    (["hmax", "--z", "3"], "between the poles"),
    (["hmax", "--z", "1.281", "--level", "0"], "level"),
    (["hmax", "--z", "1.281", "--weight", "1,-2"], "unstable"),
    (["hmax-curve", "--z-range", "1:3"], "crosses a pole"),
])
def test_errors_one_line(capsys, argv, text):
    code, out, err = run(capsys, *argv)
    assert code == 2 and text in err and err.count("\n") == 1


def test_curve_out_and_quiet(capsys, tmp_path):
    """--out writes the same JSON that stdout gets; --quiet silences the progress lines."""
    argv = ["hmax-curve", "--z-range", "1.0:1.7", "--points", "7", "--level", "0.95", "--json"]
    code, out, err = run(capsys, *argv)
    assert code == 0 and "h_max(z) on 7 zeros" in err
    target = tmp_path / "curve.json"
    code, out2, err2 = run(capsys, *argv, "--out", str(target), "--quiet")
    assert code == 0 and out2 == "" and err2 == ""
    assert json.loads(target.read_text()) == json.loads(out)
