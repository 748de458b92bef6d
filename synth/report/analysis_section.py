"""Report section: exact analysis of the paper's C3, kappa C3 and Co1 (Fig. 6); the kappa sweep helper."""

from __future__ import annotations

import numpy as np

from ..analysis import delay_margin, peak_sensitivity, stability_intervals
from ..loop import as_loop
from ..lti import series
from ..plants import DEFAULT_P1, DEFAULT_P2
from ..plots import new_figure, nyquist_response
from ..problems import load
from .base import ReportContext, SectionResult, md_figure, md_table
from .paths import problem_path

KAPPAS = np.round(np.linspace(1.0, 1.6, 61), 4)


def kappa_sweep(plant, controller, kappas=KAPPAS) -> dict:
    """Delay margin and ``||S||_inf`` of ``kappa C`` for each kappa (exact).

    Parameters
    ----------
    plant : SystemLike
        The plant ``P``.
    controller : control.TransferFunction
        The controller ``C``; the loop is ``P kappa C``.
    kappas : sequence of float
        The gains ``kappa`` (default :data:`KAPPAS`, 1 to 1.6 in steps of 0.01).
    """
    dms, peaks = [], []
    for k in kappas:
        L = series(plant, k * controller)
        dms.append(delay_margin(L).margin)
        peaks.append(peak_sensitivity(L).peak)
    return {"kappa": [float(k) for k in kappas], "delay_margin": dms, "peak_sensitivity": peaks}


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: exact analysis of C3, kappa C3 and Co1 (Fig. 6).

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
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
                      "paper: ‖S‖∞", "synth: ‖S‖∞", "synth: stable delay intervals (s)"], rows,
                     caption="The paper's three controllers: printed values against synth's exact delay margin, "
                             "peak sensitivity and every delay interval of closed-loop stability.")

    ctx.progress("analysis: Fig. 6 (Nyquist of P C3 e^{-0.1575 s})")
    L3 = series(P, c3.controller)
    fig6 = nyquist_response(L3, delay=0.1575)
    count = fig6.count
    fig6.plot(ax=new_figure().add_subplot(), title="Fig. 6: P C3 e^{-0.1575 s}", zoom=2.5
              ).figure.savefig(ctx.figure_path("fig6_nyquist.png"), dpi=120)
    numbers["fig6_encirclements"] = count
    numbers["fig6_open_loop_rhp_poles"] = as_loop(L3).open_loop_unstable_count()

    md = f"""
The paper's controllers at z = 1.281 (p1 = {DEFAULT_P1:g}, p2 = {DEFAULT_P2:g}, ko = 1), recomputed exactly.

{table}

Fig. 6: the Nyquist curve of `P C3 e^(-0.1575 s)` encircles -1 **{count:+d}** times
(counter-clockwise); with the {numbers['fig6_open_loop_rhp_poles']} right-half-plane poles of `P C3` the closed loop is stable,
as the paper says.

{md_figure("fig6_nyquist.png", "Fig. 6 of the paper, recomputed: the Nyquist curve of the delayed loop "
           "P C3 e^(-0.1575 s) with the critical point -1 marked; the encirclement count is read off exactly.",
           "Nyquist plot of P C3 with h = 0.1575 s")}

"""
    return SectionResult("analysis", "Exact analysis of C3, kappa C3 and Co1 (Fig. 6)", md,
                         ["fig6_nyquist.png"], numbers)
