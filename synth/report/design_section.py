"""Report section: designed controllers beside the paper's C3, 1.09 C3, Co1 and the literature."""

from __future__ import annotations

from ..design import design_ceiling, paper_seeds, verify_controller
from ..plants import paper_plant
from ..sensitivity_bound import min_sensitivity
from .base import ReportContext, SectionResult, md_table
from .shared import TABLE_CASES as CASES
from .shared import is_sweep_case, sweep_part, sweep_part_of, sweep_point, table_designs

#: The shared computations (synth.report.shared) this section reads: the parts of the sweep that
#: design its rows, and the table's own designs.
NEEDS = tuple(dict.fromkeys(sweep_part_of(M) for _, z, order, M in CASES if is_sweep_case(z, order, M))) + (
    "table_designs",)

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
    c0 = design_ceiling(P)
    for name, C in paper_seeds(P):
        v = verify_controller(P, C)
        rows.append([name.replace("paper ", "paper "), 1.281, 3, "-", v.delay_margin, v.peak_sensitivity,
                     c0.ceiling, c0.fraction(v.delay_margin), "verified"])
        numbers["paper"].append({"name": name, "delay_margin": v.delay_margin, "peak_sensitivity": v.peak_sensitivity,
                                 "ceiling": c0.ceiling, "ceiling_ratio": c0.fraction(v.delay_margin)})
    for label, z, order, ref in LITERATURE:
        cz = design_ceiling(paper_plant(z))
        rows.append([label, z, order if order else "-", "-", ref, None, cz.ceiling, cz.fraction(ref), "published"])
        numbers["literature"].append({"name": label, "z": z, "delay_margin": ref, "ceiling": cz.ceiling,
                                      "ceiling_ratio": cz.fraction(ref)})
    own = table_designs(ctx.progress)
    for (label, z, order, M), r in zip(CASES, own):
        shared = is_sweep_case(z, order, M)
        if shared:
            # the same (plant, order, bound) is a point of the Pareto sweep: designed once
            p = sweep_point(M, ctx.progress)
            d = p.to_dict()
            d["ko"] = sweep_part(M).ko
            status = p.status
        else:
            d, status = r.to_dict(), r.status
        ratio = d["ceiling_ratio"]
        ceil = d["ceiling"]["ceiling"] if d["ceiling"] is not None else None
        rows.append([f"synth design, {label}", z, order, "-" if M is None else M, d["delay_margin"],
                     d["peak_sensitivity"], ceil, ratio, status])
        numbers["designs"].append({"z": z, "order": order, "max_sensitivity": M, "shared_with_pareto": shared,
                                   "ceiling": ceil, "ceiling_ratio": ratio, **{
            k: d[k] for k in ("status", "delay_margin", "peak_sensitivity", "controller", "ko", "wall_time")}})
    md = (f"Exact delay margins (s) and peak sensitivities of stable controllers. The Nevanlinna-Pick "
          f"floor of ||S||_inf at z = 1.281 is {nps.bound:.4f}. Designed controllers are re-verified by "
          f"the exact analysis (controller poles, stability intervals, delay margin, ||S||_inf).\n\n"
          + "The ceiling is the certified upper bound on the delay margin of any LTI controller "
          "(stable or not) for the plant, under the row's bound if any (`synth limits`); the published "
          "rows are compared with the unbounded ceiling. The designs at ‖S‖∞ <= 13 and <= 20 are the "
          "Pareto sweep's points of the same bounds (designed once).\n\n"
          + md_table(["controller", "z", "order", "bound M", "delay margin", "‖S‖∞", "ceiling (s)",
                      "margin / ceiling", "status"], rows,
                     caption="Published controllers beside synth's designs at the same zero, order and bound."))
    numbers["sensitivity_floor"] = nps.bound
    return SectionResult("design", "Designed controllers versus the paper and the literature", md, [], numbers)
