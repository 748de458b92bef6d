"""The gridded NLP: maximize ``tau`` over a parameterization, solved by IPOPT.

Decision variables ``(x, y, tau)``: ``x`` the controller parameters, ``y``
the closed-loop poles (log parameters of stable factors, see below), ``tau``
the delay to be certified.  With ``G(jw) = P(jw) F(jw)`` precomputed and the
core ``n/d`` symbolic, ``L(jw) = G(jw) n(jw)/d(jw)``::

    maximize    tau
    subject to  |1 + L(jw_i) exp(-j w_i theta_i tau)|^2 >= delta^2    (delay rows)
                |L(jw_i)|^2 <= (1 - delta)^2                          (roll-off rows)
                |1 + L(jw_i)|^2 >= 1 / M^2                            (sensitivity rows)
                phi(sigma; x) / lead(x) = m(sigma; y)                 (nominal stability)
                bounds on x, y and tau

``phi = D_P F_den d + N_P F_num n`` is the closed-loop characteristic
polynomial at zero delay, written in ``sigma = s / w0``, and ``m(sigma; y)`` a
monic product of factors ``sigma^2 + e^{y_a} sigma + e^{y_b}`` and
``sigma + e^{y_c}``: every feasible point has a Hurwitz closed loop.

``L(jw)`` is one CasADi SX function of a single frequency mapped over the
distinct grid frequencies (``Function.map``); the rows are MX vector
expressions on top, so the graph stays small however many rows the adaptive
refinement adds.  Derivatives (exact Hessian) come from CasADi.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .parameterize import Parameterization, _pmul

PRINT_LEVEL = 0
EXPAND = False  # expanding the MX graph to SX was measured slower here (nlpsol construction dominates)

__all__ = ["Rows", "NLPSolution", "LoopModel", "solve_gridded", "group_stable_roots", "roots_to_y"]


@dataclass
class Rows:
    """The grid rows of one solve (frequencies in rad/s, ``h = theta tau``)."""

    delay_w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    delay_theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rolloff_w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sens_w: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def size(self) -> int:
        return len(self.delay_w) + len(self.rolloff_w) + len(self.sens_w)


@dataclass(frozen=True)
class NLPSolution:
    """Outcome of one IPOPT solve."""

    x: np.ndarray
    y: np.ndarray
    tau: float
    crossovers: np.ndarray
    success: bool
    return_status: str
    iterations: int
    time: float
    constraints: int


def group_stable_roots(roots: np.ndarray):
    """Split stable roots into quadratic factors (pairs) and at most one real root."""
    roots = np.asarray(roots, complex)
    tol = 1e-9
    cplx = [r for r in roots if r.imag > tol * max(1.0, abs(r))]
    real = sorted([r.real for r in roots if abs(r.imag) <= tol * max(1.0, abs(r))])
    quads = [(r.real, abs(r) ** 2) for r in cplx]  # s^2 - 2 Re s + |r|^2
    while len(real) >= 2:
        a, b = real.pop(0), real.pop(0)
        quads.append((0.5 * (a + b), a * b))
    return quads, real


def roots_to_y(roots: np.ndarray, w0: float) -> np.ndarray | None:
    """Log parameters ``y`` of the monic stable polynomial with these roots (in sigma = s/w0)."""
    roots = np.asarray(roots, complex) / w0
    if roots.size and np.max(roots.real) >= 0:
        return None
    quads, real = group_stable_roots(roots)
    y = []
    for re, prod in quads:
        y += [math.log(-2.0 * re), math.log(prod)]
    y += [math.log(-r) for r in real]
    return np.array(y)


def _poly_from_y(y, nq: int, nr: int):
    m = [1.0]
    for q in range(nq):
        m = _pmul(m, [1.0, ca.exp(y[2 * q]), ca.exp(y[2 * q + 1])])
    for r in range(nr):
        m = _pmul(m, [1.0, ca.exp(y[2 * nq + r])])
    return m


class LoopModel:
    """CasADi pieces for one (plant, parameterization): ``C(jw)`` and the closed-loop polynomial."""

    def __init__(self, par: Parameterization, plant_num: np.ndarray, plant_den: np.ndarray):
        self.par = par
        x = ca.SX.sym("x", par.size)
        w = ca.SX.sym("w")
        num, den = par.core(x)

        def horner(coeffs):
            re, im = 0, 0
            for c in coeffs:
                re, im = -im * w + c, re * w
            return re, im

        nr, ni = horner(num)
        dr, di = horner(den)
        dd = dr * dr + di * di
        self.fC = ca.Function("C", [x, w], [(nr * dr + ni * di) / dd, (ni * dr - nr * di) / dd])
        # full loop L(jw) = P(jw) F(jw) n(jw)/d(jw) at a symbolic frequency
        pn = np.polymul(plant_num, par.fixed_num)
        pd = np.polymul(plant_den, par.fixed_den)
        ar, ai = horner([float(c) for c in pn])
        br, bi = horner([float(c) for c in pd])
        bb = br * br + bi * bi
        gr = (ar * br + ai * bi) / bb
        gi = (ai * br - ar * bi) / bb
        cr = (nr * dr + ni * di) / dd
        ci = (ni * dr - nr * di) / dd
        lr = gr * cr - gi * ci
        li = gr * ci + gi * cr
        self.fL = ca.Function("L", [x, w], [lr, li])
        # |1 + L(jw)|^2 and its logarithmic slope d ln|1+L|^2 / d ln w (zero at a
        # local maximum of |S|: the tracked sensitivity peaks)
        fs = (1 + lr) ** 2 + li ** 2
        self.fS = ca.Function("S", [x, w], [fs, w * ca.jacobian(fs, w) / fs])
        # |L(jw)|^2 and its logarithmic slope (zero at a local extremum of |L|:
        # the tracked extrema that keep |L| on its side of 1)
        fm = lr ** 2 + li ** 2
        self.fM = ca.Function("Lmag", [x, w], [fm, w * ca.jacobian(fm, w) / fm])
        dpf = np.polymul(plant_den, par.fixed_den)
        npf = np.polymul(plant_num, par.fixed_num)
        phi = _padd_list(_pmul([float(c) for c in dpf], den), _pmul([float(c) for c in npf], num))
        n = len(phi) - 1
        w0 = par.w0
        # coefficients in sigma = s/w0, highest first: phi_k s^k = phi_k w0^k sigma^k
        phis = [phi[i] * w0 ** (n - i) for i in range(n + 1)]
        lead = phis[0]
        self.degree = n
        self.nq, self.nr = n // 2, n % 2
        self.fphi = ca.Function("phi", [x], [ca.vertcat(*[p / lead for p in phis[1:]])])
        self.plant_num, self.plant_den = plant_num, plant_den

    def closed_loop_roots(self, xv) -> np.ndarray:
        num, den = self.par.coefficients(xv)
        phi = np.polyadd(np.polymul(self.plant_den, den), np.polymul(self.plant_num, num))
        return np.roots(phi)


def _padd_list(a, b):
    n = max(len(a), len(b))
    a = [0] * (n - len(a)) + list(a)
    b = [0] * (n - len(b)) + list(b)
    return [p + q for p, q in zip(a, b)]


def solve_gridded(
    model: LoopModel,
    G,
    rows: Rows,
    x0: np.ndarray,
    y0: np.ndarray,
    tau0: float,
    *,
    delta: float,
    max_sensitivity: float | None,
    tau_bounds: tuple[float, float],
    max_iter: int = 300,
    feasibility_only: bool = False,
    crossovers: tuple = (),
    x_bounds: tuple | None = None,
    y_bounds: tuple | None = None,
    crossover_box: float = 4.0,
    guards: tuple = (),
    peaks: tuple = (),
    peak_box: float = 1.2,
    extrema: tuple = (),
    ipopt_options: dict | None = None,
) -> NLPSolution:
    """Solve the gridded NLP once with IPOPT from ``(x0, y0, tau0)``.

    ``G`` is a callable ``w -> P(jw) F(jw)``.  With ``feasibility_only`` the
    rows are dropped and only the closed-loop pole equalities are solved
    (phase one: a stabilizing start from a random point).  ``ipopt_options``
    (CasADi names, ``"ipopt.tol"``...) override the defaults below, e.g.
    :meth:`synth.design.DesignSettings.ipopt`; ``max_iter`` overrides theirs.
    """
    par = model.par
    t0 = time.perf_counter()
    n, ny = par.size, len(y0)
    cross = [] if feasibility_only else [(float(wc), float(ps)) for wc, ps in crossovers]
    nc = len(cross)
    pk = [] if (feasibility_only or max_sensitivity is None) else [float(w) for w in peaks]
    npk = len(pk)
    ext = [] if feasibility_only else [(float(a), float(b), float(c)) for a, b, c in extrema]
    nex = len(ext)
    z = ca.MX.sym("z", n + ny + 1 + nc + npk + nex)
    xs, ys, tau = z[:n], z[n:n + ny], z[n + ny]
    wcs = z[n + ny + 1:n + ny + 1 + nc]
    wps = z[n + ny + 1 + nc:n + ny + 1 + nc + npk]
    wes = z[n + ny + 1 + nc + npk:]
    g, lbg, ubg = [], [], []
    # nominal stability: coefficient matching, each row scaled by the start's magnitude
    ysx = ca.SX.sym("y", ny)
    mfun = ca.Function("m", [ysx], [ca.vertcat(*_poly_from_y(ysx, model.nq, model.nr)[1:])])
    m = mfun(ys)
    scale = np.maximum(1.0, np.abs(np.asarray(mfun(y0), float).ravel()))
    g.append((model.fphi(xs) - m) / scale)
    lbg.append(np.zeros(model.degree))
    ubg.append(np.zeros(model.degree))
    if not feasibility_only:
        wf = np.unique(np.concatenate([rows.delay_w, rows.rolloff_w, rows.sens_w]))
        if wf.size:
            Gf = G(wf)
            CR, CI = model.fC.map(len(wf))(xs, wf[None, :])
            LR = Gf.real[:, None] * CR.T - Gf.imag[:, None] * CI.T
            LI = Gf.real[:, None] * CI.T + Gf.imag[:, None] * CR.T
        if len(rows.delay_w):
            idx = np.searchsorted(wf, rows.delay_w)
            lr, li = LR[idx.tolist()], LI[idx.tolist()]
            ph = (rows.delay_w * rows.delay_theta) * tau
            c, s = ca.cos(ph), ca.sin(ph)
            er = 1 + lr * c + li * s
            ei = li * c - lr * s
            g.append(er * er + ei * ei)
            lbg.append(np.full(len(rows.delay_w), delta * delta))
            ubg.append(np.full(len(rows.delay_w), np.inf))
        if len(rows.rolloff_w):
            idx = np.searchsorted(wf, rows.rolloff_w).tolist()
            g.append(LR[idx] ** 2 + LI[idx] ** 2)
            lbg.append(np.full(len(rows.rolloff_w), -np.inf))
            ubg.append(np.full(len(rows.rolloff_w), (1 - delta) ** 2))
        if max_sensitivity is not None and len(rows.sens_w):
            idx = np.searchsorted(wf, rows.sens_w).tolist()
            g.append((1 + LR[idx]) ** 2 + LI[idx] ** 2)
            lbg.append(np.full(len(rows.sens_w), 1.0 / max_sensitivity ** 2))
            ubg.append(np.full(len(rows.sens_w), np.inf))
    if guards and not feasibility_only:
        # keep |L| on its side of 1 at the local extrema of |L| (no new crossover pair)
        gw = np.array([gd[0] for gd in guards])
        GL = model.fL.map(len(gw))(xs, gw[None, :])
        mag2 = (GL[0] ** 2 + GL[1] ** 2).T
        g.append(mag2)
        lbg.append(np.array([gd[1] for gd in guards]))
        ubg.append(np.array([gd[2] for gd in guards]))
    for k, (wc, psi0) in enumerate(cross):
        # gain crossover k: ln|L(j w_k)| = 0 and psi(w_k) >= w_k tau, with psi the
        # phase mod 2 pi on the branch centred at its value at the start
        lr, li = model.fL(xs, wcs[k])
        g.append(0.5 * ca.log(lr * lr + li * li))
        lbg.append([0.0]); ubg.append([0.0])
        ur = -(lr * math.cos(psi0) + li * math.sin(psi0))
        ui = -(li * math.cos(psi0) - lr * math.sin(psi0))
        psi = psi0 + ca.atan2(ui, ur)
        g.append(psi - wcs[k] * tau)
        lbg.append([0.0]); ubg.append([np.inf])
    for k in range(npk):
        # tracked local maximum of |S| (local reduction of the semi-infinite bound):
        # frequency v_k with d|1+L|^2/dw = 0 and |1+L(j v_k)|^2 >= 1/M^2
        fs, slope = model.fS(xs, wps[k])
        g.append(fs)
        lbg.append([1.0 / max_sensitivity ** 2]); ubg.append([np.inf])
        g.append(slope)
        lbg.append([0.0]); ubg.append([0.0])
    for k, (we, lo, hi) in enumerate(ext):
        # tracked local extremum of |L| (frequency u_k, d|L|^2/dw = 0) kept on its side of 1
        fm, slope = model.fM(xs, wes[k])
        g.append(fm)
        lbg.append([lo]); ubg.append([hi])
        g.append(slope)
        lbg.append([0.0]); ubg.append([0.0])
    gg = ca.vertcat(*g)
    f = 0 * tau if feasibility_only else -tau
    ylb = np.full(ny, math.log(1e-4))
    yub = np.full(ny, math.log(1e12))
    if y_bounds is not None:
        ylb, yub = np.maximum(ylb, y_bounds[0]), np.minimum(yub, y_bounds[1])
    xlb, xub = (par.lb, par.ub) if x_bounds is None else (np.maximum(par.lb, x_bounds[0]), np.minimum(par.ub, x_bounds[1]))
    wc0 = np.array([c[0] for c in cross])
    wp0 = np.array(pk)
    we0 = np.array([e[0] for e in ext])
    lbz = np.concatenate([xlb, ylb, [tau_bounds[0]], wc0 / crossover_box, wp0 / peak_box, we0 / peak_box])
    ubz = np.concatenate([xub, yub, [tau_bounds[1]], wc0 * crossover_box, wp0 * peak_box, we0 * peak_box])
    opts = {
        "ipopt.print_level": PRINT_LEVEL,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.acceptable_iter": 8,
        "ipopt.mu_strategy": "adaptive",
        "ipopt.max_cpu_time": 30.0,
        "expand": EXPAND,
    }
    if ipopt_options:
        opts.update(ipopt_options)
    opts["ipopt.max_iter"] = max_iter
    solver = ca.nlpsol("design", "ipopt", {"x": z, "f": f, "g": gg}, opts)
    zz0 = np.concatenate([np.clip(x0, xlb, xub), np.clip(y0, ylb, yub),
                          [min(max(tau0, tau_bounds[0]), tau_bounds[1])], wc0, wp0, we0])
    sol = solver(x0=zz0, lbx=lbz, ubx=ubz, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    st = solver.stats()
    zs = np.asarray(sol["x"], float).ravel()
    return NLPSolution(
        x=zs[:n], y=zs[n:n + ny], tau=float(zs[n + ny]), crossovers=zs[n + ny + 1:n + ny + 1 + nc], success=bool(st.get("success", False)),
        return_status=str(st.get("return_status", "")), iterations=int(st.get("iter_count", 0)),
        time=time.perf_counter() - t0, constraints=int(gg.shape[0]),
    )
