"""Vector fitting: a stable rational function fitted to frequency-response samples.

Gustavsen and Semlyen's pole relocation (a Sanathanan-Koerner iteration in a
partial-fraction basis), real arithmetic, unstable poles reflected into the left
half plane at every iteration, so the fit is stable by construction.

References
----------
B. Gustavsen and A. Semlyen, "Rational approximation of frequency domain
responses by vector fitting", IEEE Trans. Power Delivery 14 (1999).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from ..core.display import Display
from ..errors import SynthError

__all__ = ["VectorFit", "vector_fit"]


def _vf_basis(s: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Real partial-fraction basis: a real pole gives 1/(s-a); a pair a, conj(a) gives
    1/(s-a) + 1/(s-a*) and j/(s-a) - j/(s-a*)."""
    cols = []
    i = 0
    while i < len(poles):
        a = poles[i]
        if a.imag == 0:
            cols.append(1.0 / (s - a.real))
            i += 1
        else:
            cols.append(1.0 / (s - a) + 1.0 / (s - np.conj(a)))
            cols.append(1j / (s - a) - 1j / (s - np.conj(a)))
            i += 2
    return np.stack(cols, axis=1) if cols else np.zeros((s.size, 0), complex)


def _vf_state(poles: np.ndarray):
    """Real ``(A, b)`` with ``c (sI - A)^{-1} b`` = the basis combination with coefficients ``c``."""
    n = len(poles)
    A = np.zeros((n, n))
    b = np.zeros(n)
    i = 0
    while i < n:
        a = poles[i]
        if a.imag == 0:
            A[i, i] = a.real
            b[i] = 1.0
            i += 1
        else:
            A[i:i + 2, i:i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b[i:i + 2] = [2.0, 0.0]
            i += 2
    return A, b


def _sort_poles(p: np.ndarray) -> np.ndarray:
    """Real poles first, then one of each conjugate pair (positive imaginary part) followed by its conjugate."""
    p = np.asarray(p, complex)
    scale = np.maximum(np.abs(p), 1e-300)
    real = np.sort(p[np.abs(p.imag) <= 1e-9 * scale].real).astype(complex)
    cplx = p[(np.abs(p.imag) > 1e-9 * scale) & (p.imag > 0)]
    out = list(real)
    for a in sorted(cplx, key=abs):
        out += [a, np.conj(a)]
    return np.array(out, complex)


def _stabilize(p: np.ndarray) -> np.ndarray:
    p = p.copy()
    p.real = -np.abs(p.real)
    p.real = np.where(p.real == 0, -1e-6 * np.maximum(np.abs(p), 1e-6), p.real)
    return p


def _initial_poles(order: int, band: tuple[float, float]) -> np.ndarray:
    lo, hi = band
    npairs = order // 2
    beta = np.logspace(math.log10(lo), math.log10(hi), max(npairs, 1))[:npairs]
    p = []
    if order % 2:
        p.append(-math.sqrt(lo * hi) + 0j)
    for b in beta:
        p += [complex(-0.01 * b, b), complex(-0.01 * b, -b)]
    return _sort_poles(np.array(p, complex))


@dataclass(frozen=True, kw_only=True)
class VectorFit(Display):
    """A rational fit ``d + sum r_i / (s - a_i)`` (real coefficients, stable poles).

    Attributes
    ----------
    poles : numpy.ndarray
        Poles ``a_i`` (real ones first, then conjugate pairs).
    coeffs : numpy.ndarray
        Real coefficients in the real partial-fraction basis.
    d : float
        Constant term.
    rms_error : float
        Weighted root-mean-square error on the samples.
    max_rel_error : float
        Largest relative error on the samples.
    iterations : int
        Pole-relocation steps taken.
    """

    _headline = ("rms_error", "max_rel_error", "iterations")

    poles: np.ndarray
    coeffs: np.ndarray
    d: float
    rms_error: float
    max_rel_error: float
    iterations: int

    def ss(self) -> control.StateSpace:
        """The fit as a state-space model (block-diagonal real form)."""
        A, b = _vf_state(self.poles)
        return control.ss(A, b.reshape(-1, 1), self.coeffs.reshape(1, -1), [[self.d]])

    def residues(self) -> np.ndarray:
        """Complex residue of each pole (``r = c1 + j c2`` for a pair, conjugate for its partner)."""
        r = np.zeros(len(self.poles), complex)
        i = 0
        while i < len(self.poles):
            if self.poles[i].imag == 0:
                r[i] = self.coeffs[i]
                i += 1
            else:
                r[i] = self.coeffs[i] + 1j * self.coeffs[i + 1]
                r[i + 1] = np.conj(r[i])
                i += 2
        return r

    def tf(self) -> control.TransferFunction:
        """``d + sum r_i / (s - a_i)`` as num/den, built from the residues (no state-space conversion)."""
        n = len(self.poles)
        if n == 0:
            return control.tf([self.d], [1.0])
        den = np.poly(self.poles)
        num = self.d * den
        for i, (a, r) in enumerate(zip(self.poles, self.residues())):
            num = np.polyadd(num, r * np.poly(np.delete(self.poles, i)))
        return control.tf(np.real(num), np.real(den))


def _vector_fit_once(s: np.ndarray, target: np.ndarray, order: int, *, weight: np.ndarray | None = None,
               band: tuple[float, float] | None = None, iterations: int = 30, proper: bool = True) -> VectorFit:
    """One vector-fitting run from starting poles spread over ``band``; see :func:`vector_fit`."""
    s = np.asarray(s, complex)
    f = np.asarray(target, complex)
    if order < 0:
        raise SynthError(f"the fit order must be >= 0, got {order}")
    wgt = 1.0 / np.maximum(np.abs(f), 1e-300) if weight is None else np.asarray(weight, float)
    if order == 0:
        d = float(np.sum(wgt ** 2 * f.real) / np.sum(wgt ** 2))
        rel = np.abs(d - f) / np.maximum(np.abs(f), 1e-300)
        return VectorFit(poles=np.zeros(0, complex), coeffs=np.zeros(0), d=d,
                         rms_error=float(np.sqrt(np.mean((np.abs(d - f) * wgt) ** 2))), max_rel_error=float(np.max(rel)),
                         iterations=0)
    band = band or (float(np.min(np.abs(s))), float(np.max(np.abs(s))))
    poles = _initial_poles(order, band)
    m = len(s)

    def solve(A):
        Ar = np.vstack([A.real, A.imag])
        # column scaling for conditioning
        nrm = np.linalg.norm(Ar, axis=0)
        nrm[nrm == 0] = 1.0
        x, *_ = np.linalg.lstsq(Ar / nrm, np.concatenate([rhs.real, rhs.imag]), rcond=None)
        return x / nrm

    it = 0
    for it in range(1, iterations + 1):
        Phi = _vf_basis(s, poles)
        cols = [Phi]
        if proper:
            cols.append(np.ones((m, 1)))
        # sigma f ~ model: Phi r + d - f Phi c = f
        Amat = np.hstack(cols + [-f[:, None] * Phi]) * wgt[:, None]
        rhs = f * wgt
        # relaxed normalization avoided for simplicity: sigma = 1 + sum c_i phi_i
        x = solve(Amat)
        c = x[-order:]
        Asig, bsig = _vf_state(poles)
        new = np.linalg.eigvals(Asig - np.outer(bsig, c))
        new = _sort_poles(_stabilize(new))
        if len(new) != order:  # a conjugate pair split numerically: rebuild
            new = _sort_poles(_stabilize(np.linalg.eigvals(Asig - np.outer(bsig, c))))
        change = np.max(np.abs(np.sort_complex(new) - np.sort_complex(poles)) / np.maximum(np.abs(poles), 1e-12))
        poles = new
        if change < 1e-10:
            break
    Phi = _vf_basis(s, poles)
    cols = [Phi] + ([np.ones((m, 1))] if proper else [])
    Amat = np.hstack(cols) * wgt[:, None]
    rhs = f * wgt
    x = solve(Amat)
    coeffs = x[:order]
    d = float(x[order]) if proper else 0.0
    fit = Phi @ coeffs + d
    rel = np.abs(fit - f) / np.maximum(np.abs(f), 1e-300)
    return VectorFit(poles=poles, coeffs=coeffs, d=d, rms_error=float(np.sqrt(np.mean((np.abs(fit - f) * wgt) ** 2))),
                     max_rel_error=float(np.max(rel)), iterations=it)


def vector_fit(s: np.ndarray, target: np.ndarray, order: int, *, weight: np.ndarray | None = None,
               band: tuple[float, float] | None = None, iterations: int = 30, proper: bool = True) -> VectorFit:
    """Fit a stable rational function of ``order`` to samples ``target`` at points ``s``.

    Vector fitting (Gustavsen and Semlyen 1999): Sanathanan-Koerner pole
    relocation in a partial-fraction basis, real arithmetic, unstable poles
    reflected at every step.  High orders on a smooth target can make the
    relocation degenerate; the fit is then restarted from starting poles
    spread over a wider band and the best one (smallest max relative error) is kept.

    Parameters
    ----------
    s : array of complex
        Sample points (``jw``).
    target : array of complex
        Values to fit.
    order : int
        Number of poles (>= 0).
    weight : array of float, optional
        Least-squares weights (default ``1/|target|``: relative error).
    band : (float, float), optional
        Where to seed the starting poles (default: the sample range).
    iterations : int
        Pole-relocation steps.
    proper : bool
        Include the constant term ``d`` (else strictly proper).
    """
    s = np.asarray(s, complex)
    band = band or (float(np.min(np.abs(s))), float(np.max(np.abs(s))))
    best = None
    for lo_f, hi_f in ((1.0, 1.0), (1.0, 10.0), (0.1, 100.0), (1.0, 0.3)):
        b = (band[0] * lo_f, max(band[1] * hi_f, band[0] * lo_f * 10))
        fit = _vector_fit_once(s, target, order, weight=weight, band=b, iterations=iterations, proper=proper)
        if best is None or fit.max_rel_error < best.max_rel_error:
            best = fit
        if order == 0 or best.max_rel_error < 1e-3:
            break
    return best


# --------------------------------------------------------------------------- Padé inside the formula
