"""Report section: delay margin and peak sensitivity of kappa C3 over the gain kappa (Figs. 8, 9)."""

from __future__ import annotations

import numpy as np

from ..analysis import delay_margin, peak_sensitivity
from ..lti import series
from ..problems import load
from .analysis_section import kappa_sweep
from .base import ReportContext, SectionResult, fmt, md_figure
from .paths import problem_path

NEVANLINNA_PICK_OPTIMUM = 5.6231  # min ||S||_inf over all stabilizing controllers at z = 1.281 (the paper's Co1)


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: delay margin and peak sensitivity of kappa C3 over the gain (Figs. 8, 9).

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
    from matplotlib.figure import Figure

    c3 = load(problem_path("c3.toml"))
    kc3 = load(problem_path("kappa_c3.toml"))
    P = c3.plant
    ctx.progress("kappa: Figs. 8 and 9 (kappa sweep)")
    sweep = kappa_sweep(P, c3.controller)
    L109 = series(P, kc3.controller)
    dm109, s109 = delay_margin(L109).margin, peak_sensitivity(L109).peak
    numbers = {"kappa_sweep": sweep, "1.09 C3": {"delay_margin": dm109, "peak_sensitivity": s109}}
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
    ax.axhline(NEVANLINNA_PICK_OPTIMUM, color="C2", ls="--", lw=1,
               label=f"Nevanlinna-Pick optimum {NEVANLINNA_PICK_OPTIMUM}")
    ax.axvline(1.09, color="0.5", ls=":", lw=1)
    ax.set_xlabel(r"gain $\kappa$")
    ax.set_ylabel(r"$\|S_\kappa\|_\infty$")
    ax.set_title("Fig. 9: peak sensitivity against kappa (exact)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig9.savefig(ctx.figure_path("fig9_s_kappa.png"), dpi=120)

    i_best = int(np.argmax(sweep["delay_margin"]))
    md = f"""
Over kappa in [{k[0]:g}, {k[-1]:g}] the delay margin of kappa C3 is largest at
kappa = {k[i_best]:g} ({fmt(sweep['delay_margin'][i_best])} s) and falls as kappa grows, while the
peak sensitivity drops steeply from {fmt(sweep['peak_sensitivity'][0])} at kappa = 1. At kappa =
1.09 the margin is {fmt(dm109)} s with `||S||_inf` = {fmt(s109)}, about
{s109 / NEVANLINNA_PICK_OPTIMUM:.1f} times the optimum {NEVANLINNA_PICK_OPTIMUM}.

{md_figure("fig8_dm_kappa.png", "Fig. 8 of the paper, recomputed: exact delay margin of kappa C3 for 61 gains; "
           "the dotted line marks the paper's compromise kappa = 1.09.", "delay margin against kappa")}

{md_figure("fig9_s_kappa.png", "Fig. 9 of the paper, recomputed: exact peak sensitivity of kappa C3 (log scale) "
           "against the smallest value any stabilizing controller reaches (dashed).",
           "peak sensitivity against kappa")}
"""
    return SectionResult("kappa", "Trading delay margin for sensitivity by the gain of C3 (Figs. 8, 9)", md,
                         ["fig8_dm_kappa.png", "fig9_s_kappa.png"], numbers)
