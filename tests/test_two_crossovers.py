"""The two-crossover bound of ``benchmarks/orders_two_crossovers.py`` (quoted in the README) against
a second computation: a linear program over ``ln |L|`` on a log-frequency grid, with the phase at
each crossover from Bode's relation integrated by parts, the Nyquist passage and each crossover's
delay as linear constraints. Its value at fixed crossovers is the closed form's (the closed form is
the LP's optimum with the lead placed infinitely far below the crossovers), and a designed loop's
phases at its crossovers are what the kernel predicts from its magnitude."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from orders_two_crossovers import phase_of_allpass, two_crossover_bound  # noqa: E402

from synth.lti import as_rational  # noqa: E402
from synth.loop import as_loop  # noqa: E402
from synth.plants import paper_plant  # noqa: E402

NU = np.linspace(math.log(1e-8), math.log(1e5), 1501)
DNU = NU[1] - NU[0]


def bode_kernel(w):
    """``psi(w_i) = sum_j ln|L|(nu_j) K[i, j]`` at frequencies where ``ln|L| = 0``."""
    d = NU[None, :] - np.log(np.asarray(w, float))[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        K = np.sign(d) / np.sinh(np.abs(d)) * DNU / math.pi
    return np.where(np.isfinite(K), K, 0.0)  # a node on a crossover carries ln|L| = 0 there


def lp_bound(g, w1, w2, K):
    """Largest ``h`` of a two-crossover loop with crossovers ``w1 < w2`` and passage multiple ``K``."""
    inside = (NU > math.log(w1)) & (NU < math.log(w2))
    sign = np.where(inside, 1.0, -1.0)
    Kr = bode_kernel([w1, w2]) * sign[None, :]
    g1, g2 = g(np.array([w1, w2]))
    # variables (h, u >= 0), ln|L| = sign u; rows: phase at w1 below K (and above K - 2 pi + h w1),
    # phase at w2 at least K + h w2 (and below K + 2 pi)
    A = [np.concatenate([[0.0], Kr[0]]), np.concatenate([[w1], -Kr[0]]),
         np.concatenate([[w2], -Kr[1]]), np.concatenate([[0.0], Kr[1]])]
    b = [K - g1, g1 - (K - 2 * math.pi), g2 - K, K + 2 * math.pi - g2]
    c = np.zeros(NU.size + 1)
    c[0] = -1.0
    r = linprog(c, A_ub=np.array(A), b_ub=np.array(b), bounds=[(0, 10)] + [(0, None)] * NU.size, method="highs")
    return r.x[0] if r.status == 0 else -math.inf


@pytest.mark.parametrize("z, zeros", [(1.281, []), (1.7321, [30.3])])
def test_closed_form_against_the_linear_program(z, zeros):
    """At the closed form's maximizing crossovers the LP reaches the same margin (to the grid's
    truncation, 1e-7 relative), and no other crossover pair nearby does better than the closed form."""
    g = phase_of_allpass([z] + zeros, [2.24, 6.101])
    H, w1, w2, K = two_crossover_bound(g)
    w1 = max(w1, 1e-3)  # z = 1.7321: the supremum is approached as w1 -> 0 (grid edge)
    assert lp_bound(g, w1, w2, K) == pytest.approx(H, rel=1e-6)
    for f1, f2 in ((0.8, 1.0), (1.25, 1.0), (1.0, 0.9), (1.0, 1.1)):
        assert lp_bound(g, w1 * f1, w2 * f2, K) <= H * (1 + 1e-9)


def test_kernel_predicts_a_designed_loops_phase():
    """The order-8 design at z = 1.281: the phases at its four gain crossovers are the all-pass
    phase plus the kernel applied to ``ln |L|`` (up to the constant pi of the sign), to 1e-4 rad."""
    rows = json.loads((ROOT / "benchmarks" / "results" / "orders_beyond.json").read_text())["rows"]
    c = rows["z1.281/o8"]["controller"]
    P = as_rational(paper_plant(1.281))
    num, den = np.polymul(P.num, c["num"]), np.polymul(P.den, c["den"])
    loop = as_loop((num, den))
    wc = loop.level_crossings(1.0)
    assert len(wc) == 4
    w = np.exp(NU)
    ell = np.log(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)))
    predicted = phase_of_allpass([1.281], [2.24, 6.101])(wc) + bode_kernel(wc) @ ell
    actual = np.angle(loop.freqresp(wc))
    diff = np.mod(predicted - actual + math.pi, 2 * math.pi) - math.pi
    assert np.all(np.abs(np.abs(diff) - math.pi) < 1e-4)
