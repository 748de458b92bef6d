"""The README's Python example, run as written, then used the python-control way.

The loop ``L = series(P, C)`` of the README must be a python-control object on which
``control.stability_margins``, ``control.feedback`` and ``L * C`` work, and whose
figures agree with synth's exact analysis.
"""

import re
from pathlib import Path

import control
import matplotlib
import numpy as np
import pytest

from synth.analysis import closed_loop_poles, delay_margin, margins
from synth.lti import series, zpk

ROOT = Path(__file__).resolve().parents[1]


def readme_example() -> str:
    """The first ``python`` code block of README.md that builds ``L = series(P, C)``."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    for block in blocks:
        if "L = series(P, C)" in block:
            return block
    raise AssertionError("README.md has no Python example building L = series(P, C)")


@pytest.fixture(scope="module")
def readme_namespace():
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns: dict = {}
    exec(compile(readme_example(), "README.md", "exec"), ns)  # noqa: S102 - the project's own README
    plt.close("all")
    return ns


def test_readme_loop_is_a_python_control_object(readme_namespace):
    L = readme_namespace["L"]
    assert isinstance(L, control.TransferFunction)
    assert delay_margin(L).margin == pytest.approx(0.1602, abs=5e-5)  # the paper's C3 (eq. 14)


def test_feedback_of_readme_loop_has_synths_closed_loop_poles(readme_namespace):
    L = readme_namespace["L"]
    T = control.feedback(L)
    ours = np.sort_complex(closed_loop_poles(L))
    theirs = np.sort_complex(T.poles())
    assert ours.size == theirs.size == 7
    np.testing.assert_allclose(theirs, ours, rtol=1e-7)
    assert np.all(ours.real < 0)  # stable without delay, as the README says


def test_stability_margins_of_readme_loop_match_synths_margins(readme_namespace):
    L = readme_namespace["L"]
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L)
    m = margins(L)
    # python-control's gain margin is synth's at the same phase crossover
    i = int(np.argmin(np.abs(np.array(m.phase_crossover_frequencies) - wpc)))
    assert m.phase_crossover_frequencies[i] == pytest.approx(wpc, rel=1e-8)
    assert m.gain_margins[i] == pytest.approx(gm, rel=1e-8)
    j = int(np.argmin(np.abs(np.array(m.gain_crossover_frequencies) - wgc)))
    assert m.phase_margins_deg[j] == pytest.approx(pm, rel=1e-6, abs=1e-9)
    # every figure of returnall=True is one of synth's (python-control lists w = 0 too)
    gms, pms, _, wpcs, wgcs, _ = control.stability_margins(L, returnall=True)
    np.testing.assert_allclose(np.sort(wgcs), m.gain_crossover_frequencies, rtol=1e-8)
    np.testing.assert_allclose(pms[np.argsort(wgcs)], m.phase_margins_deg, rtol=1e-6)
    np.testing.assert_allclose(gms[np.argsort(wpcs)], m.gain_margins, rtol=1e-8)


def test_products_with_python_control_work_on_readme_loop(readme_namespace):
    L, C = readme_namespace["L"], readme_namespace["C"]
    LC = L * C
    assert isinstance(LC, control.TransferFunction)
    s = np.array([0.3j, 2.0j, 40.0j])
    np.testing.assert_allclose(LC(s), L(s) * C(s), rtol=1e-12)
    # synth analyses python-control's product like its own
    assert delay_margin(LC).margin == pytest.approx(delay_margin(series(L, C)).margin, rel=1e-9)


def test_factored_loop_is_a_state_space_with_exact_factors(readme_namespace):
    C = readme_namespace["C"]
    K = 1.1 * 3.0 ** 36
    G = zpk([], [-3.0] * 36, K)
    assert isinstance(G, control.StateSpace) and G.nstates == 36
    # the README's closed form: |G(jw)| = 1 at w = 3 sqrt(1.1^(1/18) - 1), margin from the phase
    w = 3.0 * np.sqrt(1.1 ** (1 / 18) - 1.0)
    assert delay_margin(G).margin == pytest.approx((np.pi - 36 * np.arctan(w / 3.0)) / w, rel=1e-9)
    # a product with a factored part is a StateSpace too, usable by python-control
    GC = series(zpk([], [-3.0, -5.0], 15.0), C)
    assert isinstance(GC, control.StateSpace)
    s = np.array([0.5j, 3.0j])
    ref = 15.0 / ((s + 3.0) * (s + 5.0)) * C(s)
    np.testing.assert_allclose(np.asarray(GC(s)).ravel(), ref, rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(control.feedback(GC).poles()),
                               np.sort_complex(closed_loop_poles(GC)), rtol=1e-7)
