"""Report section: certified limits, and how close designs of orders 3 to 6 come to them.

The ceilings are computed here (a fraction of a second each).  The designs per
order are long (minutes each), so the section reads them from the JSON that
``benchmarks/bench_orders.py`` writes (``benchmarks/results/orders.json``, shipped
with the repository) and re-verifies every controller exactly before quoting it.
"""

from __future__ import annotations

import json
from pathlib import Path

import control

from ..design import design_ceiling, verify_controller
from ..limits import sensitivity_floor
from ..plants import paper_plant
from .base import ReportContext, SectionResult, md_table

#: (z, bound) of the table; z = 1.7321 has ||S|| floor 14.02 > 13, hence its bound of 20
CASES = (("z1.281", 1.281, None), ("z1.281-M13", 1.281, 13.0), ("z1.7321", 1.7321, None),
         ("z1.7321-M20", 1.7321, 20.0))
ORDERS_JSON = Path("benchmarks") / "results" / "orders.json"


def orders_json() -> Path | None:
    """Path of ``benchmarks/results/orders.json`` (the current folder first, then the checkout), or ``None``."""
    for base in (Path.cwd(), Path(__file__).resolve().parents[2]):
        p = base / ORDERS_JSON
        if p.exists():
            return p
    return None


def build(ctx: ReportContext) -> SectionResult:
    """Compute and write the report section: ceilings and margin / ceiling per controller order.

    Parameters
    ----------
    ctx : ReportContext
        Output folder and progress callback.

    Returns
    -------
    SectionResult
        The section's Markdown and machine-readable numbers.
    """
    ctx.progress("limits: ceilings and the order table")
    lim_rows, numbers = [], {"ceilings": [], "orders": []}
    for key, z, M in CASES:
        P = paper_plant(z)
        c = design_ceiling(P, M)
        fl = sensitivity_floor(P).floor
        lim_rows.append([z, "-" if M is None else M, fl, c.ceiling, c.binding])
        numbers["ceilings"].append({"case": key, "z": z, "bound": M, "sensitivity_floor": fl,
                                    "ceiling": c.ceiling, "binding": c.binding})
    path = orders_json()
    rows, runs = {}, {}
    if path is not None:
        stored = json.loads(path.read_text())
        rows, runs = stored.get("rows", {}), stored.get("cases", {})
    orders = sorted({r["order"] for r in rows.values()})
    table_rows = []
    for key, z, M in CASES:
        cells = [z, "-" if M is None else M]
        for n in orders:
            r = rows.get(f"{key}/o{n}")
            if r is None or r.get("controller") is None:
                cells.append(None)
                continue
            P = paper_plant(z)
            C = control.tf(r["controller"]["num"], r["controller"]["den"])
            v = verify_controller(P, C, M)  # re-verified here: the JSON is not trusted
            ceil = design_ceiling(P, M).ceiling
            ok = v.verified
            cells.append(f"{v.delay_margin:.4f} ({v.delay_margin / ceil:.3f})" if ok else "not verified")
            numbers["orders"].append({"case": key, "z": z, "bound": M, "order": n, "verified": ok,
                                      "delay_margin": v.delay_margin, "peak_sensitivity": v.peak_sensitivity,
                                      "ceiling": ceil, "ratio": v.delay_margin / ceil})
        table_rows.append(cells)
    lim_table = md_table(["z", "bound on ‖S‖∞", "‖S‖∞ floor", "delay-margin ceiling (s)", "binding test"], lim_rows,
                         caption="Certified limits of every LTI controller (stable or not), `synth limits`.")
    if orders:
        ord_table = md_table(["z", "bound on ‖S‖∞"] + [f"order {n}" for n in orders], table_rows,
                             caption="Best verified delay margin (s) of a stable controller per order, "
                                     "with margin / ceiling in parentheses.")
        src = (f"The designs come from `python benchmarks/bench_orders.py` (order continuation: each order "
               f"seeded by the best verified lower order times a cancelling pole/zero pair; JSON "
               f"`{ORDERS_JSON.as_posix()}`, minutes per design, so not rerun here: the table is quoted "
               "from that file, and every controller is re-verified exactly above).")
        run_lines = [f"- `{r.get('command', 'python benchmarks/bench_orders.py')}`: {key}, orders "
                     f"{', '.join(map(str, r.get('orders', [])))}, {r.get('wall_time', float('nan')):.0f} s wall, "
                     f"{r.get('cpu_time', float('nan')):.0f} s CPU (load average "
                     f"{(r.get('load_avg') or [float('nan')])[0]:.1f}; times depend on the load)"
                     for key, r in runs.items()]
        if run_lines:
            src += "\n\nRuns:\n\n" + "\n".join(run_lines)
        numbers["runs"] = runs
    else:
        ord_table = "(no `benchmarks/results/orders.json`: run `python benchmarks/bench_orders.py`)"
        src = ""
    md = f"""
No finite-dimensional LTI controller, stable or not, keeps the loop stable for every delay
below the ceiling (a Pick test of a positive-real function built from the complementary
sensitivity, tightened by the fact that `|L(jw)| < 1` beyond `2 pi / h`; with a bound on
`||S||_inf`, combined with the Nevanlinna-Pick interpolation of `S`). The ratio
`margin / ceiling` says how much of what is possible a design reaches.

{lim_table}

At `z = 1.7321` no controller meets `||S||_inf <= 13` (floor 14.02): its bounded row uses
`||S||_inf <= 20`.

{ord_table}

{src}
"""
    return SectionResult("limits", "Certified limits and the gap per controller order", md, [], numbers)
