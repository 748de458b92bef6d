"""Report section: one controller for the uncertain acrobot, checked on the nonlinear model.

The set is Spong's acrobot with both masses within +-10 % and the sensor at
``lr`` in [0.50, 0.56] m (the nominal plant at 0.53 m, then the 8 vertices of
the box).  The robust design maximizes the worst-case exact margin over the
set (no bound on ``||S||``: :data:`BOUND`); the nominal design (lr = 0.53
only) is evaluated on the same set and on a fresh validation sample.  Both
controllers then run the nonlinear acrobot (:func:`synth.simulate.simulate`)
at delays below and above their margins: the robust one on the set's worst
plant, the nominal one on the nominal plant and on that worst plant.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import closed_loop_poles
from ..design.robust import robust_design
from ..lti import series
from ..plantset import uncertain_acrobot
from .base import ReportContext, SectionResult, md_figure, md_table

RANGES = {"m1": "+-10%", "m2": "+-10%", "lr": [0.50, 0.56]}
NOMINAL_LR = 0.53
ORDER = 3
BOUND = None             # no bound on ||S||: with ||S|| <= 30 on every plant no robust controller was found
TIME_LIMIT = 300.0       # a safety cap (wall seconds); the work is bounded by STARTS and convergence
STARTS = 1
VALIDATION = 50          # a smaller validation sample than the CLI's default, to keep the report quick
VALIDATION_SEED = 2026
DELAY_FACTORS = (0.5, 1.5)  # simulated delays, relative to each controller's margin
# The nonlinear runs: a small initial angle, a short horizon (the margin-optimal controllers have
# controller poles near 1e5-1e6 rad/s and lightly damped slow modes, so the runs are costly and
# settle slowly); balanced = |theta| within SETTLE rad over the last SETTLE_WINDOW s.
X0 = 1e-3
DURATION = 3.0       # s: long enough for the 0.5x runs to stay within SETTLE over the last window
SETTLE = 0.05
SETTLE_WINDOW = 0.3


def _simulate(C, member, delay):
    from ..simulate import simulate

    return simulate(C, lr=member.lr, params=member.params, delay=delay, duration=DURATION, x0=(X0, 0.0, 0.0, 0.0),
                    samples=301, settle_tolerance=SETTLE, settle_window=SETTLE_WINDOW, rtol=1e-6, atol=1e-12)


def _bound_text() -> str:
    return "no bound on ||S||_inf" if BOUND is None else f"||S||_inf <= {BOUND:g} on every plant"


def _slow_roots_text(slowest: dict) -> str:
    """Why a short run does not settle: the slowest closed-loop roots, as time constants."""
    stable = {k: r for k, r in slowest.items() if r.real < 0}
    unstable = [k for k, r in slowest.items() if r.real >= 0]
    parts = [f"{name} on {plant}: {-1.0 / r.real:.3g} s" for (name, plant), r in stable.items()]
    text = ("Decay time constants of the slowest closed-loop root of the linear loops without delay: "
            + "; ".join(parts) + ".")
    if unstable:
        text += " Unstable without delay: " + ", ".join(f"{n} on {p}" for n, p in unstable) + "."
    return (text + " The margin-optimal designs leave a closed-loop root next to the imaginary axis, so "
            "even below the margin a run cannot settle within any affordable horizon; the runs separate the "
            "cases by growth (reaching 1 rad, or the largest angle over the last window) rather than by "
            "settling.")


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
    ctx.progress(f"robust: design over {len(pset)} acrobot plants, order {ORDER}, {_bound_text()}")
    res = robust_design(pset, order=ORDER, max_sensitivity=BOUND, starts=STARTS, time_limit=TIME_LIMIT,
                        start_time_limit=TIME_LIMIT / 2, validation_size=VALIDATION, validation_seed=VALIDATION_SEED)
    nom = res.nominal_design
    val = res.validation
    rows = []
    if nom is not None and res.nominal_margins is not None:
        unstable = sum(1 for s in res.nominal_margins.stable_at_zero if not s)
        vun = sum(1 for s in val.nominal.stable_at_zero if not s) if val.nominal is not None else None
        rows.append(["nominal design (lr = 0.53 only)", nom.delay_margin, res.nominal_margins.worst,
                     f"{res.nominal_margins.worst_label} ({unstable} of {len(pset)} unstable)",
                     val.nominal.worst if val.nominal is not None else None,
                     f"{vun} of {val.size}" if vun is not None else None, nom.status])
    rows.append(["robust design (the set)", res.nominal_margin, res.worst_margin, res.worst_plant,
                 val.worst if val.available else None, f"{val.unstable} of {val.size}" if val.available else None,
                 res.status])
    seed_name = res.set_seed.name if res.set_seed is not None else ""
    numbers = {"ranges": {k: list(v) for k, v in pset.ranges.items()}, "bound": BOUND, "order": ORDER,
               "robust": {"worst_margin": res.worst_margin, "worst_plant": res.worst_plant,
                          "nominal_margin": res.nominal_margin, "peak_sensitivity": res.peak_sensitivity,
                          "status": res.status, "validation_worst": val.worst if val.available else None,
                          "validation_unstable": val.unstable, "margins": list(res.margins.margins)
                          if res.margins is not None else None},
               "nominal": None if nom is None else {
                   "nominal_margin": nom.delay_margin,
                   "worst_margin": res.nominal_margins.worst if res.nominal_margins is not None else None,
                   "margins": list(res.nominal_margins.margins) if res.nominal_margins is not None else None,
                   "validation_worst": val.nominal.worst if val.nominal is not None else None},
               "validation": {"size": val.size, "seed": val.seed, "note": val.note}, "simulations": []}
    figures = []
    md = (f"Spong's acrobot with m1, m2 within +-10 % and the sensor at lr in [0.50, 0.56] m: the nominal plant "
          f"(lr = 0.53 m) and the {len(pset) - 1} vertices of the box form the design set. The robust design "
          f"maximizes the worst-case exact delay margin over the set ({_bound_text()}, order {ORDER}); it is "
          f"verified plant by plant and then validated on {val.size} plants drawn afresh (seed {val.seed}) that "
          f"the optimizer never saw. The nominal design is optimized for lr = 0.53 only, with the same settings. "
          f"The margin-optimal nominal controllers keep their loop gain close to 1 over a wide band, so they do "
          f"not survive the set's spread of plant gains (about +-12 %); no seed built for one plant stabilizes "
          f"the whole set, so the set design starts from a controller found by a search over the closed-loop "
          f"roots of every plant (`synth.design.set_seeds`)."
          + (f" Here it started from {seed_name}." if seed_name else "")
          + " Margins in seconds; 0 means unstable without delay.\n\n"
          + md_table(["controller", "margin, nominal plant", "worst margin on the set", "worst plant",
                      "worst margin, validation sample", "unstable on the sample", "status"], rows,
                     caption="Nominal against robust design on the uncertain acrobot."))
    if res.status != "verified":
        notes = "; ".join(res.design.stats.get("seed_notes", []))
        md += (f"\n\nThe robust design did not verify within the section's {TIME_LIMIT:g} s budget: {res.reason}"
               + (f" ({notes})" if notes else "") + ".\n")
        numbers["robust"]["notes"] = res.design.stats.get("seed_notes", [])
    worst = next((m for m in pset.members if m.label == res.worst_plant), pset.nominal)
    numbers["simulated_plant"] = worst.label
    # (controller, plant, reference margin): the robust controller on its worst plant; the nominal
    # design on the nominal plant (its own margin) and on the same worst plant at those delays
    cases = []
    if res.controller is not None and res.worst_margin > 0 and math.isfinite(res.worst_margin):
        cases.append(("robust", res.controller, worst, res.worst_margin, "robust worst-case margin"))
    if nom is not None and nom.controller is not None and nom.delay_margin > 0 and math.isfinite(nom.delay_margin):
        cases.append(("nominal", nom.controller, pset.nominal, nom.delay_margin, "nominal design's margin"))
        if worst.label != pset.nominal.label:
            cases.append(("nominal", nom.controller, worst, nom.delay_margin, "nominal design's margin"))
    if cases:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        ctx.progress("robust: nonlinear simulations")
        fig, axes = plt.subplots(len(DELAY_FACTORS), 1, figsize=(7.0, 5.5), sharex=True)
        sim_rows = []
        slowest = {}
        for name, C, member, _, _ in cases:
            # the slowest closed-loop root of the linear loop without delay (exact roots): why a
            # short run cannot show it settle
            roots = closed_loop_poles(series(member.plant, C))
            r = roots[int(np.argmax(roots.real))]
            slowest[(name, member.label)] = r
            numbers.setdefault("slowest_roots", []).append({"controller": name, "plant": member.label,
                                                            "root": [float(r.real), float(r.imag)]})
        for ax, f in zip(axes, DELAY_FACTORS):
            for name, C, member, ref, ref_name in cases:
                if name == "nominal" and member.label != pset.nominal.label and f != DELAY_FACTORS[0]:
                    continue  # unstable on the worst plant even without delay: one run shows it
                h = f * ref
                sim = _simulate(C, member, h)
                ax.plot(sim.t, sim.theta1, label=f"{name} on {member.label}, h = {h:.3g} s: {sim.status}")
                r = slowest[(name, member.label)]
                sim_rows.append([name, member.label, f"{f:g} x {ref:.4g} ({ref_name}) = {h:.4g}", sim.status,
                                 sim.criterion.replace("|", "\\|"), f"{r.real:.3g} {'+-' if r.imag else ''}"
                                 + (f"{abs(r.imag):.3g}j" if r.imag else "")])
                numbers["simulations"].append({"controller": name, "plant": member.label, "delay": h,
                                               "reference": ref_name, "factor": f, "status": sim.status,
                                               "criterion": sim.criterion})
            ax.set_ylabel(r"$\theta_1$ (rad)")
            ax.set_title(f"{f:g} x each controller's margin", fontsize="small")
            ax.set_yscale("symlog", linthresh=X0)
            ax.set_ylim(-1.1, 1.1)
            ax.legend(loc="best", fontsize="x-small")
        axes[-1].set_xlabel("time (s)")
        fig.tight_layout()
        fig.savefig(ctx.figure_path("robust_simulations.png"), dpi=110)
        plt.close(fig)
        figures.append("robust_simulations.png")
        md += ("\n\n" + md_table(["controller", "plant", "delay h (s)", "nonlinear acrobot", "criterion",
                                   "slowest closed-loop root, linear, h = 0 (1/s)"], sim_rows,
                                 caption=f"Nonlinear simulations below and above each controller's margin (the "
                                         f"robust controller on the set's worst plant, the nominal design on the "
                                         f"nominal plant, and once on that worst plant): initial angle {X0:g} rad, "
                                         f"exact delay, {DURATION:g} s; balanced means |theta| <= {SETTLE:g} rad "
                                         f"over the last {SETTLE_WINDOW:g} s, fell that it reached 1 rad or did "
                                         f"not come back within {SETTLE:g} rad.")
               + "\n\n" + _slow_roots_text(slowest)
               + "\n\n"
               + md_figure("robust_simulations.png",
                                    "Nonlinear acrobot under the robust and the nominal controller below and "
                                    "above their margins.", "theta1 of the nonlinear acrobot"))
    return SectionResult("robust", "One controller for the uncertain acrobot", md, figures, numbers)
