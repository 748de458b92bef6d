"""Report section: maximal tolerable delay (Figs. 3, 4, 5), the paper's h_max table, best z and lr, better weights."""

from __future__ import annotations

import math

import numpy as np

from ..placement import best_zero, hmax_at_zero, hmax_curve, sensor_curve
from ..plants import DEFAULT_P1, DEFAULT_P2, AcrobotParams, acrobot_zero
from ..weights import optimize_weight
from .base import ReportContext, SectionResult, fmt, md_figure, md_table

PAPER = [(1.281, 0.172), (1.35, 0.17275), (1.7321, 0.127), (10.0, 0.035), (20.0, 0.103), (30.0, 0.135),
         (50.0, 0.163), (70.0, 0.174)]
LEVELS = (0.95, 1.0)
WEIGHT_Z = (0.3, 0.6, 0.9, 1.1, 1.281, 1.35, 1.5, 1.7321, 1.9, 2.05)


def _fig(ctx, name, draw):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(111)
    draw(ax)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(ctx.figure_path(name), dpi=110)
    return name


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: maximal tolerable delay (Figs. 3, 4, 5), best zero and sensor position, better weights.

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
    numbers: dict = {}
    figures: list[str] = []
    # --- table: paper numbers against the exact solver at both levels
    ctx.progress("hmax: the paper's h_max values at levels 0.95 and 1")
    rows, table = [], []
    for z, hp in PAPER:
        h95 = hmax_at_zero(z, level=0.95).h_max
        h1 = hmax_at_zero(z, level=1.0).h_max
        rows.append([z, hp, h95, 100 * (h95 - hp) / hp, h1])
        table.append({"z": z, "paper": hp, "level_0.95": h95, "level_1": h1, "rel_err_0.95": (h95 - hp) / hp})
    numbers["table"] = table
    # --- Fig. 5 and Fig. 4
    ctx.progress("hmax: Figs. 4 and 5 (h_max against z)")
    z5 = np.linspace(0.1, 2.05, 200)
    z4 = np.geomspace(6.103, 97.8, 120)
    c5 = {lv: hmax_curve(z5, level=lv, refine=False) for lv in LEVELS}
    c4 = {lv: hmax_curve(z4, level=lv, refine=False) for lv in LEVELS}
    best = {lv: best_zero(1.0, 1.7, level=lv, points=15) for lv in LEVELS}
    numbers["best_z"] = {str(lv): best[lv].to_dict() for lv in LEVELS}
    numbers["fig5"] = {"z": z5.tolist(), **{f"h_max_{lv}": c5[lv].h_max.tolist() for lv in LEVELS}}
    numbers["fig4"] = {"z": z4.tolist(), **{f"h_max_{lv}": c4[lv].h_max.tolist() for lv in LEVELS}}
    h_inf = {lv: hmax_at_zero(math.inf, level=lv).h_max for lv in LEVELS}
    numbers["h_max_zero_at_infinity"] = {str(lv): h_inf[lv] for lv in LEVELS}

    def draw5(ax):
        for lv in LEVELS:
            ax.plot(z5, c5[lv].h_max, label=f"exact, level {lv:g}")
            ax.plot([best[lv].z], [best[lv].h_max], "o", ms=5, color="k")
        pz = [p for p in PAPER if p[0] < DEFAULT_P1]
        ax.plot([p[0] for p in pz], [p[1] for p in pz], "s", mfc="none", color="C3", label="paper")
        ax.set_xlabel("zero z (0 < z < p1)")
        ax.set_ylabel("h_max (s)")
        ax.set_title("Fig. 5: maximal tolerable delay, z < p1")
        ax.legend()

    def draw4(ax):
        for lv in LEVELS:
            ax.plot(z4, c4[lv].h_max, label=f"exact, level {lv:g}")
            ax.axhline(h_inf[lv], ls=":", lw=1, color="gray")
        pz = [p for p in PAPER if p[0] > DEFAULT_P2]
        ax.plot([p[0] for p in pz], [p[1] for p in pz], "s", mfc="none", color="C3", label="paper")
        ax.set_xlabel("zero z (z > p2)")
        ax.set_ylabel("h_max (s)")
        ax.set_title("Fig. 4: maximal tolerable delay, z > p2 (dotted: z -> inf)")
        ax.legend()

    figures.append(_fig(ctx, "fig5_hmax_z_below_p1.png", draw5))
    figures.append(_fig(ctx, "fig4_hmax_z_above_p2.png", draw4))
    # --- Fig. 3 and the sensor position
    ctx.progress("hmax: Fig. 3 and h_max against the sensor position")
    params = AcrobotParams()
    lr = np.linspace(0.0, 1.1, 600)
    zlr = np.array([np.nan if (v := acrobot_zero(x, params)) is None else v for x in lr], dtype=float)
    s1 = sensor_curve(level=1.0, lr_range=(0.0, 2.0 / 3.0), points=121)
    s95 = sensor_curve(level=0.95, lr_range=(0.0, 2.0 / 3.0), points=121)
    sall = {lv: sensor_curve(level=lv, lr_range=(0.0, 2.0), points=201) for lv in LEVELS}
    numbers["sensor"] = {
        "first_run_level_1": {"lr": s1.best_lr, "z": s1.best_z, "h_max": s1.best_h_max},
        "first_run_level_0.95": {"lr": s95.best_lr, "z": s95.best_z, "h_max": s95.best_h_max},
        **{f"whole_link_level_{lv}": {"lr": sall[lv].best_lr, "z": sall[lv].best_z, "h_max": sall[lv].best_h_max,
                                       "is_supremum": sall[lv].best_is_supremum} for lv in LEVELS},
    }

    def draw3(ax):
        ax.plot(lr, zlr, lw=1.5)
        ax.set_yscale("log")
        ax.set_ylim(0.05, 200)
        ax.axvspan(2 / 3, 0.99871, color="gray", alpha=0.15, label="imaginary zeros")
        ax.axvline(s1.best_lr, ls="--", color="C3", lw=1, label=f"best on (0, 2/3): lr = {s1.best_lr:.3f}")
        ax.set_xlabel("sensor position lr (m)")
        ax.set_ylabel("zero z")
        ax.set_title("Fig. 3: right-half-plane zero against lr")
        ax.legend(loc="upper right")

    figures.append(_fig(ctx, "fig3_zero_vs_lr.png", draw3))

    def draw_lr(ax):
        for lv, sc in ((1.0, s1), (0.95, s95)):
            ax.plot(sc.lr, sc.h_max, label=f"level {lv:g}")
            ax.plot([sc.best_lr], [sc.best_h_max], "o", color="k", ms=4)
        ax.set_xlabel("sensor position lr (m)")
        ax.set_ylabel("h_max (s)")
        ax.set_title("h_max against sensor position (Fig. 3 composed with Fig. 5)")
        ax.legend()

    figures.append(_fig(ctx, "hmax_vs_lr.png", draw_lr))
    # --- better weights (beside Fig. 5)
    ctx.progress("hmax: optimizing first-order weights along z (level 1)")
    opt = []
    prev = None
    for z in WEIGHT_Z:
        o = optimize_weight(z, level=1.0, order=1)
        opt.append(o)
        prev = o
    ctx.progress("hmax: second-order weight at z = 1.281 (level 0.95)")
    o2 = optimize_weight(1.281, level=0.95, order=2, maxfev=400)
    o1_95 = optimize_weight(1.281, level=0.95, order=1)
    numbers["weights"] = {
        "level": 1.0,
        "z": list(WEIGHT_Z),
        "paper": [o.paper_h_max for o in opt],
        "order1": [o.h_max for o in opt],
        "order1_weights": [o.weight.params for o in opt],
        "z1281_level_0.95": {"paper": o2.paper_h_max, "order1": o1_95.h_max, "order2": o2.h_max,
                             "order2_weight": o2.weight.params},
    }

    def draw_w(ax):
        ax.plot(z5, c5[1.0].h_max, label="paper weight (eqs. 10-12)")
        ax.plot(WEIGHT_Z, [o.h_max for o in opt], "o-", label="optimized (s+a)/(s+b)")
        ax.set_xlabel("zero z (0 < z < p1)")
        ax.set_ylabel("h_max (s), level 1")
        ax.set_title("What the paper's weight leaves on the table")
        ax.legend()

    figures.append(_fig(ctx, "hmax_weight_optimization.png", draw_w))
    _ = prev
    # --- markdown
    md = [
        "Exact maximal tolerable delay `h_max(level) = sup{h : gamma_h < level}` of the paper's "
        "construction, from the first root in h of det M(level, h) (synth.hinf; cross-checked "
        "against Padé-Nehari to ~1e-10). The paper's numbers match level 0.95, not 1 (docs/theory/gamma_h.md#which-level-the-paper-used).",
        "",
        md_table(["z", "paper h_max", "ours, level 0.95", "rel. diff (%)", "ours, level 1"], rows, digits=5,
                 caption="The paper's printed h_max against the exact value at small-gain levels 0.95 and 1."),
        "",
        f"Best zero on (0, p1): z = {fmt(best[0.95].z, 5)} with h_max = {fmt(best[0.95].h_max, 5)} s at level 0.95 "
        f"(paper: 0.17275 s at z = 1.35); z = {fmt(best[1.0].z, 5)}, h_max = {fmt(best[1.0].h_max, 5)} s at "
        "level 1. The peak is flat: h_max(1.35) differs from the maximum by less than 2e-5 s.",
        "",
        md_figure("fig3_zero_vs_lr.png", "Fig. 3 of the paper, recomputed: where the sensor sits decides the "
                  "plant's right-half-plane zero; the shaded band has imaginary zeros.",
                  "zero z against sensor position lr"),
        "",
        md_figure("fig4_hmax_z_above_p2.png", "Fig. 4 of the paper, recomputed: exact h_max for zeros beyond "
                  "the second pole p2, at the two small-gain levels.", "h_max against z for z > p2"),
        "",
        md_figure("fig5_hmax_z_below_p1.png", "Fig. 5 of the paper, recomputed: exact h_max for zeros below "
                  "the first pole p1; dots mark the best zero at each level.", "h_max against z for z < p1"),
        "",
        f"For z > p2, h_max increases with z towards the zero-at-infinity limit "
        f"{fmt(h_inf[0.95], 5)} s (level 0.95) / {fmt(h_inf[1.0], 5)} s (level 1).",
        "",
        md_figure("hmax_vs_lr.png", "Figs. 3 and 5 composed: h_max as a function of where the sensor sits; "
                  "dots mark the best position at each level.", "h_max against sensor position lr"),
        "",
        f"**Best sensor position.** On the first admissible run (0 <= lr < 2/3): lr = {fmt(s1.best_lr, 4)} m "
        f"(z = {fmt(s1.best_z, 4)}), h_max = {fmt(s1.best_h_max, 5)} s at level 1 "
        f"({fmt(s95.best_h_max, 5)} s at level 0.95, lr = {fmt(s95.best_lr, 4)} m). On the whole link the "
        f"supremum is at lr = {fmt(sall[1.0].best_lr, 6)} m, where the zero goes to infinity: "
        f"h_max -> {fmt(sall[1.0].best_h_max, 5)} s (level 1), {fmt(sall[0.95].best_h_max, 5)} s (level 0.95); "
        "just left of it the zeros are imaginary, so that optimum sits on a knife edge (the paper's "
        "'lr slightly less than 1').",
        "",
        "**Better weights.** Optimizing Wo = (s+a)/(s+b) at each z (level 1):",
        "",
        md_table(["z", "paper weight", "optimized (s+a)/(s+b)", "gain (s)", "a", "b"],
                 [[o.z, o.paper_h_max, o.h_max, o.gain_s, o.weight.params["a"], o.weight.params["b"]] for o in opt],
                 digits=5, caption="h_max (s, level 1) with the paper's weight and with the best first-order weight."),
        "",
        f"At z = 1.281, level 0.95: paper {fmt(o2.paper_h_max, 5)} s, best first order {fmt(o1_95.h_max, 5)} s, "
        f"best second order (pole/zero damping >= 0.2) {fmt(o2.h_max, 5)} s. The second-order optimum sits on "
        "the damping floor (the search would push the weight's poles to the imaginary axis), and a free gain "
        "k in k (s+a)/(s+b) runs to 0 at level 1 (R -> 1, a positive-real limit); both are suprema, not weights.",
        "",
        md_figure("hmax_weight_optimization.png", "What the paper's weight leaves on the table: h_max at level 1 "
                  "with the paper's weight (line) and with the optimized first-order weight (dots).",
                  "h_max with the paper's and the optimized weights against z"),
    ]
    return SectionResult(key="hmax", title="Maximal tolerable delay and sensor placement (Figs. 3-5)",
                         markdown="\n".join(md), figures=figures, numbers=numbers)
