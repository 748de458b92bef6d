"""Report section: one controller for the uncertain acrobot, checked on the nonlinear model.

The set is Spong's acrobot with both masses within +-10 % and the sensor at
``lr`` in [0.50, 0.56] m (the nominal plant at 0.53 m, then the 8 vertices of
the box).  The robust design maximizes the worst-case exact margin over the
set under the bound :data:`BOUND` on every plant; the nominal design (lr =
0.53 only) is evaluated on the same set and on a fresh validation sample.
Both controllers then run the nonlinear acrobot (:func:`synth.simulate.simulate`)
on the set's worst plant at delays below and above the robust worst-case margin.
"""

from __future__ import annotations

import math

from ..design.robust import robust_design
from ..plantset import uncertain_acrobot
from .base import ReportContext, SectionResult, md_figure, md_table

RANGES = {"m1": "+-10%", "m2": "+-10%", "lr": [0.50, 0.56]}
NOMINAL_LR = 0.53
ORDER = 3
BOUND = 30.0
TIME_LIMIT = 60.0        # the whole section's design budget (nominal design included)
STARTS = 4
VALIDATION = 50          # a smaller validation sample than the CLI's default, to keep the report quick
VALIDATION_SEED = 2026
DELAY_FACTORS = (0.8, 1.25)  # simulated delays, relative to the robust worst-case margin


def _simulate(C, member, delay):
    from ..simulate import simulate

    return simulate(C, lr=member.lr, params=member.params, delay=delay, duration=10.0, x0=(0.02, 0.0, 0.0, 0.0),
                    samples=801)


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: the robust acrobot design and its nonlinear check.

    Parameters
    ----------
    ctx : ReportContext
        Output folder (figures are written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file names and machine-readable numbers.
    """
    pset = uncertain_acrobot(RANGES, lr=NOMINAL_LR)
    ctx.progress(f"robust: design over {len(pset)} acrobot plants, order {ORDER}, ||S|| <= {BOUND:g}")
    res = robust_design(pset, order=ORDER, max_sensitivity=BOUND, starts=STARTS, time_limit=TIME_LIMIT,
                        start_time_limit=TIME_LIMIT / 4, validation_size=VALIDATION, validation_seed=VALIDATION_SEED)
    nom = res.nominal_design
    val = res.validation
    rows = []
    if nom is not None and res.nominal_margins is not None:
        rows.append(["nominal design (lr = 0.53 only)", nom.delay_margin, res.nominal_margins.worst,
                     res.nominal_margins.worst_label, val.nominal.worst if val.nominal is not None else None,
                     nom.status])
    rows.append(["robust design (the set)", res.nominal_margin, res.worst_margin, res.worst_plant,
                 val.worst if val.available else None, res.status])
    numbers = {"ranges": {k: list(v) for k, v in pset.ranges.items()}, "bound": BOUND, "order": ORDER,
               "robust": {"worst_margin": res.worst_margin, "worst_plant": res.worst_plant,
                          "nominal_margin": res.nominal_margin, "peak_sensitivity": res.peak_sensitivity,
                          "status": res.status, "validation_worst": val.worst if val.available else None,
                          "validation_unstable": val.unstable},
               "nominal": None if nom is None else {
                   "nominal_margin": nom.delay_margin,
                   "worst_margin": res.nominal_margins.worst if res.nominal_margins is not None else None,
                   "validation_worst": val.nominal.worst if val.nominal is not None else None},
               "validation": {"size": val.size, "seed": val.seed, "note": val.note}, "simulations": []}
    figures = []
    md = (f"Spong's acrobot with m1, m2 within +-10 % and the sensor at lr in [0.50, 0.56] m: the nominal plant "
          f"(lr = 0.53 m) and the {len(pset) - 1} vertices of the box form the design set. The robust design "
          f"maximizes the worst-case exact delay margin over the set with ||S||_inf <= {BOUND:g} on every plant "
          f"(order {ORDER}); it is verified plant by plant and then validated on {val.size} plants drawn afresh "
          f"(seed {val.seed}) that the optimizer never saw. The nominal design is optimized for lr = 0.53 only "
          f"under the same bound. Margins in seconds.\n\n"
          + md_table(["controller", "margin, nominal plant", "worst margin on the set", "worst plant",
                      "worst margin, validation sample", "status"], rows,
                     caption="Nominal against robust design on the uncertain acrobot."))
    if res.status != "verified":
        notes = "; ".join(res.design.stats.get("seed_notes", []))
        md += (f"\n\nThe robust design did not verify within the section's {TIME_LIMIT:g} s budget: {res.reason}"
               + (f" ({notes})" if notes else "") + ". The margin-optimal nominal designs are very sensitive "
               "to the sensor position, and the worst-case margin under the bound shrinks quickly as the set "
               "grows from the nominal plant; a longer budget (`synth design problems/acrobot_uncertain.toml "
               "--time-limit 600`) or a higher order is needed for this box.\n")
        numbers["robust"]["notes"] = res.design.stats.get("seed_notes", [])
    wc = res.worst_margin
    ref_name = "robust worst-case margin"
    if not (wc > 0 and math.isfinite(wc)) and nom is not None:
        # no robust margin to bracket: delays relative to the nominal design's own margin
        wc, ref_name = nom.delay_margin, "nominal design's margin on lr = 0.53"
    label = res.worst_plant or (res.nominal_margins.worst_label if res.nominal_margins is not None else "")
    worst = next((m for m in pset.members if m.label == label), pset.nominal)
    numbers["simulated_plant"] = worst.label
    numbers["simulated_reference"] = {"name": ref_name, "delay": wc}
    if wc > 0 and math.isfinite(wc):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        ctx.progress("robust: nonlinear simulations")
        controllers = ([("robust", res.controller)] if res.controller is not None else []) + (
            [("nominal", nom.controller)] if nom is not None and nom.controller is not None else [])
        fig, axes = plt.subplots(len(DELAY_FACTORS), 1, figsize=(7.0, 5.5), sharex=True)
        sim_rows = []
        for ax, f in zip(axes, DELAY_FACTORS):
            h = f * wc
            for name, C in controllers:
                sim = _simulate(C, worst, h)
                ax.plot(sim.t, sim.theta1, label=f"{name}: {sim.status}")
                sim_rows.append([name, f"{f:g} x {wc:.4g} = {h:.4g}", sim.status, sim.criterion.replace("|", "\\|")])
                numbers["simulations"].append({"controller": name, "delay": h, "status": sim.status,
                                               "criterion": sim.criterion})
            ax.set_ylabel(r"$\theta_1$ (rad)")
            ax.set_title(f"h = {h:.4g} s ({f:g} x {ref_name}), plant {worst.label}", fontsize="small")
            ax.set_ylim(-1.1, 1.1)
            ax.legend(loc="best", fontsize="small")
        axes[-1].set_xlabel("time (s)")
        fig.tight_layout()
        fig.savefig(ctx.figure_path("robust_simulations.png"), dpi=110)
        plt.close(fig)
        figures.append("robust_simulations.png")
        md += ("\n\n" + md_table(["controller", "delay h (s)", "nonlinear acrobot", "criterion"], sim_rows,
                                 caption=f"Nonlinear simulations on the set's worst plant ({worst.label}) at delays "
                                         f"relative to the {ref_name}, initial angle 0.02 rad, exact delay.")
               + "\n\n" + md_figure("robust_simulations.png",
                                    f"Nonlinear acrobot under the {' and the '.join(n for n, _ in controllers)} "
                                    f"controller below and above the {ref_name}.", "theta1 of the nonlinear acrobot"))
    return SectionResult("robust", "One controller for the uncertain acrobot", md, figures, numbers)
