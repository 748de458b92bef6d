"""Delay margin: synth's exact method against python-control's phase-margin shortcut.

Random loops of order 4 to 40 that are stable without delay, built as
state-space products, cycling through three kinds: (a) open-loop stable: a
first-order lag, lead-lag pairs, lightly damped resonance/anti-resonance pairs
and fast poles between -100 and -1e4; (b) open-loop unstable: the paper's
acrobot plant with kappa C3 (kappa in [1, 1.4]) and extra lead-lag and fast
poles up to -1e4 (order 7 and up); (c) a lag with a lightly damped mode above
crossover whose peak rises over |L| = 1 (several crossovers). For each loop:

- synth: ``synth.analysis.delay_margin`` (Hamiltonian crossovers, exact);
- shortcut: ``control.stability_margins(L, returnall=True)`` and the smallest
  ``pm / wgc`` over the gain crossovers with positive phase margin (the common
  recipe); where python-control's polynomial method fails (high orders), its
  frequency-response (FRD) version on 20000 log-spaced frequencies;
- reference: synth's answer confirmed by the rightmost characteristic root of
  the delayed closed loop (spectral collocation) at 0.99 and 1.01 times it.

Run:  python benchmarks/bench_margin.py [--loops 60] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import warnings
from pathlib import Path

import control
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from independent import dde_rightmost_root  # noqa: E402

from synth.analysis import delay_margin  # noqa: E402
from synth.plants import DEFAULT_P1, DEFAULT_P2  # noqa: E402


def random_loop(rng: np.random.Generator, order: int) -> control.StateSpace:
    """A loop of exactly ``order`` states that is stable at zero delay (rejection sampling)."""
    while True:
        n_fast = rng.integers(1, max(2, order // 3) + 1)
        parts = [control.tf([1.0], [1.0, rng.uniform(0.2, 2.0)])]
        n = 1 + n_fast
        while n + 2 <= order - 0 and rng.random() < 0.35:
            wr = rng.uniform(0.5, 20)
            za, pa = rng.uniform(0.01, 0.2), rng.uniform(0.01, 0.2)
            wz = wr * rng.uniform(0.7, 1.4)
            parts.append(control.tf([1 / wz**2, 2 * za / wz, 1], [1 / wr**2, 2 * pa / wr, 1]))
            n += 2
        while n < order:
            p = rng.uniform(0.3, 30)
            parts.append(control.tf([1 / (p * rng.uniform(0.3, 3)), 1], [1 / p, 1]))
            n += 1
        for p in rng.uniform(100, 1e4, n_fast):
            parts.append(control.tf([1.0], [1 / p, 1]))
        sys_ = control.ss(parts[0])
        for part in parts[1:]:
            sys_ = control.series(sys_, control.ss(part))
        sys_ = rng.uniform(1.5, 30) * sys_
        Acl = sys_.A - sys_.B @ sys_.C / (1 + sys_.D[0, 0])
        if sys_.nstates == order and np.all(np.linalg.eigvals(Acl).real < 0):
            return sys_


def random_unstable_family_loop(rng: np.random.Generator, order: int) -> control.StateSpace:
    """The paper's unstable acrobot plant with kappa C3 and extra lead-lag/fast dynamics.

    Open-loop unstable (two right-half-plane poles), with a stabilizing
    crossover below the destabilizing one: the case the shortcut gets wrong.
    """
    z, p1, p2, eps = 1.281, DEFAULT_P1, DEFAULT_P2, 1e-3
    P = control.tf([1.0, 0.0, -z * z], np.polymul([1, 0, -p1 * p1], [1, 0, -p2 * p2]))
    while True:
        kappa = rng.uniform(1.0, 1.4)
        C3 = control.tf(kappa * 0.6258 * np.polymul([1, 14.6], np.polymul([1, p1], [1, p2])),
                        np.polymul([1, z], np.polymul([eps, 1], [eps, 1])))
        sys_ = control.series(control.ss(P), control.ss(C3))
        while sys_.nstates < order:
            if rng.random() < 0.5:
                p = rng.uniform(200, 1e4)
                part = control.tf([1.0], [1 / p, 1])
            else:
                p = rng.uniform(0.5, 50)
                part = control.tf([1 / (p * rng.uniform(0.9, 1.1)), 1], [1 / p, 1])
            sys_ = control.series(sys_, control.ss(part))
        Acl = sys_.A - sys_.B @ sys_.C / (1 + sys_.D[0, 0])
        if np.all(np.linalg.eigvals(Acl).real < 0):
            return sys_


def random_resonant_loop(rng: np.random.Generator, order: int) -> control.StateSpace:
    """A lag loop with a lightly damped mode above crossover whose peak rises over |L| = 1.

    The resonance adds a pair of gain crossovers where the phase lag exceeds 180 degrees, so
    python-control reports a negative phase margin there although the loop is stable; the
    destabilizing crossing at the resonance can come first.
    """
    while True:
        a = rng.uniform(0.5, 2.0)
        wr = rng.uniform(3, 30)
        g = rng.uniform(1.2, 4.0)
        # resonance peak |L(j wr)| ~ g a / (2 zeta wr) placed between 1.1 and 3
        zeta = g * a / (2 * wr * rng.uniform(1.1, 3.0))
        parts = [control.tf([1.0], [1.0, a]), control.tf([1.0], [1 / wr**2, 2 * zeta / wr, 1])]
        n = 3
        while n < order:
            p = rng.uniform(50, 1e4)
            parts.append(control.tf([1.0], [1 / p, 1]))
            n += 1
        sys_ = control.ss(parts[0])
        for part in parts[1:]:
            sys_ = control.series(sys_, control.ss(part))
        sys_ = g * a * sys_
        Acl = sys_.A - sys_.B @ sys_.C / (1 + sys_.D[0, 0])
        if sys_.nstates == order and np.all(np.linalg.eigvals(Acl).real < 0):
            return sys_


def shortcut_margin(L) -> tuple[float, str]:
    """Smallest ``pm / wgc`` from python-control; FRD fallback where its polynomial method fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            gm, pm, sm, wpc, wgc, wms = control.stability_margins(L, returnall=True)
            how = "tf"
        except Exception:  # noqa: BLE001 - high orders overflow its polynomial method
            w = np.logspace(-3, 5, 20000)
            gm, pm, sm, wpc, wgc, wms = control.stability_margins(control.frd(L, w), returnall=True)
            how = "frd"
    pm, wgc = np.atleast_1d(pm), np.atleast_1d(wgc)
    vals = [math.radians(p) / w for p, w in zip(pm, wgc) if w > 0 and p > 0]
    return (min(vals) if vals else math.inf), how


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loops", type=int, default=60)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    orders = np.linspace(4, 40, args.loops).round().astype(int)
    t_ours, t_short, wrong, confirmed, rows, fallbacks = [], [], 0, 0, [], 0
    for i, n in enumerate(orders):
        kind = i % 3
        if kind == 0:
            L = random_loop(rng, int(n))
        elif kind == 1:
            L = random_unstable_family_loop(rng, max(int(n), 7))
        else:
            L = random_resonant_loop(rng, int(n))
        t0 = time.perf_counter()
        ours = delay_margin(L).margin
        t_ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        try:
            short, how = shortcut_margin(L)
        except Exception:  # noqa: BLE001 - a failure of the baseline counts as wrong
            short, how = math.nan, "failed"
        fallbacks += how != "tf"
        t_short.append(time.perf_counter() - t0)
        if math.isfinite(ours):
            A, B, C = np.asarray(L.A), np.asarray(L.B), np.asarray(L.C)
            below = dde_rightmost_root(A, B, C, 0.99 * ours, N=14).real
            above = dde_rightmost_root(A, B, C, 1.01 * ours, N=14).real
            ok = below < 0 < above
        else:
            ok = True
        confirmed += ok
        bad = not (math.isfinite(short) and abs(short - ours) <= 1e-3 * max(ours, 1e-9)) and not (
            math.isinf(short) and math.isinf(ours))
        wrong += bad
        rows.append((int(n), ours, short, ok, bad))
        sys.stderr.write(f"\r[{i + 1}/{len(orders)}] order {n:2d}")
    sys.stderr.write("\n")
    print(f"{'order':>5} {'synth DM (s)':>14} {'shortcut (s)':>14} {'roots confirm':>14} {'shortcut wrong':>15}")
    for n, o, s, ok, bad in rows:
        print(f"{n:5d} {o:14.6g} {s:14.6g} {str(ok):>14} {str(bad):>15}")
    mo, ms = statistics.median(t_ours), statistics.median(t_short)
    print()
    print(f"loops: {len(rows)} (orders 4 to 40, seed {args.seed})")
    print(f"median time  synth exact: {mo * 1e3:.2f} ms   python-control shortcut: {ms * 1e3:.2f} ms   "
          f"ratio synth/shortcut: {mo / ms:.2f}")
    print(f"synth margin confirmed by characteristic roots at 0.99x / 1.01x: {confirmed}/{len(rows)}")
    print(f"shortcut wrong (relative error > 1e-3 or failed): {wrong}/{len(rows)} ({100 * wrong / len(rows):.0f} %)")
    print(f"python-control's polynomial method failed on {fallbacks}/{len(rows)} loops "
          "(its FRD version on 20000 frequencies was used there)")
    for kind, label in ((0, "open-loop stable"), (1, "open-loop unstable acrobot"), (2, "resonant, several crossovers")):
        sub = rows[kind::3]
        print(f"  {label:30s}: shortcut wrong {sum(r[4] for r in sub)}/{len(sub)}")


if __name__ == "__main__":
    main()
