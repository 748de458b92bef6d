"""The best delay margin any stable controller reaches with a given number of gain crossovers.

    python benchmarks/orders_crossover_shapes.py [--z 1.281,1.7321] [--shapes 2,3,4] [--step 0.02] [--max-slope S]
        [--log-gain-bound 20] [--controller-zero A ...]

Issue 12 asks for order-6 margins of 0.225 s (z = 1.281) and 0.178 s (z = 1.7321); every design
stops at 0.2149 s and 0.1749 s, the two-crossover bound of ``orders_two_crossovers.py``. This
script asks the question for loops with more crossovers, over *every* stable controller, of any
order, whose right-half-plane zeros are given (none, or the one the designs place).

The loop of a stable controller is ``L = B M``: ``B`` the all-pass of the plant's unstable poles
and right-half-plane zeros and of the controller's right-half-plane zeros, ``M = P_o C_o`` outer.
Every outer ``M`` with enough roll-off comes from a stable controller (``C_o = M / P_o`` is stable
because ``P_o`` is outer), so ``ln |L| = ln |M|`` is a free function, and the phase is
``arg L = arg B + arg M`` with ``arg M`` its Hilbert transform (Bode's gain-phase relation). In
the log frequency ``nu = ln w``, integrated by parts, at a frequency ``nu0`` where
``ln |L| = 0``::

    arg M(j w0) - arg M(0) = (1/pi) int ln|L|(nu) / sinh(nu - nu0) dnu.

Here ``ln |L|`` is piecewise linear on a grid of step ``--step`` in ``nu`` (from 1e4 times
below the lowest crossover to 1e4 times above the highest, the crossovers among the nodes,
``ln |L| = 0`` outside), and the integral of each linear piece
against the kernel is computed by 10-point Gauss-Legendre quadrature, to 1e-11 rad per unit of
``ln |L|`` summed over the nodes (against 30 points) for these smooth integrands (the kernel's
pole sits on a crossover node, where ``ln |L| = 0``). So
the phase at each crossover is a linear function of the node values, *exactly* the phase of that
piecewise-linear magnitude, not a discretization of it.

For a loop with crossovers ``w_1 < ... < w_n`` (``|L| > 1`` on alternate intervals, ``< 1`` on
the others; ``|L(0)| < 1`` for even ``n``, ``> 1`` for odd), the delay margin is at least ``h``
iff the closed loop is stable at zero delay and no crossover's phase reaches a critical line
(``arg L = pi mod 2 pi``) while it falls by ``w_i tau``, ``tau < h``: with ``Phi = arg L -
arg L(0)`` and the critical lines at ``Phi = c + 2 pi k`` (``c = 0`` when ``L(0) < 0``, ``pi``
when ``L(0) > 0``), each crossover needs an integer ``k_i`` with
``c + 2 pi k_i + w_i h <= Phi_i <= c + 2 pi (k_i + 1)``, and the Nyquist count (one passage
left of -1, counter-clockwise, for the two unstable poles) is ``sum (k_out - k_in) = 1`` over
the intervals with ``|L| > 1``. Both are linear in ``(h, ln |L|, k)``: a mixed-integer linear
program (scipy's HiGHS), whose value is the largest margin of loops of that shape with that
magnitude grid. The bands found are fixed and the linear program solved again with tight
tolerances, and the margin reported is the loop's own: recomputed from its phases by the band
rule, the loop refused if a phase leaves its band (the MIP solver's feasibility tolerance, up to
1e-7 rad, let a "passage" between crossovers at 1e-12 and 3e-8 rad/s, whose phases are within
1e-8 rad of the critical line, count, and reported 2.2 s at z = 1.7321). Its solutions are achievable: a supremum approached by stable controllers of
growing order, as ``ln |L|`` may touch 0 and rolls off beyond the grid. The crossovers are then
moved by Nelder-Mead. So the printed value approaches the shape's supremum from below (a finer
step can only add magnitudes, so it can only raise the value, up to the LP solver's accuracy of
about 1e-6 relative); it is *not* a ceiling for every stable controller.

Checks: for two crossovers it equals the closed form of ``orders_two_crossovers.py`` (both the
minimum-phase value and the one with the designs' right-half-plane zero); every value stays
under synth's certified ceiling (an earlier version with a naive quadrature did not: it found
"4.55 s", which the ceiling's theorem rules out, from magnitudes that jump within one grid cell;
the solver's tolerance above did the same until the margin was taken from the phases);
``tests/test_crossover_shapes.py`` checks the kernel against rational loops.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp, minimize

sys.path.insert(0, os.path.dirname(__file__))
from orders_two_crossovers import phase_of_allpass, two_crossover_bound  # noqa: E402

from synth.errors import SynthError  # noqa: E402
from synth.lti import as_rational  # noqa: E402
from synth.plants import paper_plant  # noqa: E402

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(10)
SPAN = 1e4   # the grid reaches this factor below the lowest and above the highest crossover


def log_grid(crossovers, step: float = 0.02):
    """``(nodes, index)``: log-frequency nodes of step ``step`` with the crossovers among them.

    The grid runs from ``SPAN`` times below the lowest crossover to ``SPAN`` times above the
    highest, so it moves with the time unit (a problem in other units gives the same loops).
    """
    nuc = np.log(np.asarray(crossovers, float))
    # the width a multiple of 0.32, so grids of steps 0.32 / 2^k share their ends and nodes
    width = 0.32 * np.ceil((nuc.max() - nuc.min() + 2 * np.log(SPAN)) / 0.32)
    nu = nuc.min() - np.log(SPAN) + step * np.arange(int(round(width / step)) + 1)
    keep = np.all(np.abs(nu[:, None] - nuc[None, :]) > step / 4, axis=1)
    nu = np.sort(np.concatenate([nu[keep], nuc]))
    return nu, [int(np.argmin(np.abs(nu - c))) for c in nuc]


def phase_kernel(nu, i0: int) -> np.ndarray:
    """``K`` with ``arg M - arg M(0) = K @ ln|M|(nu)`` at the node ``nu[i0]``, where ``ln|M| = 0``.

    ``ln |M|`` is the piecewise-linear interpolant of its node values (0 outside the grid);
    each linear piece is integrated against ``1 / (pi sinh(nu - nu0))`` by 10-point Gauss-Legendre
    quadrature. The node ``i0`` itself gets weight 0 (its value is 0 by assumption), which also
    removes the only non-integrable part of the kernel.
    """
    nu0 = nu[i0]
    a, b = nu[:-1], nu[1:]
    half, mid = (b - a) / 2, (b + a) / 2
    x = mid[:, None] + half[:, None] * _GAUSS_X[None, :]
    f = 1.0 / np.sinh(x - nu0)                    # x never equals nu0 (Gauss nodes are interior)
    left = (b[:, None] - x) / (b - a)[:, None]
    right = (x - a[:, None]) / (b - a)[:, None]
    K = np.zeros(nu.size)
    K[:-1] += (f * left * _GAUSS_W).sum(1) * half
    K[1:] += (f * right * _GAUSS_W).sum(1) * half
    K[i0] = 0.0
    return K / np.pi


@contextlib.contextmanager
def _quiet_stdout():
    """HiGHS's MIP solver writes some diagnostics straight to file descriptor 1."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def best_margin(g, crossovers, *, critical: float = 0.0, log_gain_bound: float = 20.0,
                step: float = 0.02, passes: int = 1, max_slope: float | None = None, detail: bool = False):
    """The largest margin of loops with these crossovers: the mixed-integer LP of the docstring.

    Parameters
    ----------
    g : callable
        ``arg B(jw) - arg B(0)`` (``phase_of_allpass``).
    crossovers : sequence of float
        ``w_1 < ... < w_n`` (rad/s); ``|L(0)| < 1`` when ``n`` is even, ``> 1`` when odd.
    critical : float
        ``c``: 0 when ``L(0) < 0``, ``pi`` when ``L(0) > 0`` (forced for odd ``n``).
    log_gain_bound : float
        ``|ln |L|| <=`` this on the grid.
    step : float
        Grid step in ``ln w``.
    passes : int
        Counter-clockwise passages left of -1 at positive frequencies (half the unstable poles).
    max_slope : float, optional
        ``|d ln|L| / d ln w| <=`` this between neighbouring nodes (``n`` for what ``n`` more poles
        than zeros can do at most), none by default.
    detail : bool
        Also return the grid, ``ln |L|`` and the phases at the crossovers.

    Returns
    -------
    float (or (float, dict))
        The margin (s), ``-inf`` when no loop of this shape is stable.
    """
    refused = (-np.inf, None) if detail else -np.inf
    wc = np.asarray(crossovers, float)
    n = wc.size
    if not np.all(np.isfinite(wc)) or np.any(wc <= 0) or np.any(np.diff(wc) <= 0):
        return refused
    starts_inside = n % 2 == 1
    if starts_inside:
        critical = np.pi                          # |L(0)| > 1 with L(0) < -1 would be a half passage
    nu, idx = log_grid(wc, step)
    N = nu.size
    edges = np.log(wc)
    if starts_inside:
        edges = np.concatenate([[-np.inf], edges])
    if edges.size % 2:
        edges = np.concatenate([edges, [np.inf]])
    above = np.zeros(N, bool)
    for lo, hi in zip(edges[0::2], edges[1::2]):
        above |= (nu > lo) & (nu < hi)
    lb = np.where(above, 0.0, -log_gain_bound)
    ub = np.where(above, log_gain_bound, 0.0)
    lb[idx] = ub[idx] = 0.0
    K = np.array([phase_kernel(nu, i) for i in idx])
    gw = g(wc)
    # the margin enters as u = h w_max (radians at the highest crossover), so the program (and its
    # solver's absolute tolerances) is
    # the same one in every time unit
    w_ref = float(wc.max())
    nv = 1 + N + n                                # (u, ln|L| at the nodes, k)
    A, lo_, hi_ = [], [], []
    for i in range(n):
        r = np.zeros(nv)                          # c + 2 pi k_i + w_i h <= g_i + K_i l
        r[0], r[1:1 + N], r[1 + N + i] = wc[i] / w_ref, -K[i], 2 * np.pi
        A.append(r), lo_.append(-np.inf), hi_.append(gw[i] - critical)
        r = np.zeros(nv)                          # g_i + K_i l <= c + 2 pi (k_i + 1)
        r[1:1 + N], r[1 + N + i] = K[i], -2 * np.pi
        A.append(r), lo_.append(-np.inf), hi_.append(2 * np.pi + critical - gw[i])
    r = np.zeros(nv)
    rhs, first = float(passes), 0
    if starts_inside:                             # the interval (0, w_1), from Phi(0) = 0's band
        r[1 + N] += 1.0
        rhs += np.floor(-critical / (2 * np.pi))
        first = 1
    for j in range(first, n - 1, 2):
        r[1 + N + j + 1] += 1.0
        r[1 + N + j] -= 1.0
    A.append(r), lo_.append(rhs), hi_.append(rhs)
    A = np.array(A)
    if max_slope is not None:
        D = np.zeros((N - 1, nv))
        D[np.arange(N - 1), 1 + np.arange(N - 1)] = -1.0
        D[np.arange(N - 1), 2 + np.arange(N - 1)] = 1.0
        A = np.vstack([A, D])
        lo_ = list(lo_) + list(-max_slope * np.diff(nu))
        hi_ = list(hi_) + list(max_slope * np.diff(nu))
    cost = np.zeros(nv)
    cost[0] = -1.0
    integrality = np.zeros(nv)
    integrality[1 + N:] = 1
    bounds = Bounds(np.concatenate([[0.0], lb, np.full(n, -4)]), np.concatenate([[np.inf], ub, np.full(n, 4)]))
    with _quiet_stdout():
        res = milp(cost, constraints=LinearConstraint(A, lo_, hi_), integrality=integrality,
                   bounds=bounds, options={"time_limit": 60.0, "mip_rel_gap": 1e-9})
    if res.x is None:
        return refused
    # the bands found, fixed: the linear program again with tight tolerances (the MIP solver's
    # feasibility tolerance, 1e-7 in the rows, is not adjustable through scipy)
    k = np.round(res.x[1 + N:])
    A_ul = A[:, :1 + N]                           # the columns of (u, ln|L|)
    shift = A[:, 1 + N:] @ k
    lo_k, hi_k = np.asarray(lo_, float) - shift, np.asarray(hi_, float) - shift
    ineq = ~np.isclose(lo_k, hi_k) | ~np.isfinite(lo_k)
    rows_ub = np.vstack([A_ul[ineq & np.isfinite(hi_k)], -A_ul[ineq & np.isfinite(lo_k)]])
    rhs_ub = np.concatenate([hi_k[ineq & np.isfinite(hi_k)], -lo_k[ineq & np.isfinite(lo_k)]])
    lp = linprog(cost[:1 + N], A_ub=rows_ub, b_ub=rhs_ub,
                 bounds=list(zip(bounds.lb[:1 + N], bounds.ub[:1 + N])), method="highs-ds",
                 options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    ell = (lp.x if lp.status == 0 else res.x[:1 + N])[1:1 + N]
    # the margin of the loop found, from its own phases (not the solver's h, which a feasibility
    # tolerance of 1e-10 to 1e-7 rad could inflate where w_i is tiny): the band rule exactly
    phases = gw + K @ ell
    lower = critical + 2 * np.pi * k
    # a phase on the band's top is a loop through -1 at zero delay: the supremum's limit, kept
    if np.any(phases < lower) or np.any(phases > lower + 2 * np.pi + 1e-9):
        return refused
    h = float(np.min((phases - lower) / wc))
    if not detail:
        return h
    return h, {"nu": nu, "log_gain": ell, "bands": k, "phases": phases}


def optimize_crossovers(g, start, **kw):
    """``(margin, crossovers)``: ``best_margin`` maximized over the crossovers (Nelder-Mead in ``ln w``)."""
    def f(x):
        v = best_margin(g, np.exp(x), **kw) if np.all(np.diff(x) > 1e-3) else -np.inf
        return -v if np.isfinite(v) else 1.0      # 1.0: an order or a shape that is never stable

    res = minimize(f, np.log(start), method="Nelder-Mead",
                   options={"xatol": 1e-4, "fatol": 1e-9, "maxiter": 60 * len(start)})
    return (-res.fun if res.fun < 1.0 else -np.inf), np.exp(res.x)


def shape_starts(n: int, two: np.ndarray):
    """Starting crossovers for ``n`` crossovers around the two-crossover optimum ``two``."""
    w1, w2 = max(two[0], 1e-3 * two[1]), two[1]  # the closed form's w1 may tend to 0
    two = [w1, w2]
    if n == 2:
        return [two]
    if n == 3:   # |L(0)| > 1: a first down-crossing below the pair, or the pair's first member down
        return [[w1 / 8, w1, w2], [w1, np.sqrt(w1 * w2), w2]]
    if n == 4:   # a second pair below, between or above the main one
        return [[w1 / 9, w1 / 2.5, w1, w2], [w1, 1.4 * w1, w2 / 1.4, w2], [w1, w2, 2 * w2, 5 * w2]]
    if n == 6:   # two more pairs below, or one below and one between
        return [[w1 / 40, w1 / 25, w1 / 9, w1 / 2.5, w1, w2], [w1 / 9, w1 / 2.5, w1, 1.4 * w1, w2 / 1.4, w2]]
    raise ValueError(f"no starts for {n} crossovers")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--z", default="1.281,1.7321")
    ap.add_argument("--shapes", default="2,3,4", help="crossover counts (2, 3, 4, 6)")
    ap.add_argument("--controller-zero", type=float, action="append", default=None,
                    help="a real right-half-plane controller zero (rad/s), repeatable; default: none at "
                         "z = 1.281, none and 30.3 rad/s (the designs') at z = 1.7321")
    ap.add_argument("--step", type=float, default=0.02, help="grid step in ln w")
    ap.add_argument("--max-slope", type=float, help="|d ln|L| / d ln w| bound (none by default)")
    ap.add_argument("--log-gain-bound", type=float, default=20.0, help="|ln|L|| bound on the grid (default 20)")
    args = ap.parse_args(argv)
    try:
        zs = [float(v) for v in args.z.split(",")]
        counts = [int(v) for v in args.shapes.split(",")]
    except ValueError:
        ap.error(f"--z and --shapes: comma-separated numbers expected, got {args.z!r}, {args.shapes!r}")
    if not all(c in (2, 3, 4, 6) for c in counts) or not 0.001 <= args.step <= 0.1 \
            or (args.max_slope is not None and not args.max_slope > 0) or not args.log_gain_bound > 0 \
            or not all(a > 0 and np.isfinite(a) for a in args.controller_zero or []):
        ap.error("--shapes takes counts among 2, 3, 4, 6; --step lies in [0.001, 0.1]; --max-slope, "
                 "--log-gain-bound and --controller-zero are positive")
    from synth.limits import delay_margin_ceiling
    shape = dict(step=args.step, max_slope=args.max_slope, log_gain_bound=args.log_gain_bound)
    t0 = time.process_time()
    for z in zs:
        try:
            plant = paper_plant(z)
        except SynthError as e:
            ap.error(f"--z {z}: {e}")
        P = as_rational(plant)
        zeros = [r for r in np.roots(P.num) if r.real > 0]
        poles = [r for r in np.roots(P.den) if r.real > 0]
        ceiling = delay_margin_ceiling(plant).ceiling
        print(f"z = {z}: certified ceiling {ceiling:.4f} s (any controller)")
        # the designs' right-half-plane controller zero: none at z = 1.281, one at 30.3 rad/s at 1.7321
        if args.controller_zero:
            variants = [[a] for a in args.controller_zero]
        else:
            variants = ([], [30.3]) if abs(z - 1.7321) < 1e-9 else ([],)
        for extra in variants:
            g = phase_of_allpass(zeros + extra, poles)
            H, w1, w2, _ = two_crossover_bound(g)
            label = "minimum-phase controller" if not extra else f"controller zero at {extra[0]} rad/s"
            print(f"  {label}: two-crossover closed form {H:.7f} s at {w1:.4f}, {w2:.4f} rad/s")
            for n in counts:
                best = (-np.inf, None, None)
                for start in shape_starts(n, np.array([w1, w2])):
                    # the sign of L(0) that does better at the start is the one moved
                    signs = (0.0, np.pi) if n % 2 == 0 else (np.pi,)
                    at_start = [best_margin(g, start, critical=c, **shape) for c in signs]
                    if not np.isfinite(max(at_start)):
                        continue
                    c = signs[int(np.argmax(at_start))]
                    v, wc = optimize_crossovers(g, start, critical=c, **shape)
                    if np.isfinite(v) and v > best[0]:
                        best = (v, wc, c)
                v, wc, c = best
                if wc is None:
                    print(f"    {n} crossovers: no stable loop of this shape at the starts")
                    continue
                fine = best_margin(g, wc, critical=c, **{**shape, "step": args.step / 2})
                sign = "L(0) < 0" if c == 0.0 else "L(0) > 0"
                print(f"    {n} crossovers: {v:.7f} s (step / 2: {fine:.7f} s; {v / ceiling:.3f} of the ceiling)"
                      f" at {', '.join(f'{w:.4g}' for w in wc)} rad/s, {sign}", flush=True)
    print(f"CPU {time.process_time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
