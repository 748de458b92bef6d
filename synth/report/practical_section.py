"""Report section: practical designs (bounded control effort) beside the paper's C3.

The third-order design at ``||S||_inf <= 13`` reaches its margin with a huge
high-frequency gain (``|C(inf)|`` about 6e10).  This section bounds
``||KS||_inf`` too and puts every figure of each loop side by side.  It stays
cheap: the unbounded-effort design is the report's Pareto sweep point at
``||S||_inf <= 13`` (:mod:`synth.report.shared`, designed once per report) and
is re-verified here, and each effort-bounded design is a short continuation from it
(its fastest poles moved down, :mod:`synth.design.goal_seeds`, then a few
trust-region rounds), about five seconds of CPU each.  Every number is
re-verified exactly (:func:`synth.design.verify_controller` with the goals).
"""

from __future__ import annotations

import numpy as np

from ..design import design, verify_controller
from ..design.goal_seeds import CONTINUATION_SEED
from ..design.goals import MaxControlSensitivity
from ..limits import control_sensitivity_floor
from ..lti import as_rational
from ..plants import paper_plant
from ..plots import new_figure
from ..problems import load
from .base import ReportContext, SectionResult, md_figure, md_table
from .paths import problem_path
from .shared import sweep_part_of, sweep_point

#: Bounds on ||KS||_inf of the effort-bounded designs (z = 1.281, order 3, ||S||_inf <= 13).
KS_BOUNDS = (1e4, 3000.0, 1000.0)
M = 13.0
#: Budget of each short continuation (rounds of its one start; a time cap).
ROUNDS = 4
TIME_LIMIT = 120.0  # a cap only (wall time under load); ROUNDS bounds the work
FIGURE = "practical_bode.png"
#: Shared computations this section reads: the part of the Pareto sweep that designs its point at
#: ``||S||_inf <= 13`` (the section starts when that point is done, beside the rest of the sweep).
NEEDS = (sweep_part_of(M),)


def _figures_row(label: str, ver) -> list:
    f = ver.figures
    return [label, f.delay_margin, f.sensitivity, f.complementary_sensitivity, f.control_sensitivity,
            f.controller_high_frequency_gain, f.controller_pole_magnitude, f.gain_margin, f.phase_margin_deg,
            "verified" if ver.verified else ver.reason]


def _numbers(label: str, ver, C) -> dict:
    f = ver.figures
    r = as_rational(C)
    return {"label": label, "verified": ver.verified, "delay_margin": f.delay_margin, "sensitivity": f.sensitivity,
            "complementary_sensitivity": f.complementary_sensitivity, "control_sensitivity": f.control_sensitivity,
            "controller_high_frequency_gain": f.controller_high_frequency_gain,
            "controller_pole_magnitude": f.controller_pole_magnitude, "gain_margin": f.gain_margin,
            "phase_margin_deg": f.phase_margin_deg, "active_goals": list(f.active_goals),
            "controller": {"num": r.num.tolist(), "den": r.den.tolist()}}


def _unbounded_design():
    """The order-3 design at ``||S||_inf <= 13``: the report's Pareto sweep point (``None`` if it failed)."""
    point = sweep_point(M)
    return None if point is None else point.controller


def effort_bounded_designs(plant, seed, bounds=KS_BOUNDS, *, progress=None) -> list[tuple]:
    """Short continuations from ``seed`` to designs under ``||S|| <= M`` and each ``||KS|| <= K``.

    The bounds are taken in the order given (loosest first); each design starts from
    the verified design of the bound before it (the first from ``seed``), so each
    continuation closes a factor of about 3 in ``||KS||`` instead of the seed's 1e7.

    Parameters
    ----------
    plant : SystemLike
        The plant.
    seed : SystemLike
        The design without the effort bound (the continuation's designated start:
        the engine tries its moved-pole variants first).
    bounds : sequence of float
        The bounds ``K`` on ``||KS||_inf``.
    progress : callable, optional
        ``progress(message)`` for one line per bound.

    Returns
    -------
    list of (label, controller, verification)
        One entry per bound whose design returned a controller, re-verified
        here with the bound as a goal (:func:`synth.design.verify_controller`).
    """
    say = progress or (lambda msg: None)
    out = []
    start = seed
    for K in bounds:
        say(f"practical: ||KS|| <= {K:g}")
        goal = MaxControlSensitivity(K)
        r = design(plant, order=3, max_sensitivity=M, goals=(goal,), extra_seeds=[(CONTINUATION_SEED, start)],
                   loose_share=0.0, starts=1, max_rounds=ROUNDS, time_limit=TIME_LIMIT, start_time_limit=TIME_LIMIT)
        if r.controller is None:
            continue
        ver = verify_controller(plant, r.controller, M, goals=(goal,))  # re-verified here
        out.append((f"order 3, ‖S‖∞ <= 13, ‖KS‖∞ <= {K:g}", r.controller, ver))
        if ver.verified:
            # a continuation in the bound: the next, tighter bound starts from this design
            start = r.controller
    return out


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: practical designs beside C3 with every exact figure.

    Parameters
    ----------
    ctx : ReportContext
        Output folder (the Bode figure is written there) and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown, figure file name and machine-readable numbers.
    """
    ctx.progress("practical: C3, the ||S|| <= 13 design and effort-bounded designs")
    P = paper_plant(1.281)
    c3 = load(problem_path("c3.toml")).controller
    loops = [("paper C3", c3, verify_controller(P, c3))]
    C13 = _unbounded_design()
    if C13 is not None:
        loops.append(("order 3, ‖S‖∞ <= 13", C13, verify_controller(P, C13, M)))
        loops += effort_bounded_designs(P, C13, progress=ctx.progress)
    floor = control_sensitivity_floor(P).floor
    rows = [_figures_row(label, ver) for label, _, ver in loops]
    numbers = {"ks_floor": floor, "loops": [_numbers(label, ver, C) for label, C, ver in loops]}
    table = md_table(["loop", "delay margin (s)", "‖S‖∞", "‖T‖∞", "‖KS‖∞", "C(∞) (high-frequency gain)", "fastest controller pole (rad/s)",
                      "gain margin", "phase margin (deg)", "status"], rows,
                     caption="Every figure exact (Hamiltonian norms, roots, the exact delay margin) on the "
                             "returned controller; margins at zero delay, the smallest over the crossovers.")
    fig = new_figure(figsize=(9, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    w = np.logspace(-2, 6, 1200)
    Pr = as_rational(P)
    for label, C, _ in loops:
        Cr = as_rational(C)
        L = Pr.freqresp(w) * Cr.freqresp(w)
        ax1.loglog(w, np.abs(L), label=label)
        ax2.loglog(w, np.abs(Cr.freqresp(w) / (1 + L)), label=label)
    ax1.axhline(1.0, color="0.6", lw=0.8)
    ax1.set(xlabel="ω (rad/s)", ylabel="|L(jω)|", title="open loop")
    ax2.axhline(floor, color="0.6", lw=0.8, ls="--", label=f"Glover floor {floor:.4g}")
    ax2.set(xlabel="ω (rad/s)", ylabel="|K S(jω)|", title="control sensitivity")
    ax2.legend(fontsize=7)
    fig.savefig(ctx.figure_path(FIGURE), dpi=110)
    src = ("The ‖S‖∞ <= 13 design is the Pareto sweep's point at that bound (this report's own design), "
           "re-verified here; the "
           f"‖KS‖-bounded designs are short continuations ({ROUNDS} trust-region rounds from moved-pole "
           "seeds), the loosest bound from it and each tighter one from the design before, so these "
           "margins are at most what a full `synth design` reaches (README, Tuning goals).") if C13 is not None else (
        "(the Pareto sweep found no verified design at ‖S‖∞ <= 13, so there is no seed for the "
        "effort-bounded designs)")
    md = f"""
z = 1.281, order 3. The design that maximizes the delay margin under `‖S‖∞ <= 13` alone holds
`|L(jω)|` near 1 up to about 1e5 rad/s, so its control sensitivity and high-frequency gain are
near 6e10; bounding `‖KS‖∞` as well (Glover's floor: {floor:.4g}) costs margin, steeply near the floor.

{table}

{src}

{md_figure(FIGURE, "Open-loop gain |L(jω)| and control sensitivity |KS(jω)| of C3, the ‖S‖∞ <= 13 design "
           "and the ‖KS‖-bounded designs.", "Bode magnitudes of L and KS")}
"""
    return SectionResult("practical", "Practical designs: bounded control effort beside C3", md, [FIGURE], numbers)
