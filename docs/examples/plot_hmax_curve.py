"""
The largest tolerable delay against the plant's zero
====================================================

``h_max(z)`` is the largest delay for which the paper's construction yields a
stable, stabilizing controller. It is computed exactly, as the first root in
``h`` of a matrix-exponential determinant. Zeros between the two unstable
poles admit no stable stabilizing controller at all (parity interlacing).
"""

import matplotlib.pyplot as plt
import numpy as np

from synth.placement import hmax_at_zero, hmax_curve

z = np.linspace(0.1, 2.05, 40)
fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
for level in (0.95, 1.0):
    curve = hmax_curve(z, level=level, refine=False)
    ax.plot(z, curve.h_max, label=f"small-gain level {level:g}")
ax.set_xlabel("zero z (0 < z < p1)")
ax.set_ylabel("h_max (s)")
ax.set_title("h_max against the zero (the paper's Fig. 5)")
ax.grid(True, alpha=0.3)
ax.legend()

# %%
# The paper's printed values match the exact solver at level 0.95, not 1.
for zz, paper in ((1.281, 0.172), (1.35, 0.17275)):
    ours = hmax_at_zero(zz, level=0.95).h_max
    print(f"z = {zz}: paper {paper}, exact at level 0.95 {ours:.5f} s, at level 1 "
          f"{hmax_at_zero(zz, level=1.0).h_max:.5f} s")
