"""Report section: the Pareto front of ||S||_inf against delay margin at z = 1.281 (Figs. 8 + 9)."""

from __future__ import annotations

from ..analysis import delay_margin, peak_sensitivity
from ..lti import series
from ..pareto import pareto_plot
from ..problems import load
from .analysis_section import kappa_sweep
from .base import ReportContext, SectionResult, md_figure, md_table
from .paths import problem_path
from .shared import SWEEP_BOUNDS as BOUNDS
from .shared import SWEEP_ORDER as ORDER
from .shared import report_sweep

#: The shared computation (synth.report.shared) this section reads.
NEEDS = ("sweep",)


def paper_reference(plant) -> dict:
    """The paper's kappa C3 curve and its C3 / Co1 points for ``plant`` (exact), for :func:`pareto_plot`.

    Returns ``{"curves": [...], "points": [...], "kappa_sweep": {...}}``.

    Parameters
    ----------
    plant : SystemLike
        The plant the paper's controllers are analysed with (``z = 1.281`` in the report).
    """
    c3 = load(problem_path("c3.toml")).controller
    co1 = load(problem_path("co1.toml")).controller
    sw = kappa_sweep(plant, c3)
    pts = []
    for label, C in (("C3 (paper)", c3), ("Co1 (paper)", co1)):
        L = series(plant, C)
        pts.append((label, delay_margin(L).margin, peak_sensitivity(L).peak))
    return {"curves": [("kappa C3, kappa in [1, 1.6] (paper, Figs. 8-9)", sw["delay_margin"],
                        sw["peak_sensitivity"])], "points": pts, "kappa_sweep": sw}


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: the Pareto front of peak sensitivity against delay margin.

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
    P = load(problem_path("c3.toml")).plant
    ctx.progress(f"pareto: {len(BOUNDS)} designs of order {ORDER} (bounds {BOUNDS[0]:g} to {BOUNDS[-1]:g})")
    res = report_sweep(ctx.progress)  # shared with the design table (computed once)
    ref = paper_reference(P)
    sw = ref["kappa_sweep"]
    fig = pareto_plot(res, P, reference=ref,
                      title="z = 1.281: synth's third-order front against the paper's kappa C3")
    fig.savefig(ctx.figure_path("pareto_front.png"), dpi=120)

    # dominance of the kappa C3 curve: for each kappa point, is there a front point with
    # no larger ||S|| and no smaller margin?
    front = res.front
    dominated = 0
    for dm, s in zip(sw["delay_margin"], sw["peak_sensitivity"]):
        if any(p.peak_sensitivity <= s and p.delay_margin >= dm for p in front):
            dominated += 1
    rows = [[f"{p.bound:.3g}", p.peak_sensitivity, p.delay_margin,
             p.ceiling.ceiling if p.ceiling is not None else None, p.ceiling_ratio,
             p.status + (" (front)" if p in front else "")]
            for p in res.points]
    table = md_table(["bound M", "‖S‖∞ (exact)", "delay margin (s, exact)", "ceiling (s)", "margin / ceiling",
                      "status"], rows, digits=5,
                     caption="Each bound of the sweep: the designed controller's exact peak sensitivity and "
                             "delay margin, and the certified ceiling on the margin of any LTI controller "
                             "under the same bound.")
    numbers = {
        "bounds": list(BOUNDS),
        "points": [p.to_dict(res.ko) for p in res.points],
        "front": [[p.peak_sensitivity, p.delay_margin] for p in front],
        "kappa_points_dominated": dominated,
        "kappa_points": len(sw["kappa"]),
        "wall_time": res.wall_time,
        "ceiling": res.ceiling.ceiling if res.ceiling is not None else None,
    }
    md = f"""
The paper blends sensitivity and delay by scaling C3's gain (Figs. 8 and 9). synth instead
maximizes the delay margin of a general stable third-order controller under each bound
`||S||_inf <= M` (epsilon-constraint sweep, warm-started, every point verified exactly).

{table}

Of the {len(sw['kappa'])} points of the kappa C3 curve, **{dominated}** are dominated by the front
(some front point has no larger `||S||_inf` and no smaller delay margin). Sweep time
{res.wall_time:.0f} s. The shaded region of the figure is out of reach of every LTI controller:
margins above the certified ceiling under each bound (`synth limits`), and `||S||_inf` below
the Nevanlinna-Pick floor.

{md_figure("pareto_front.png", "synth's verified front of third-order designs against the paper's "
           "kappa C3 curve (Figs. 8 and 9 combined); shaded: unreachable by any LTI controller.", "Pareto front of peak sensitivity against delay margin")}
"""
    return SectionResult("pareto", "Pareto front: peak sensitivity against delay margin", md,
                         ["pareto_front.png"], numbers)
