"""Report section: the exact optimal controller, its reductions (order vs delay margin), Fig. 7."""

from __future__ import annotations

import numpy as np

from ..analysis import delay_margin, peak_sensitivity
from ..lti import series
from ..plants import paper_plant
from ..plots import new_figure
from ..reduce import ReductionResult, reduce_optimal, target_response
from ..problems import load
from .paths import problem_path
from .base import ReportContext, SectionResult, fmt, md_figure, md_table

Z = 1.281


def paper_c3():
    """The paper's C3 (eq. 14) at z = 1.281, from the shipped problem file."""
    return load(problem_path("c3.toml")).controller


def _pick(res: ReductionResult, order: int):
    for e in res.entries:
        if e.details.get("requested_order", e.order) == order and e.controller is not None:
            return e
    return None


def bode_figure(res: ReductionResult, high: int | None = None, low: int = 3):
    """Fig. 7: Bode plot of the highest- and the 3rd-order controllers, the exact target and the paper's C3.

    Parameters
    ----------
    res : ReductionResult
        The reductions of the optimal controller (with the optimal ``Q`` and the fit band).
    high : int, optional
        Order of the high-order reduction drawn (default: the highest order with a controller).
    low : int
        Order of the low-order reduction drawn (and its gain-tuned version).
    """
    opt = res.optimal
    high = high or max(e.order for e in res.entries if e.controller is not None)
    w = np.logspace(-2, 4, 1500)
    fig = new_figure((7.0, 5.5))
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    curves = [("exact C_opt/(tau s+1)^2", target_response(opt, w, res.tau), dict(color="k", lw=2.2, alpha=0.5))]
    eh, el = _pick(res, high), _pick(res, low)
    if eh is not None:
        curves.append((f"order {eh.order} ({eh.method})", eh.controller(1j * w), dict(color="C0")))
    if el is not None:
        curves.append((f"order {el.order} ({el.method})", el.controller(1j * w), dict(color="C1")))
        if el.tuned is not None:
            curves.append((f"order {el.order}, gain {el.tuned.gain:.3f}", el.tuned.controller(1j * w),
                           dict(color="C1", ls="--")))
    curves.append(("paper C3 (eq. 14)", paper_c3()(1j * w), dict(color="C3", ls=":")))
    for lab, G, kw in curves:
        G = np.asarray(G).ravel()
        ax_m.semilogx(w, 20 * np.log10(np.abs(G)), label=lab, **kw)
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(G))), label=lab, **kw)
    ax_m.axvspan(*res.band, color="0.9", zorder=-1)
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", lw=0.3)
    ax_m.legend(fontsize=7)
    ax_m.set_title(f"Fig. 7: controllers for z = {opt.problem.z:g} (shaded: fit band)")
    return fig


INF_STEP = 0.0025  # delay grid of the infinite-dimensional check (s)
INF_MAX = 0.2


def _sampled_intervals(grid, counts) -> list[list[float]]:
    """Runs of consecutive grid delays with no unstable pole, as [first, last] pairs."""
    out, start, prev = [], None, None
    for h, c in zip(grid, counts):
        if c == 0 and start is None:
            start = float(h)
        if c != 0 and start is not None:
            out.append([start, prev])
            start = None
        prev = float(h)
    if start is not None:
        out.append([start, prev])
    return out


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: the exact optimal controller and its reductions (Fig. 7).

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
    ctx.progress("reduce: optimal Q and reductions, orders 1..13")
    res = reduce_optimal(Z, range(1, 14), "fit")
    bal = reduce_optimal(Z, range(1, 14), "balred", tune=False, opt=res.optimal)
    opt = res.optimal
    fig = bode_figure(res, 13, 3)
    name = "fig7_bode_reduced.png"
    fig.savefig(ctx.figure_path(name), dpi=120)
    plant = paper_plant(Z)
    Lc3 = series(plant, paper_c3())
    c3_dm = delay_margin(Lc3).margin
    c3_s = peak_sensitivity(Lc3).peak
    rows = []
    for e, b in zip(res.entries, bal.entries):
        iv = ", ".join(f"({x:.3f}, {y:.3f})" for x, y in e.intervals) or "none"
        t = e.tuned
        rows.append([e.order, "yes" if e.stable else "no", e.fit_error, b.fit_error, e.delay_margin, iv,
                     t.gain if t else None, t.delay_margin if t else None, t.peak_sensitivity if t else None])
    table = md_table(["order", "C stable", "fit err (fit)", "fit err (balred)", "DM", "stable delay intervals",
                      "gain k", "DM of k C", "peak S of k C"], rows,
                     caption="Reductions of the optimal controller by order: fit errors, exact delay margin (DM), "
                             "stable delay intervals, and the same after the best scalar gain k.")
    e13, e3 = _pick(res, 13), _pick(res, 3)
    best = res.best(5)
    best_txt = (f"order {best.order}, delay margin {best.delay_margin:.4f} s, ||S|| = {fmt(best.peak_sensitivity)}"
                if best else "none")
    iv13 = ", ".join(f"({x:.4f}, {y:.4f})" for x, y in e13.intervals) or "none"
    iv3 = ", ".join(f"({x:.4f}, {y:.4f})" for x, y in e3.intervals) or "none"
    ctx.progress("reduce: stability of the infinite-dimensional loop over delay (argument principle)")
    inf_grid = np.round(np.arange(0.0, INF_MAX + 1e-12, INF_STEP), 6)
    inf_all = [opt.closed_loop_unstable_count(hd, tau=res.tau) for hd in inf_grid]
    inf_intervals = _sampled_intervals(inf_grid, inf_all)
    inf_iv = ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in inf_intervals) or "no sampled delay"
    probe = [0.0, 0.05, 0.1, 0.12, 0.15, 0.17]
    inf_delays = ", ".join(f"{hd:g}" for hd in probe)
    inf_counts = ", ".join(str(inf_all[int(round(hd / INF_STEP))]) for hd in probe)
    md = f"""
The exact optimal Q (docs/theory/optimal_controller.md) at z = {Z}: h_max(1) = {opt.h_max:.6f} s, design delay
h = h_max - {opt.dh:g} = {opt.h:.6f} s, gamma_h = {opt.gamma:.6f}. The optimal error
R - e^(-hs) N Q_opt is all-pass: max | |E(jw)| - gamma_h | = {opt.allpass_residual():.1e} on a grid
of 4000 frequencies, and f has {opt.rhp_zeros_of_f()} right-half-plane zeros (argument principle), so
Q_opt is stable. Q_opt does not roll off (|Qm(j inf)| = gamma_h), so eq. (2) gives an improper
controller growing like s^2; the target of the reductions is C_opt/(tau s + 1)^2 with tau = {res.tau:g}
(the paper's eps), whose small-gain level ||R - e^(-hs) N Q|| is {res.rolled_off_level:.4f}
(above 1: the roll-off costs the small-gain certificate near h_max).

Reductions (orders 1..13): vector fitting of the exact response of Co = C ko (s+z)(eps s+1)/((s+p1)(s+p2))
on {res.band[0]:g}..{res.band[1]:g} rad/s, C rebuilt by eq. (2) (order 1: C fitted directly), against
balanced truncation of the Padé-{bal.entries[-1].details.get('pade', 3)} model of the exact formula.
Vector fitting wins at every order (fit error columns); for the balred column the Padé model's own
error above ~10 rad/s dominates the absolute H-inf error that balanced truncation controls (the
higher odd Padé models, 5 and 7, are unstable: f_k acquires right-half-plane zeros, since e^(-x) is
approximated badly for |x| > k and an odd approximant tends to -1 at infinity). Every number below
is an exact delay analysis of the rational loop; "gain k" is the scalar that maximizes the delay
margin of k C subject to ||S|| <= 100.

{table}

{md_figure("fig7_bode_reduced.png", "Fig. 7 of the paper, recomputed: Bode plot of the optimal controller "
           "beside its finite-order reductions and the paper's C3.", "Bode plot of the reduced controllers")}

**The paper's 13th-order observation.** Our 13th-order reduction is unstable at zero and small delays;
its stable delay intervals are {iv13} (paper: about (0.1, 0.17), unstable below 0.1). The same happens at
every order from 3 up: the faithful reductions of the optimal controller ({iv3} at order 3) are
stable on a window below h_max and unstable at small delays. This is a property of the optimal
controller, not of the reduction: the infinite-dimensional loop with the rolled-off optimal controller
C_opt/(tau s+1)^2 (no approximation) has {inf_counts} unstable closed-loop poles at the delays
{inf_delays} s (right-half-plane zeros of 1 - E_h', counted by the argument principle at each delay),
so, sampled every {INF_STEP:g} s on [0, {INF_MAX:g}], it is stable for h' in {inf_iv}. It
is designed for the single delay h = {opt.h:.4f} s, where the
error R - e^(-hs) N Q is all-pass with gain {opt.gamma:.4f}; at a smaller delay h' the error
R - e^(-h's) N Q_opt is no longer bounded by 1 and the loop loses stability. So h_max is not a delay
margin of C_opt, as the paper says. Where the windows differ in detail from (0.1, 0.17) the causes
are the design delay (we use h_max(1) - 0.001 = {opt.h:.4f}; the paper's printed h_max = 0.172 matches
level 0.95, docs/theory/gamma_h.md#which-level-the-paper-used), the roll-off, and the fit band: a reduction that reproduces the exact
response more faithfully up to higher frequency inherits more of its small-delay instability.

**The paper's C3.** Exact analysis of C3 (eq. 14): delay margin {c3_dm:.4f} s (paper 0.16), ||S|| =
{fmt(c3_s)} (our gain-tuned order-5 reduction reaches the same margin with ||S|| <= 100). C3 is close to a first-order approximation of the optimal Co (Fig. 7: C3's DC gain is
about 1.17 times the optimal controller's), and that gain increase is what makes it stable from
h = 0. Our third-order reduction alone is stable only on {iv3}; with the gain k = {fmt(e3.tuned.gain if e3.tuned else None)}
its delay margin is {fmt(e3.tuned.delay_margin if e3.tuned else None)} s. Best stable controller of order <= 5
found here: {best_txt}, verified by the exact analysis.
"""
    numbers = {
        "infinite_dimensional_stable_delays": inf_intervals,
        "infinite_dimensional_counts": dict(zip([float(h) for h in inf_grid], inf_all)),
        "z": Z, "h_max": opt.h_max, "h": opt.h, "dh": opt.dh, "gamma_h": opt.gamma,
        "allpass_residual": opt.allpass_residual(), "rhp_zeros_of_f": opt.rhp_zeros_of_f(),
        "tau": res.tau, "rolled_off_level": res.rolled_off_level, "band": list(res.band),
        "c3_delay_margin": c3_dm, "c3_peak_sensitivity": c3_s,
        "orders": [{"order": e.order, "stable": e.stable, "fit_error": e.fit_error, "fit_error_balred": b.fit_error,
                    "delay_margin": e.delay_margin, "intervals": [list(iv) for iv in e.intervals],
                    "tuned_gain": e.tuned.gain if e.tuned else None,
                    "tuned_delay_margin": e.tuned.delay_margin if e.tuned else None,
                    "tuned_peak_sensitivity": e.tuned.peak_sensitivity if e.tuned else None}
                   for e, b in zip(res.entries, bal.entries)],
        "best_order_le_5": best.to_dict() if best else None,
    }
    return SectionResult("reduce", "The optimal controller and its finite-order reductions (Section 4, Fig. 7)",
                         md, [name], numbers)
