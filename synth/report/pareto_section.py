"""Report section: the Pareto front of ||S||_inf against delay margin at z = 1.281 (Figs. 8 + 9)."""

from __future__ import annotations

from ..analysis import delay_margin, peak_sensitivity
from ..lti import series
from ..pareto import pareto_plot, pareto_sweep
from ..problems import load
from .analysis_section import kappa_sweep
from .base import ReportContext, SectionResult, md_figure, md_table
from .paths import problem_path

# Bounds of the sweep in the report (geometric 6..40 plus the unbounded-ish end)
BOUNDS = (6.0, 7.0, 8.5, 10.0, 13.0, 20.0, 40.0)
ORDER = 3
STARTS = 2
TIME_LIMIT = 30.0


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
    res = pareto_sweep(P, BOUNDS, order=ORDER, structure="general", starts=STARTS, seed=0,
                       time_limit=TIME_LIMIT, progress=lambda m: ctx.progress(f"pareto: {m}"))
    ref = paper_reference(P)
    sw = ref["kappa_sweep"]
    fig = pareto_plot(res, reference=ref,
                      title="z = 1.281: synth's third-order front against the paper's kappa C3")
    fig.savefig(ctx.figure_path("pareto_front.png"), dpi=120)

    # dominance of the kappa C3 curve: for each kappa point, is there a front point with
    # no larger ||S|| and no smaller margin?
    front = res.front
    dominated = 0
    for dm, s in zip(sw["delay_margin"], sw["peak_sensitivity"]):
        if any(p.peak_sensitivity <= s and p.delay_margin >= dm for p in front):
            dominated += 1
    rows = [[f"{p.bound:.3g}", p.peak_sensitivity, p.delay_margin, p.status + (" (front)" if p in front else "")]
            for p in res.points]
    table = md_table(["bound M", "‖S‖∞ (exact)", "delay margin (s, exact)", "status"], rows, digits=5,
                     caption="Each bound of the sweep: the designed controller's exact peak sensitivity and "
                             "delay margin.")
    numbers = {
        "bounds": list(BOUNDS),
        "points": [p.to_dict(res.ko) for p in res.points],
        "front": [[p.peak_sensitivity, p.delay_margin] for p in front],
        "kappa_points_dominated": dominated,
        "kappa_points": len(sw["kappa"]),
        "wall_time": res.wall_time,
    }
    md = f"""
The paper blends sensitivity and delay by scaling C3's gain (Figs. 8 and 9). synth instead
maximizes the delay margin of a general stable third-order controller under each bound
`||S||_inf <= M` (epsilon-constraint sweep, warm-started, every point verified exactly).

{table}

Of the {len(sw['kappa'])} points of the kappa C3 curve, **{dominated}** are dominated by the front
(some front point has no larger `||S||_inf` and no smaller delay margin). Sweep time
{res.wall_time:.0f} s.

{md_figure("pareto_front.png", "synth's verified front of third-order designs against the paper's "
           "kappa C3 curve (Figs. 8 and 9 combined).", "Pareto front of peak sensitivity against delay margin")}
"""
    return SectionResult("pareto", "Pareto front: peak sensitivity against delay margin", md,
                         ["pareto_front.png"], numbers)
