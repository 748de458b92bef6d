"""
Delay margin, stability intervals and Nyquist plot of the paper's C3 loop
=========================================================================

The paper's third-order controller ``C3`` (eq. 14) on the plant with the zero
``z = 1.281``: synth computes its delay margin exactly (the roots of the delay
equation cross the imaginary axis only at gain crossovers), every delay
interval of stability, the peak sensitivity and the Nyquist plot at a delay.
"""

import control
import numpy as np

from synth.analysis import delay_margin, peak_sensitivity, stability_intervals
from synth.lti import series
from synth.plants import paper_plant, parity_interlacing
from synth.plots import bode_plot, nyquist_plot, nyquist_response

P = paper_plant(z=1.281)  # ko (s^2 - z^2) / ((s^2 - p1^2)(s^2 - p2^2))
print(parity_interlacing(P).reason)

eps = 1e-3
C3 = control.tf(0.6258 * np.polymul([1, 14.6], np.polymul([1, 2.24], [1, 6.101])),
                np.polymul([1, 1.281], np.polymul([eps, 1], [eps, 1])))
L = series(P, C3)

# %%
# The delay margin and the crossovers that decide it.
dm = delay_margin(L)
print(f"delay margin {dm.margin:.4f} s (the paper: 0.16 s)")

# %%
# Every delay interval of closed-loop stability up to 1 s: one interval that
# starts at zero delay, so the margin above is the whole story for this loop.
for iv in stability_intervals(L, 1.0).intervals:
    print(f"stable for delays in [{iv.lower:.4f}, {iv.upper:.4f})")

# %%
# The peak sensitivity without and with a delay: C3 buys its margin with a
# very fragile loop (the smallest peak any controller reaches is 5.62).
print(f"||S||_inf = {peak_sensitivity(L).peak:.1f} without delay, "
      f"{peak_sensitivity(L, delay=0.1).peak:.1f} at h = 0.1 s")

# %%
# The Nyquist curve at h = 0.1575 s encircles -1 twice counter-clockwise,
# once for each unstable pole of the loop: the closed loop is stable (Fig. 6).
# ``nyquist_response`` counts exactly; ``nyquist_plot`` draws through pyplot
# (pass ``ax=`` to draw on axes of your own).
response = nyquist_response(L, delay=0.1575)
print(response)  # count, delay, open-loop and closed-loop right-half-plane poles
nyquist_plot(L, delay=0.1575, zoom=2.5)

# %%
# The Bode plot of the controller and of the delayed loop (python-control's
# keywords: ``omega=``, ``label=``, ``dB=``, ``deg=``); the delay only adds
# ``-w h`` to the phase.
bode_plot(C3, L, delay=[0.0, 0.1575], omega=np.logspace(-2, 2, 800),
          label=["C3", "P C3 e^{-0.1575 s}"], dB=True)
