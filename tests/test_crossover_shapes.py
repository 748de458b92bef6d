"""The loop-shape program of ``benchmarks/orders_crossover_shapes.py`` (quoted in the README) against
independent computations: the phase of rational outer functions, the closed form of the
two-crossover bound, synth's exact delay margin of a designed loop, and the certified ceiling."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from orders_crossover_shapes import best_margin, log_grid, phase_kernel  # noqa: E402
from orders_two_crossovers import phase_of_allpass, two_crossover_bound  # noqa: E402

from synth.analysis import delay_margin  # noqa: E402
from synth.limits import delay_margin_ceiling  # noqa: E402
from synth.lti import as_rational  # noqa: E402
from synth.loop import as_loop  # noqa: E402
from synth.plants import paper_plant  # noqa: E402

POLES = [2.24, 6.101]


def _outer(scale):
    """An outer function with ``|M| -> 1`` at both ends and its crossings of ``|M| = 1``, frequencies times ``scale``."""
    num = np.polymul([1, 0.4 * scale, 4 * scale**2], [1, 3 * scale, scale**2])
    den = np.polymul([1, 5 * scale, 4 * scale**2], [1, 0.5 * scale, scale**2])
    ell = lambda w: np.log(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)))  # noqa: E731
    w = np.logspace(-3, 3, 6001) * scale
    v = ell(w)
    cross = [brentq(ell, w[i], w[i + 1]) for i in np.flatnonzero(np.sign(v[1:]) != np.sign(v[:-1]))]
    return num, den, ell, cross


@pytest.mark.parametrize("scale", [1.0, 1e2, 1e-2])
def test_kernel_gives_the_phase_of_an_outer_function(scale):
    """The phase the kernel computes from the sampled magnitude converges to the true phase at the
    crossing like step^2 (the interpolation's error), in every time unit."""
    num, den, ell, cross = _outer(scale)
    assert len(cross) == 1
    true = np.angle(np.polyval(num, 1j * cross[0]) / np.polyval(den, 1j * cross[0]))
    errors = []
    for step in (0.04, 0.02, 0.01):
        nu, idx = log_grid(cross, step)
        values = ell(np.exp(nu))
        values[idx] = 0.0
        errors.append(abs(phase_kernel(nu, idx[0]) @ values - true))
    assert errors[-1] < 2e-4
    assert 3.0 < errors[0] / errors[1] < 5.0 and 3.0 < errors[1] / errors[2] < 5.0


@pytest.mark.parametrize("z, zeros", [(1.281, []), (1.7321, [30.3])])
def test_two_crossovers_reach_the_closed_form(z, zeros):
    """At the closed form's maximizing crossovers the program reaches the closed form's margin
    (from below: the magnitudes are on a grid) to 1e-6 s."""
    g = phase_of_allpass([z] + zeros, POLES)
    H, w1, w2, _ = two_crossover_bound(g)
    v = best_margin(g, [w1, w2])
    assert H - 1e-6 < v <= H + 1e-9


def test_finer_grid_never_lowers_the_margin_and_four_crossovers_stay_under_the_ceiling():
    """A finer grid holds every coarser magnitude, so it can only raise the value (to the linear
    program solver's tolerance, 1e-6 relative); at the four-crossover optimum the value is above
    the two-crossover bound and below the certified ceiling, which every stable loop must respect."""
    g = phase_of_allpass([1.281], POLES)
    wc = [0.11847, 0.44259, 1.06722, 5.66972]
    coarse = best_margin(g, wc, step=0.04)
    fine = best_margin(g, wc, step=0.02)
    assert fine >= coarse * (1 - 1e-6)
    H = two_crossover_bound(g)[0]
    ceiling = delay_margin_ceiling(paper_plant(1.281)).ceiling
    assert H + 2e-4 < fine < ceiling


def test_bands_and_phases_give_a_designed_loops_exact_margin():
    """The order-8 design's loop (four crossovers): its magnitude on the grid, through the kernel,
    gives the phases at its crossovers, and the band rule of the program turns them into the delay
    margin synth computes exactly (to the interpolation's error)."""
    row = json.loads((ROOT / "benchmarks" / "results" / "orders_beyond.json").read_text())["rows"]["z1.281/o8"]
    P = as_rational(paper_plant(1.281))
    num = np.polymul(P.num, row["controller"]["num"])
    den = np.polymul(P.den, row["controller"]["den"])
    loop = as_loop((num, den))
    wc = loop.level_crossings(1.0)
    assert len(wc) == 4
    nu, idx = log_grid(wc, 0.005)
    values = np.log(np.abs(np.polyval(num, 1j * np.exp(nu)) / np.polyval(den, 1j * np.exp(nu))))
    values[idx] = 0.0
    # the grid ends at 1e-5 and 1e5 rad/s: the loop's magnitude beyond is ln|L(0)| and its roll-off
    phases = phase_of_allpass([1.281], POLES)(wc) + np.array([phase_kernel(nu, i) @ values for i in idx])
    L0 = np.polyval(num, 0) / np.polyval(den, 0)
    critical = 0.0 if L0 < 0 else math.pi
    # distance of each phase above the critical line below it, over the crossover frequency
    h = min(np.mod(phases - critical, 2 * math.pi) / wc)
    assert h == pytest.approx(delay_margin(loop).margin, abs=2e-3)


@pytest.mark.parametrize("t", [1e2, 1e-2])
def test_margin_is_time_scale_covariant(t):
    """Frequencies times ``t`` (poles, zero, crossovers) divide the margin by ``t``: the grid moves
    with the crossovers, so the program is the same one in another time unit."""
    wc = np.array([0.11847, 0.44259, 1.06722, 5.66972])
    base = best_margin(phase_of_allpass([1.281], POLES), wc, step=0.04)
    scaled = best_margin(phase_of_allpass([1.281 * t], [p * t for p in POLES]), wc * t, step=0.04)
    assert scaled * t == pytest.approx(base, rel=1e-7)


def test_a_passage_inside_the_solvers_tolerance_is_not_a_loop():
    """Crossovers at 1e-12 and 3e-8 rad/s have phases within 1e-8 rad of the critical line, inside
    the MIP solver's feasibility tolerance: the solver's own ``h`` there was 1.1 to 2.2 s, six to
    twelve times the certified ceiling. The margin is taken from the loop's exact phases, which
    refuse that passage, so nothing above the ceiling comes out."""
    g = phase_of_allpass([1.7321], POLES)
    ceiling = delay_margin_ceiling(paper_plant(1.7321)).ceiling
    assert best_margin(g, [8.846e-13, 2.687e-08, 3.356e-4, 2.9]) < ceiling
    assert best_margin(g, [0.003216, 4.506]) == pytest.approx(0.1744585, abs=1e-6)


def test_on_a_plant_not_tuned_on_four_crossovers_beat_the_two_crossover_bound():
    """z = 10 (the zero above both unstable poles): with a loose gain bound the program reaches the
    closed form at two crossovers, and four crossovers beat it by 6 %, still under the ceiling; so
    the program finds extra-crossover gains where they exist (on the paper's plants they are 3e-4 s
    and 0)."""
    g = phase_of_allpass([10.0], POLES)
    H, w1, w2, _ = two_crossover_bound(g)
    assert best_margin(g, [w1, w2], critical=math.pi, log_gain_bound=1000.0) == pytest.approx(H, abs=1e-6)
    four = best_margin(g, [0.5602, 1.325, 2.167, 6.074], critical=math.pi, log_gain_bound=1000.0)
    assert 1.05 * H < four < delay_margin_ceiling(paper_plant(10.0)).ceiling
