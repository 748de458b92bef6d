"""Problem files: the shipped cases load to the paper's systems; bad files name file and key."""

from pathlib import Path

import numpy as np
import pytest

from paper_cases import c3, co1, plant
from synth.errors import ProblemFileError
from synth.problems import load, load_dir, loads

ROOT = Path(__file__).resolve().parents[1]


def same_tf(a, b, w=np.array([0.1, 1.0, 7.0, 300.0])):
    np.testing.assert_allclose(a(1j * w), b(1j * w), rtol=1e-7)


def test_shipped_problems_are_the_paper_systems():
    p = load(ROOT / "problems" / "c3.toml")
    same_tf(p.plant, plant())
    same_tf(p.controller, c3())
    same_tf(load(ROOT / "problems" / "kappa_c3.toml").controller, c3(1.09))
    same_tf(load(ROOT / "problems" / "co1.toml").controller, co1())
    assert p.z == 1.281 and p.ko == 1.0


def test_every_shipped_problem_loads():
    probs = load_dir(ROOT / "problems")
    assert len(probs) >= 4
    assert all(pr.plant is not None for pr in probs)


def test_acrobot_problem_has_its_zero():
    p = load(ROOT / "problems" / "acrobot_lr053.toml")
    assert p.z == pytest.approx(1.356, abs=1e-3) and p.family == "acrobot"


BASE = """
name = "t"
[plant]
family = "paper"
z = 1.281
"""


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("name = 't'\n", "missing table [plant]"),
        (BASE.replace('"paper"', '"spaceship"'), "'plant.family'"),
        (BASE.replace("1.281", '"abc"'), "'plant.z': expected a number"),
        (BASE.replace("1.281", "2.24"), "equals the pole p1"),
        (BASE + "colour = 1\n", "unknown key 'plant.colour'"),
        (BASE + "[controller]\nnum = [1, 2, 3]\nden = [1, 1]\n", "improper"),
        (BASE + "[controller]\nnum_factors = [[1, 'x']]\n", "'controller.num_factors[0]'"),
        (BASE + "[controller]\nnum = [nan]\nden = [1, 1]\n", "finite"),
        ("this is = = not toml", "not valid TOML"),
        (BASE + "[analysis]\nhorizon = -1\n", "'analysis.horizon': expected a positive number"),
        (BASE.replace('family = "paper"\nz = 1.281', 'family = "acrobot"\nlr = 3.0'), "outside link 2"),
    ],
)
def test_bad_problem_files_name_the_key(text, fragment):
    with pytest.raises(ProblemFileError) as exc:
        loads(text, "bad.toml")
    msg = str(exc.value)
    assert msg.startswith("bad.toml")
    assert fragment in msg


def test_missing_file(tmp_path):
    with pytest.raises(ProblemFileError, match="no such problem file"):
        load(tmp_path / "nope.toml")
