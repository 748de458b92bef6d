"""Closed-form derivatives of the NLP's grid rows against CasADi's automatic differentiation.

The grid rows' Jacobian and Lagrangian Hessian (synth.design.grid_derivatives)
replace CasADi's AD inside IPOPT; here they are compared with AD of the same
rows written independently (Horner in SX, the loop's plant symbolic), row by
row (the magnitude rows and the goals' logarithm rows) and then as the whole
NLP's ``jac_g`` / ``hess_lag`` against the ones CasADi generates itself, for
every row kind and goal kind, several plants, structures and orders, and two
plant blocks at once.
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from synth.design import nlp
from synth.design.grid_derivatives import (
    CoefficientDerivatives,
    GridRows,
    LogRows,
    grid_hessian,
    grid_jacobian,
    grid_values,
)
from synth.design.nlp import BoundRows, LoopModel, PlantBlock, Rows
from synth.design.parameterize import make_parameterization
from synth.lti import as_rational
from synth.plants import paper_plant
from synth.problems import load

C3 = load("problems/c3.toml").plant
CASES = [(C3, "general", 3), (C3, "general", 4), (paper_plant(1.7321), "general", 2),
         (paper_plant(1.7321), "pid", 2), (paper_plant(1.281), "leadlag", 2), (paper_plant(1.281), "paper", 1)]


def _horner(coeffs, w):
    re, im = 0, 0
    for c in coeffs:
        re, im = -im * w + c, re * w
    return re, im


def _random_point(par, rng):
    lin = np.array([k == "lin" for k in par._kinds])
    mid = np.where(lin, 0.0, 0.5 * (par.lb + par.ub))
    return mid + np.where(lin, 3.0, 1.0) * rng.uniform(-1, 1, par.size)


@pytest.mark.parametrize("plant, structure, order", CASES)
def test_row_derivatives_equal_automatic_differentiation(plant, structure, order):
    rng = np.random.default_rng(order + len(structure))
    par = make_parameterization(plant, structure, order)
    x, tau = ca.SX.sym("x", par.size), ca.SX.sym("tau")
    num, den = par.core(x)
    coef = CoefficientDerivatives(num, den, x)
    m = 16
    # every kind: |1 + L e^{-j rho tau}| (delay), |1 + L| (sensitivity), |L| (roll-off, guards)
    rows = GridRows(w=np.exp(rng.uniform(-3, 3, m)), rate=np.where(np.arange(m) % 3 == 0, rng.uniform(0, 4, m), 0.0),
                    G=rng.standard_normal(m) + 1j * rng.standard_normal(m), alpha=(np.arange(m) % 2).astype(float))
    exprs = []
    for w, rate, G, alpha in zip(rows.w, rows.rate, rows.G, rows.alpha):
        nr, ni = _horner(num, w)
        dr, di = _horner(den, w)
        cr, ci = (nr * dr + ni * di) / (dr * dr + di * di), (ni * dr - nr * di) / (dr * dr + di * di)
        lr, li = G.real * cr - G.imag * ci, G.real * ci + G.imag * cr
        c, s = ca.cos(rate * tau), ca.sin(rate * tau)
        er, ei = alpha + lr * c + li * s, li * c - lr * s
        exprs.append(er * er + ei * ei)
    # goal rows: ln|L|^2 - ln|1 + L|^2 (T), ln|F C|^2 - ln|1 + L|^2 (KS), -ln|1 + L|^2 (S), ln|L|^2 (L)
    k = 5
    wl, Gl, Fl = rows.w[:k], rows.G[:k], rng.standard_normal(k) + 1j * rng.standard_normal(k)
    zero, one = np.zeros(k), np.ones(k)
    mag = {"L": GridRows(w=wl, rate=zero, G=Gl, alpha=zero), "K": GridRows(w=wl, rate=zero, G=Fl, alpha=zero),
           "1+L": GridRows(w=wl, rate=zero, G=Gl, alpha=one)}
    kinds = {"T": (("L", 1.0), ("1+L", -1.0)), "KS": (("K", 1.0), ("1+L", -1.0)), "S": (("1+L", -1.0),),
             "L": (("L", 1.0),)}
    logs = [LogRows(terms=tuple((mag[t], sg) for t, sg in terms)) for terms in kinds.values()]
    for terms in kinds.values():
        for i in range(k):
            w = wl[i]
            nr, ni = _horner(num, w)
            dr, di = _horner(den, w)
            cr, ci = (nr * dr + ni * di) / (dr * dr + di * di), (ni * dr - nr * di) / (dr * dr + di * di)
            q = {}
            for name, beta in (("L", Gl[i]), ("K", Fl[i])):
                q[name] = (beta.real * cr - beta.imag * ci) ** 2 + (beta.real * ci + beta.imag * cr) ** 2
            q["1+L"] = (1 + Gl[i].real * cr - Gl[i].imag * ci) ** 2 + (Gl[i].real * ci + Gl[i].imag * cr) ** 2
            exprs.append(sum(sg * ca.log(q[t]) for t, sg in terms))
    pieces = [rows, *logs]
    size = m + k * len(logs)
    g, v, lam = ca.vertcat(*exprs), ca.vertcat(x, tau), ca.SX.sym("lam", size)
    ref = ca.Function("ref", [x, tau, lam], [g, ca.jacobian(g, v), ca.hessian(ca.dot(lam, g), v)[0]])
    for _ in range(3):
        xv, tv, lv = _random_point(par, rng), rng.uniform(0, 3), rng.standard_normal(size)
        g0, j0, h0 = (np.asarray(a) for a in ref(xv, tv, lv))
        np.testing.assert_allclose(grid_values(coef, pieces, xv, tv), g0.ravel(), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(grid_jacobian(coef, pieces, xv, tv), j0, rtol=1e-9, atol=1e-11 * np.abs(j0).max())
        h1 = grid_hessian(coef, pieces, xv, tv, lv)
        np.testing.assert_allclose(h1, h0, rtol=1e-9, atol=1e-11 * np.abs(h0).max())


def _block(plant, par, rng, *, shift=0.0):
    P = as_rational(plant, "plant")
    model = LoopModel(par, P.num, P.den)

    def G(w):
        s = 1j * np.asarray(w, float)
        return np.polyval(P.num, s) / np.polyval(P.den, s) * par.fixed_response(w)

    grid = np.exp(rng.uniform(-2, 2, 9) + shift)
    rows = Rows(delay_w=np.concatenate([grid[:4], grid[:2]]), delay_theta=rng.uniform(0.3, 1.0, 6),
                rolloff_w=grid[4:6] * 10, sens_w=grid[6:])
    # every goal kind, plain and weighted bounds, grid rows and a tracked maximum
    bounds = tuple(BoundRows(kind=kind, num=num, den=den, grid=np.exp(rng.uniform(-2, 2, 4)), peaks=peaks)
                   for kind, num, den, peaks in (("S", (0.5,), (1.0,), ()), ("T", (0.8,), (1.0,), (1.3,)),
                                                 ("KS", (0.01, 0.0), (0.1, 1.0), ()), ("L", (1.0,), (1.0,), ()),
                                                 ("C", (0.02,), (1.0,), ())))
    return PlantBlock(model=model, G=G, y0=rng.uniform(-0.5, 0.5, model.degree), rows=rows,
                      crossovers=((1.1, -2.0), (2.3, -2.5)), guards=((0.4, 0.0, 0.5), (5.0, 2.0, np.inf)),
                      peaks=(1.7,), extrema=((0.2, 1.5, np.inf),), bounds=bounds)


@pytest.mark.parametrize("plant, structure, order, delay_rows", [(*CASES[0], True), (*CASES[3], True),
                                                                (*CASES[5], True), (*CASES[2], False)])
def test_nlp_derivatives_equal_casadi_generated(plant, structure, order, delay_rows, monkeypatch):
    rng = np.random.default_rng(7)
    par = make_parameterization(plant, structure, order)
    blocks = [_block(plant, par, rng), _block(plant, par, rng, shift=0.5)]
    if not delay_rows:  # tau then enters no grid row
        blocks = [dataclasses.replace(b, rows=dataclasses.replace(b.rows, delay_w=np.zeros(0), delay_theta=np.zeros(0)))
                  for b in blocks]
    made = {}
    real_grid_derivatives, real_nlpsol = nlp._grid_derivatives, ca.nlpsol

    def keep(*args):
        made["functions"], made["callbacks"] = real_grid_derivatives(*args)
        return made["functions"], made["callbacks"]

    def capture(name, plugin, problem, opts):
        made["problem"] = problem
        return real_nlpsol(name, plugin, problem, opts)

    monkeypatch.setattr(nlp, "_grid_derivatives", keep)
    monkeypatch.setattr(ca, "nlpsol", capture)
    x0 = _random_point(par, rng)
    nlp.solve_gridded(blocks, x0, 0.3, delta=0.1, max_sensitivity=2.0, tau_bounds=(0.0, 5.0), max_iter=0)
    problem = made["problem"]
    auto = real_nlpsol("auto", "ipopt", problem, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    h_auto, j_auto = auto.get_function("nlp_hess_l"), auto.get_function("nlp_jac_g")
    h_mine, j_mine = made["functions"]["hess_lag"], made["functions"]["jac_g"]
    nz, ng = problem["x"].shape[0], problem["g"].shape[0]
    grid_rows = sum(len(b.rows.delay_w) + len(b.rows.rolloff_w) + len(b.rows.sens_w) + len(b.guards)
                    + sum(len(br.grid) for br in b.bounds) for b in blocks)
    assert h_mine.size1_in(3) == ng and ng > grid_rows
    jacobian_callback = {cb.name(): cb for cb in made["callbacks"]}["grid_jacobian"]
    assert jacobian_callback.size1_out(0) == grid_rows  # every grid row in closed form
    # the same structure as CasADi's own derivatives (the same KKT pattern for IPOPT)
    assert j_mine.sparsity_out(1) == j_auto.sparsity_out(1)
    assert h_mine.sparsity_out(0) == h_auto.sparsity_out(0)
    for _ in range(3):
        z = np.concatenate([_random_point(par, rng), rng.uniform(-0.5, 0.5, nz - par.size)])
        z[par.size + sum(len(b.y0) for b in blocks)] = rng.uniform(0.1, 2.0)  # tau
        z[-sum(b.frequency_count for b in blocks):] = np.exp(rng.uniform(-1, 1, sum(b.frequency_count for b in blocks)))
        lam = rng.standard_normal(ng)
        ha, hm = (np.asarray(f(z, [], 0.7, lam).full()) for f in (h_auto, h_mine))
        np.testing.assert_allclose(np.triu(hm), np.triu(ha), rtol=1e-9, atol=1e-11 * np.abs(ha).max())
        np.testing.assert_array_equal(np.tril(hm, -1), 0.0)
        ga, ja = (np.asarray(v.full()) for v in j_auto(z, []))
        gm, jm = (np.asarray(v.full()) for v in j_mine(z, []))
        np.testing.assert_allclose(gm, ga, rtol=1e-10, atol=1e-12 * np.abs(ga).max())
        np.testing.assert_allclose(jm, ja, rtol=1e-9, atol=1e-11 * np.abs(ja).max())


@pytest.mark.parametrize("plant, structure, order", [CASES[0], CASES[5]])
def test_goal_rows_equal_the_bound_functions(plant, structure, order):
    """The goals' grid rows of the NLP are ``ln r`` of :meth:`LoopModel.bound_function` (the plant symbolic)."""
    rng = np.random.default_rng(3)
    par = make_parameterization(plant, structure, order)
    block = _block(plant, par, rng)
    xs = ca.MX.sym("x", par.size)
    ys, tau = ca.MX.sym("y", len(block.y0)), ca.MX.sym("tau")
    freqs = ca.MX.sym("f", block.active(feasibility_only=False, bounded=True).frequency_count)
    grid = []
    g, _, _ = nlp.block_rows(block, xs, ys, tau, freqs, delta=0.1, max_sensitivity=2.0, grid=grid)
    pieces = [k for k, rows in grid if isinstance(rows, LogRows)]
    assert len(pieces) == len(block.bounds)
    rows = ca.Function("rows", [xs], [ca.vertcat(*[g[k] for k in pieces])])
    reference = ca.vertcat(*[block.model.bound_function(b.kind, b.num, b.den).map(len(b.grid))(xs, b.grid[None, :])[0].T
                             for b in block.bounds])
    reference = ca.Function("reference", [xs], [reference])
    for _ in range(3):
        xv = _random_point(par, rng)
        np.testing.assert_allclose(np.asarray(rows(xv)), np.asarray(reference(xv)), rtol=1e-10, atol=1e-10)
