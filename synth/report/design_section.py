"""Report section: designed controllers beside the paper's C3, 1.09 C3, Co1 and the literature."""

from __future__ import annotations

from ..design import design, paper_seeds, verify_controller
from ..plants import paper_plant
from ..sensitivity_bound import min_sensitivity
from .base import ReportContext, SectionResult, md_table

# (label, z, order, M) of the designs in the table; small budgets keep `synth reproduce` quick
CASES = (
    ("order 3, no bound", 1.281, 3, None),
    ("order 3, ‖S‖∞ <= 20", 1.281, 3, 20.0),
    ("order 3, ‖S‖∞ <= 13", 1.281, 3, 13.0),
    ("order 3, no bound", 1.7321, 3, None),
    ("order 2, no bound", 1.7321, 2, None),
)
STARTS = 3
TIME_LIMIT = 30.0

# docs/theory/paper_numbers.md
LITERATURE = (
    ("Xin & Liu 2013", 1.281, None, 0.0992),
    ("Gundes & Ozbay 2022, 2nd order", 1.281, 2, 0.0167),
    ("Gundes & Ozbay 2022, 3rd order", 1.281, 3, 0.0992),
    ("Ozbay et al. 2018 sec. 5.1.2", 1.281, 5, 0.13),
    ("Gundes & Ozbay 2022, 3rd order", 1.7321, 3, 0.04),
    ("Xin et al. 2023 (two controllers)", 1.7321, 2, 0.027),
)


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: designed controllers beside the paper's and the literature's.

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
    rows, numbers = [], {"designs": [], "paper": [], "literature": []}
    P = paper_plant(1.281)
    nps = min_sensitivity(P, build_controller=False)
    for name, C in paper_seeds(P):
        v = verify_controller(P, C)
        rows.append([name.replace("paper ", "paper "), 1.281, 3, "-", v.delay_margin, v.peak_sensitivity, "verified"])
        numbers["paper"].append({"name": name, "delay_margin": v.delay_margin, "peak_sensitivity": v.peak_sensitivity})
    for label, z, order, ref in LITERATURE:
        rows.append([label, z, order if order else "-", "-", ref, None, "published"])
        numbers["literature"].append({"name": label, "z": z, "delay_margin": ref})
    for label, z, order, M in CASES:
        ctx.progress(f"design: z = {z}, {label}")
        r = design(paper_plant(z), order=order, max_sensitivity=M, starts=STARTS, time_limit=TIME_LIMIT,
                   start_time_limit=TIME_LIMIT / 2)
        rows.append([f"synth design, {label}", z, r.order, "-" if M is None else M, r.delay_margin,
                     r.peak_sensitivity, r.status])
        numbers["designs"].append({"z": z, "order": order, "max_sensitivity": M, **{
            k: r.to_dict()[k] for k in ("status", "delay_margin", "peak_sensitivity", "controller", "ko", "wall_time")}})
    md = (f"Exact delay margins (s) and peak sensitivities of stable controllers. The Nevanlinna-Pick "
          f"floor of ||S||_inf at z = 1.281 is {nps.bound:.4f}. Designed controllers are re-verified by "
          f"the exact analysis (controller poles, stability intervals, delay margin, ||S||_inf).\n\n"
          + md_table(["controller", "z", "order", "bound M", "delay margin", "‖S‖∞", "status"], rows,
                     caption="Published controllers beside synth's designs at the same zero, order and bound."))
    numbers["sensitivity_floor"] = nps.bound
    return SectionResult("design", "Designed controllers versus the paper and the literature", md, [], numbers)
