"""The paper's plant and controllers (section 4), written out independently of problems/."""

import control
import numpy as np

Z, P1, P2, EPS = 1.281, 2.24, 6.101, 1e-3


def plant(z=Z, p1=P1, p2=P2, ko=1.0):
    return control.tf(ko * np.array([1.0, 0.0, -z * z]), np.polymul([1, 0, -p1 * p1], [1, 0, -p2 * p2]))


def c3(kappa=1.0):
    num = kappa * 0.6258 * np.polymul([1, 14.6], np.polymul([1, P1], [1, P2]))
    den = np.polymul([1, Z], np.polymul([EPS, 1], [EPS, 1]))
    return control.tf(num, den)


def co1():
    num = -0.81728 * np.polymul([1, -10.73], np.polymul([1, P1], [1, P2]))
    den = np.polymul([1, Z], [1e-6 / 2.378**2, 1e-3 / 2.805, 1])
    return control.tf(num, den)
