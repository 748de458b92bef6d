"""Report section: exact analysis of the paper's C3, kappa C3 and Co1 (Figs. 6, 8, 9)."""

from __future__ import annotations

import numpy as np

from ..analysis import delay_margin, encirclements, peak_sensitivity, stability_intervals
from ..loop import as_loop
from ..lti import series
from ..plants import DEFAULT_P1, DEFAULT_P2
from ..plots import nyquist_plot
from ..problems import load
from .base import ReportContext, SectionResult, fmt, md_table
from .paths import problem_path

KAPPAS = np.round(np.linspace(1.0, 1.6, 61), 4)


def kappa_sweep(plant, controller, kappas=KAPPAS) -> dict:
    """Delay margin and ``||S||_inf`` of ``kappa C`` for each kappa (exact)."""
    dms, peaks = [], []
    for k in kappas:
        L = series(plant, k * controller)
        dms.append(delay_margin(L).margin)
        peaks.append(peak_sensitivity(L).peak)
    return {"kappa": [float(k) for k in kappas], "delay_margin": dms, "peak_sensitivity": peaks}


def build(ctx: ReportContext) -> SectionResult:
    from matplotlib.figure import Figure

    c3 = load(problem_path("c3.toml"))
    kc3 = load(problem_path("kappa_c3.toml"))
    co1 = load(problem_path("co1.toml"))
    P = c3.plant
    ctx.progress("analysis: C3, 1.09 C3, Co1")
    rows, numbers = [], {}
    for key, prob, paper_dm, paper_s in (
        ("C3", c3, "0.16", "about 740 (Fig. 9, kappa = 1)"),
        ("1.09 C3", kc3, "0.147 to 0.15", "about 26.5 (5x the optimum)"),
        ("Co1", co1, "0.0021", "5.6231"),
    ):
        L = series(P, prob.controller)
        dm = delay_margin(L)
        ps = peak_sensitivity(L)
        iv = stability_intervals(L, prob.horizon)
        spans = ", ".join(f"[{v.lower:.4g}, {v.upper:.4g})" for v in iv.intervals)
        rows.append([key, paper_dm, f"{dm.margin:.4f}", paper_s, f"{ps.peak:.4f}", spans])
        numbers[key] = {"delay_margin": dm.margin, "peak_sensitivity": ps.peak,
                        "peak_frequency": ps.frequency,
                        "intervals": [[v.lower, v.upper] for v in iv.intervals]}
    table = md_table(["controller", "paper: delay margin (s)", "synth: delay margin (s)",
                      "paper: ‖S‖∞", "synth: ‖S‖∞", "synth: stable delay intervals (s)"], rows)

    ctx.progress("analysis: Fig. 6 (Nyquist of P C3 e^{-0.1575 s})")
    L3 = series(P, c3.controller)
    fig6, count = nyquist_plot(L3, delay=0.1575, title="Fig. 6: P C3 e^{-0.1575 s}", zoom=2.5)
    fig6.savefig(ctx.figure_path("fig6_nyquist.png"), dpi=120)
    numbers["fig6_encirclements"] = count
    numbers["fig6_open_loop_rhp_poles"] = as_loop(L3).open_loop_unstable_count()

    ctx.progress("analysis: Figs. 8 and 9 (kappa sweep)")
    sweep = kappa_sweep(P, c3.controller)
    numbers["kappa_sweep"] = sweep
    k = np.array(sweep["kappa"])
    fig8 = Figure(figsize=(6, 4), layout="constrained")
    ax = fig8.add_subplot()
    ax.plot(k, sweep["delay_margin"], "C0-")
    ax.axvline(1.09, color="0.5", ls=":", lw=1)
    ax.set_xlabel(r"gain $\kappa$")
    ax.set_ylabel("delay margin of $\\kappa C_3$ (s)")
    ax.set_title("Fig. 8: delay margin against kappa (exact)")
    ax.grid(True, lw=0.3)
    fig8.savefig(ctx.figure_path("fig8_dm_kappa.png"), dpi=120)
    fig9 = Figure(figsize=(6, 4), layout="constrained")
    ax = fig9.add_subplot()
    ax.semilogy(k, sweep["peak_sensitivity"], "C1-")
    ax.axhline(5.6231, color="C2", ls="--", lw=1, label="Nevanlinna-Pick optimum 5.6231")
    ax.axvline(1.09, color="0.5", ls=":", lw=1)
    ax.set_xlabel(r"gain $\kappa$")
    ax.set_ylabel(r"$\|S_\kappa\|_\infty$")
    ax.set_title("Fig. 9: peak sensitivity against kappa (exact)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig9.savefig(ctx.figure_path("fig9_s_kappa.png"), dpi=120)

    i_best = int(np.argmax(sweep["delay_margin"]))
    md = f"""
The paper's controllers at z = 1.281 (p1 = {DEFAULT_P1:g}, p2 = {DEFAULT_P2:g}, ko = 1), recomputed exactly.

{table}

Fig. 6: the Nyquist curve of `P C3 e^(-0.1575 s)` encircles -1 **{count:+d}** times
(counter-clockwise); with the {numbers['fig6_open_loop_rhp_poles']} right-half-plane poles of `P C3` the closed loop is stable,
as the paper says.

![Fig. 6: Nyquist plot of P C3 with h = 0.1575 s](fig6_nyquist.png)

Figs. 8 and 9: over kappa in [{k[0]:g}, {k[-1]:g}] the delay margin of kappa C3 is largest at
kappa = {k[i_best]:g} ({fmt(sweep['delay_margin'][i_best])} s) and falls as kappa grows, while the
peak sensitivity drops steeply from {fmt(sweep['peak_sensitivity'][0])} at kappa = 1. At kappa =
1.09 the margin is {fmt(numbers['1.09 C3']['delay_margin'])} s with `||S||_inf` =
{fmt(numbers['1.09 C3']['peak_sensitivity'])}, about {numbers['1.09 C3']['peak_sensitivity'] / 5.6231:.1f}
times the optimum 5.6231.

![Fig. 8: delay margin against kappa](fig8_dm_kappa.png)

![Fig. 9: peak sensitivity against kappa](fig9_s_kappa.png)
"""
    return SectionResult("analysis", "Exact analysis of C3, kappa C3 and Co1 (Figs. 6, 8, 9)", md,
                         ["fig6_nyquist.png", "fig8_dm_kappa.png", "fig9_s_kappa.png"], numbers)
