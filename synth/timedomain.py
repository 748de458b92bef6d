"""Time-domain responses of loops with an exact feedback delay (method of steps).

A loop whose feedback carries a delay ``h`` is a delay differential equation

    x'(t) = f(t, x(t), v(t)),      v(t) = g(t - h, x(t - h))   (t >= h),
                                   v(t) = history(t - h)        (t <  h),

where ``g`` is the measured signal.  On ``[k h, (k + 1) h]`` the delayed value
``v`` only involves the solution on the previous interval, which is already
known, so the equation is an ordinary one there: the *method of steps*
(Bellen and Zennaro 2003, ch. 3).  Each interval is integrated with
:func:`scipy.integrate.solve_ivp` and its dense output (the solver's own
continuous extension) is kept as the history buffer of the next, so the delay
is exact, not a Padé approximation, and the interval ends are the breakpoints
where the derivative jumps (for a zero history, ``v`` itself jumps at ``t = h``).

:func:`method_of_steps` is the engine; :func:`step_response` and
:func:`disturbance_response` apply it to a linear loop ``L`` closed through the
delay with unity negative feedback, the convention of :mod:`synth.analysis`
(characteristic function ``1 + L(s) e^{-hs}``):

* step response: ``e(t) = r(t) - y(t - h)``, ``y = L e``, unit step ``r``: the
  response ``L / (1 + L e^{-hs})`` (it settles to ``L(0) / (1 + L(0))``);
* disturbance response: a unit step ``d`` added to the loop output,
  ``y_d = d + L e``, ``e = -y_d(t - h)``: the response of ``S_h = 1 / (1 + L e^{-hs})``
  (it settles to ``1 / (1 + L(0))``).

References
----------
A. Bellen and M. Zennaro, *Numerical Methods for Delay Differential
Equations*, Oxford University Press, 2003.
"""

from __future__ import annotations

import bisect
import math
import warnings
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.integrate as sint
from scipy.linalg import LinAlgWarning, get_lapack_funcs
from scipy.sparse import issparse

from .core.display import Display
from .errors import InvalidSystemError, SolverError
from .lti import SystemLike, as_rational

__all__ = [
    "DelayedTrajectory",
    "method_of_steps",
    "dense_evaluator",
    "LapackRadau",
    "LoopResponse",
    "loop_response",
    "step_response",
    "disturbance_response",
]


@dataclass(frozen=True, kw_only=True, eq=False)
class DelayedTrajectory(Display):
    """The solution of a delayed equation, continuous in time.

    Attributes
    ----------
    delay : float
        The delay ``h`` (s).
    t_end : float
        Time at which the integration stopped (the requested duration, or the
        time of the stop event).
    stopped : bool
        True when the stop condition ended the integration before the duration.
    starts : numpy.ndarray
        Start time of each method-of-steps interval.
    pieces : tuple
        The solver's dense output on each interval.
    signal, history : callable
        The measured signal ``g(t, x)`` and its history before ``t = 0``.
    """

    _headline = (("delay", "s"), ("t_end", "s"), "stopped")

    delay: float
    t_end: float
    stopped: bool
    starts: np.ndarray
    pieces: tuple
    signal: Callable[[float, np.ndarray], float] = field(repr=False)
    history: Callable[[float], float] = field(repr=False)

    def state(self, t: Sequence[float] | np.ndarray) -> np.ndarray:
        """The state at the times ``t`` (each in ``[0, t_end]``), one column per time.

        Parameters
        ----------
        t : float or array_like of float
            Times (s) in ``[0, t_end]``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        out = np.empty((self.pieces[0](self.starts[0]).shape[0], t.size))
        for k in np.unique(idx):
            sel = idx == k
            out[:, sel] = self.pieces[k](t[sel])
        return out

    def measured(self, t: Sequence[float] | np.ndarray) -> np.ndarray:
        """The measured signal ``g(t, x(t))`` (``history(t)`` for ``t < 0``).

        Parameters
        ----------
        t : float or array_like of float
            Times (s) up to ``t_end``; times before 0 are taken from the history.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty(t.size)
        past = t < 0
        for i in np.flatnonzero(past):
            out[i] = self.history(float(t[i]))
        if np.any(~past):
            xs = self.state(t[~past])
            out[~past] = [self.signal(float(ti), xs[:, j]) for j, ti in enumerate(t[~past])]
        return out

    def delayed(self, t: Sequence[float] | np.ndarray) -> np.ndarray:
        """The delayed signal ``v(t) = g(t - h, x(t - h))`` that the loop feeds back.

        Parameters
        ----------
        t : float or array_like of float
            Times (s) up to ``t_end``; ``t - h`` before 0 reads the history.
        """
        return self.measured(np.asarray(t, dtype=float) - self.delay)


class LapackRadau(sint.Radau):
    """:class:`scipy.integrate.Radau` with its dense LU factorizations and solves run on LAPACK directly.

    Radau factors and solves small dense systems at every Newton iteration;
    :func:`scipy.linalg.lu_factor` and :func:`scipy.linalg.lu_solve` spend
    most of that time on argument handling.  This calls the LAPACK routines
    they call (``getrf``, ``getrs``, chosen for the arrays' types as they
    choose them) with the same arguments and the same checks (finite input,
    a singular factor warned about), so the solution is the same bit for bit.
    A sparse Jacobian keeps scipy's own sparse factorization.

    Parameters
    ----------
    *args
        Positional arguments of :class:`scipy.integrate.Radau` (``fun, t0, y0, t_bound``).
    **kwargs
        Keyword arguments of :class:`scipy.integrate.Radau` (``rtol``, ``atol``, ``jac``...).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if issparse(self.J):
            return
        routines: dict = {}

        def lapack(name: str, *arrays):
            key = (name,) + tuple(a.dtype.char for a in arrays)
            if key not in routines:
                routines[key] = get_lapack_funcs((name,), arrays)[0]
            return routines[key]

        def finite(a: np.ndarray) -> np.ndarray:
            if not np.isfinite(a).all():
                raise ValueError("array must not contain infs or NaNs")
            return a

        def lu(A):
            self.nlu += 1
            A = finite(np.asarray(A))
            lu_, piv, info = lapack("getrf", A)(A, overwrite_a=True)
            if info < 0:
                raise ValueError(f"illegal value in {-info}th argument of internal getrf (lu_factor)")
            if info > 0:
                warnings.warn(f"Diagonal number {info} is exactly zero. Singular matrix.", LinAlgWarning,
                              stacklevel=2)
            return lu_, piv

        def solve_lu(LU, b):
            lu_, piv = LU
            b = finite(np.asarray(b))
            x, info = lapack("getrs", lu_, b)(lu_, piv, b, trans=0, overwrite_b=True)
            if info != 0:
                raise ValueError(f"illegal value in {-info}th argument of internal gesv|posv")
            return x

        self.lu, self.solve_lu = lu, solve_lu


def dense_evaluator(sol) -> Callable[[float], np.ndarray]:
    """A fast scalar evaluator of a :func:`scipy.integrate.solve_ivp` dense output, equal to ``sol(t)`` bit for bit.

    The method of steps evaluates the previous interval's dense output once per
    right-hand-side call (hundreds of thousands of times for a stiff loop), and
    ``OdeSolution.__call__`` spends most of its time in argument handling.  For
    the collocation polynomial of ``"Radau"`` this evaluates the same
    polynomial with the same floating-point operations (the segment found as
    :func:`numpy.searchsorted` finds it, the powers of the normalized time as
    the running product, the same :func:`numpy.dot`); any other dense output is
    evaluated by ``sol`` itself.

    Parameters
    ----------
    sol : scipy.integrate.OdeSolution
        The dense output of one ``solve_ivp`` run (ascending time).

    Returns
    -------
    callable
        ``evaluate(t)`` for a float ``t``: the state at ``t``, as ``sol(t)``.
    """
    pieces = list(getattr(sol, "interpolants", ()))
    ts = [float(t) for t in np.asarray(getattr(sol, "ts", ()))]
    radau = (bool(pieces) and getattr(sol, "ascending", False) and len(ts) == len(pieces) + 1
             and all(type(q).__name__ == "RadauDenseOutput" and all(hasattr(q, a) for a in ("Q", "t_old", "h", "y_old", "order"))
                     for q in pieces))
    if not radau:
        return sol
    n = len(pieces)
    coef = [(q.t_old, q.h, q.order + 1, q.Q, q.y_old) for q in pieces]

    def evaluate(t: float) -> np.ndarray:
        # OdeSolution._call_single: searchsorted(ts, t, side="left"), clipped to a segment
        t_old, h, k, Q, y_old = coef[min(max(bisect.bisect_left(ts, t) - 1, 0), n - 1)]
        # RadauDenseOutput._call_impl for a scalar: the powers x, x^2, ... formed as np.cumprod
        # forms them (each the previous times x), then the same np.dot
        x = (t - t_old) / h
        p = [x]
        for _ in range(k - 1):
            p.append(p[-1] * x)
        y = np.dot(Q, np.array(p))
        y += y_old
        return y

    return evaluate


def method_of_steps(
    rhs: Callable[[float, np.ndarray, float], np.ndarray],
    signal: Callable[[float, np.ndarray], float],
    x0: Sequence[float] | np.ndarray,
    delay: float,
    duration: float,
    *,
    history: Callable[[float], float] | None = None,
    stop: Callable[[float, np.ndarray], float] | None = None,
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol: float = 1e-11,
    max_step: float = math.inf,
    jac: np.ndarray | None = None,
    rhs_jacobian: Callable[[float, np.ndarray, float], np.ndarray] | None = None,
) -> DelayedTrajectory:
    """Integrate ``x' = rhs(t, x, v)`` with ``v(t) = signal(t - h, x(t - h))`` exactly.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x, v)``: the derivative given the state and the delayed value.
    signal : callable
        ``signal(t, x)``: the scalar measured signal that is fed back (delayed).
    x0 : array_like
        State at ``t = 0``.
    delay : float
        The delay ``h >= 0`` (s); with ``h = 0`` the feedback is instantaneous.
    duration : float
        End time (s).
    history : callable, optional
        ``history(t)`` for ``t < 0``: the measured signal before the start
        (default: zero, nothing was measured before ``t = 0``).
    stop : callable, optional
        ``stop(t, x)``: the integration ends where it crosses zero (a terminal event).
    method : str
        A :func:`scipy.integrate.solve_ivp` method with dense output
        (``"LSODA"`` by default: it switches to a stiff method where needed);
        ``"Radau"`` runs as :class:`LapackRadau` (the same numbers, less overhead).
    rtol, atol : float
        Solver tolerances.
    max_step : float
        Largest solver step (s).
    jac : numpy.ndarray, optional
        A constant Jacobian ``d rhs / d x`` for the implicit methods (a linear loop's ``A``).
    rhs_jacobian : callable, optional
        ``rhs_jacobian(t, x, v)``: ``d rhs / d x`` at the delayed value ``v`` (for
        ``h > 0``, where ``v`` does not depend on ``x(t)``), passed to the implicit
        methods in place of finite differences; ignored for ``h = 0``.

    Returns
    -------
    DelayedTrajectory

    Raises
    ------
    InvalidSystemError
        For a negative or non-finite delay or duration, or an ``rhs_jacobian`` that is not callable.
    SolverError
        When the solver fails on an interval.
    """
    h = float(delay)
    T = float(duration)
    if not (math.isfinite(h) and h >= 0):
        raise InvalidSystemError(f"delay must be a finite number >= 0, got {delay!r}")
    if not (math.isfinite(T) and T > 0):
        raise InvalidSystemError(f"duration must be a positive finite number, got {duration!r}")
    if rhs_jacobian is not None and not callable(rhs_jacobian):
        raise InvalidSystemError(f"rhs_jacobian must be a callable (t, x, v) -> matrix, got {rhs_jacobian!r}")
    past = history if history is not None else (lambda t: 0.0)
    x = np.asarray(x0, dtype=float).copy()
    events = None
    if stop is not None:
        def event(t, y):
            return stop(t, y)

        event.terminal = True
        events = [event]
    starts: list[float] = []
    pieces: list = []
    if h == 0.0:
        bounds = [(0.0, T)]
    else:
        n = max(1, int(math.ceil(T / h - 1e-12)))
        bounds = [(k * h, min((k + 1) * h, T)) for k in range(n)]
    previous = None
    first_step = None  # carried over from interval to interval: no step-size ramp-up at each restart
    stopped = False
    t_end = T
    for t0, t1 in bounds:
        if h == 0.0:
            def f(t, y):
                return rhs(t, y, signal(t, y))
        else:
            if previous is None:
                def v_at(t):
                    return past(t - h)
            else:
                history_state = dense_evaluator(previous)

                def v_at(t, sol=history_state):
                    s = t - h
                    return signal(s, sol(s))

            def f(t, y, v_at=v_at):
                return rhs(t, y, v_at(t))
        jac_kw = {} if jac is None else {"jac": jac}
        if rhs_jacobian is not None and h > 0.0 and method in ("Radau", "BDF", "LSODA"):
            def jac_f(t, y, v_at=v_at):
                return rhs_jacobian(t, y, v_at(t))

            jac_kw = {"jac": jac_f}
        res = sint.solve_ivp(f, (t0, t1), x, method=LapackRadau if method == "Radau" else method, rtol=rtol, atol=atol, dense_output=True,
                             events=events, max_step=max_step, **jac_kw,
                             first_step=None if first_step is None else min(first_step, t1 - t0))
        if res.status < 0:
            raise SolverError(f"the integration failed on [{t0:.6g}, {t1:.6g}] s: {res.message}")
        starts.append(t0)
        pieces.append(res.sol)
        x = res.y[:, -1]
        if res.status == 1:
            stopped = True
            t_end = float(res.t[-1])
            break
        previous = res.sol
        if len(res.t) > 2:
            first_step = float(res.t[-2] - res.t[-3])  # the last step may be shortened to hit t1
    return DelayedTrajectory(delay=h, t_end=t_end, stopped=stopped, starts=np.asarray(starts),
                             pieces=tuple(pieces), signal=signal, history=past)


@dataclass(frozen=True, kw_only=True)
class LoopResponse(Display):
    """A time response of a linear loop closed through an exact delay.

    Attributes
    ----------
    kind : str
        ``"step"`` (reference step), ``"disturbance"`` (output disturbance
        step) or ``"initial"`` (free response from an initial state).
    delay : float
        Loop delay ``h`` (s).
    t : numpy.ndarray
        Sample times (s).
    output : numpy.ndarray
        The loop output: ``y`` for a step or initial response, ``d + y`` for a
        disturbance response.
    error : numpy.ndarray
        The loop error ``e`` (the input of ``L``).
    final_value : float
        The value the output settles to if the delayed loop is stable
        (``L(0)/(1 + L(0))`` for a step, ``1/(1 + L(0))`` for a disturbance, 0
        for an initial response).
    """

    _headline = ("kind", ("delay", "s"), "final_value", "peak")

    kind: str
    delay: float
    t: np.ndarray
    output: np.ndarray
    error: np.ndarray
    final_value: float

    @property
    def peak(self) -> float:
        """Largest ``|output|`` over the window."""
        return float(np.max(np.abs(self.output)))

    def to_dict(self) -> dict:
        return {"kind": self.kind, "delay": self.delay, "final_value": self.final_value, "peak": self.peak,
                "t": self.t, "output": self.output, "error": self.error}

    def plot(self, ax=None, label: str | None = None):
        """Plot the output against time.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw into this axis (default: a new figure).
        label : str, optional
            Legend label of the curve.

        Returns
        -------
        matplotlib.figure.Figure
        """
        if ax is None:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(6.0, 3.5), layout="constrained")
            ax = fig.add_subplot()
        else:
            fig = ax.figure
        ax.plot(self.t, self.output, lw=1.2, label=label or f"h = {self.delay:g} s")
        if math.isfinite(self.final_value):
            ax.axhline(self.final_value, color="0.6", lw=0.8, ls="--")
        names = {"step": "step response", "disturbance": "output disturbance response", "initial": "free response"}
        ax.set_xlabel("t (s)")
        ax.set_ylabel("output")
        ax.set_title(names.get(self.kind, self.kind))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        return fig


def _strictly_proper_realization(L: SystemLike):
    r = as_rational(L, "loop")
    if r.relative_degree < 1:
        raise InvalidSystemError(
            "time responses need a strictly proper loop L (a biproper L makes the delayed loop neutral)"
        )
    ss = r.to_ss()
    A = np.asarray(ss.A, dtype=float)
    B = np.asarray(ss.B, dtype=float)[:, 0]
    C = np.asarray(ss.C, dtype=float)[0, :]
    dc = float(r.num[-1] / r.den[-1]) if r.den[-1] != 0 else math.inf
    return A, B, C, dc


def loop_response(
    L: SystemLike,
    delay: float = 0.0,
    duration: float | None = None,
    *,
    kind: str = "step",
    x0: Sequence[float] | None = None,
    samples: int = 1001,
    rtol: float = 1e-9,
    atol: float = 1e-12,
) -> LoopResponse:
    """Response of the loop ``L`` closed through the delay (see the module docstring).

    Parameters
    ----------
    L : SystemLike
        Open loop ``P C``, strictly proper.
    delay : float
        Feedback delay ``h >= 0`` (s).
    duration : float, optional
        Length of the window (s); default ``20 / w``, ``w`` the largest
        magnitude of a pole or zero of ``L`` (at least 1), plus ``10 h``.
    kind : {"step", "disturbance", "initial"}
        Reference step, output-disturbance step, or free response from ``x0``.
    x0 : sequence of float, optional
        Initial state of ``L``'s realization (``L.to_ss()`` for a state-space
        ``L``, python-control's realization of the coefficients otherwise);
        zero by default.  The history of the output before ``t = 0`` is zero.
    samples : int
        Number of equally spaced output samples.
    rtol, atol : float
        Solver tolerances.

    Returns
    -------
    LoopResponse

    Raises
    ------
    InvalidSystemError
        For a biproper loop, a bad delay, duration, kind or initial state.
    """
    if kind not in ("step", "disturbance", "initial"):
        raise InvalidSystemError(f"kind must be 'step', 'disturbance' or 'initial', got {kind!r}")
    A, B, C, dc = _strictly_proper_realization(L)
    n = A.shape[0]
    if x0 is None:
        x0 = np.zeros(n)
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise InvalidSystemError(f"x0 must hold {n} finite numbers (the loop's states), got {x0.shape[0]}")
    if duration is None:
        r = as_rational(L, "loop")
        mags = np.abs(np.concatenate([r.poles(), r.zeros()]))
        mags = mags[mags > 0]
        w = max(1.0, float(np.min(mags))) if mags.size else 1.0
        duration = 20.0 / w + 10.0 * float(delay)
    ref = 1.0 if kind == "step" else 0.0
    dist = 1.0 if kind == "disturbance" else 0.0

    def signal(t, x):  # the measured output, fed back through the delay
        return dist + C @ x

    def rhs(t, x, v):
        return A @ x + B * (ref - v)

    traj = method_of_steps(rhs, signal, x0, delay, duration, rtol=rtol, atol=atol)
    t = np.linspace(0.0, traj.t_end, int(samples))
    output = traj.measured(t)
    error = ref - traj.delayed(t)
    if kind == "step":
        final = dc / (1.0 + dc) if math.isfinite(dc) else 1.0
    elif kind == "disturbance":
        final = 1.0 / (1.0 + dc) if math.isfinite(dc) else 0.0
    else:
        final = 0.0
    return LoopResponse(kind=kind, delay=float(delay), t=t, output=output, error=error, final_value=float(final))


def step_response(L: SystemLike, delay: float = 0.0, duration: float | None = None, *,
                  samples: int = 1001) -> LoopResponse:
    """Reference step response ``L / (1 + L e^{-hs})`` of the delayed loop (exact delay).

    Parameters
    ----------
    L : SystemLike
        Open loop ``P C``, strictly proper.
    delay : float
        Feedback delay ``h >= 0`` (s), in the measurement: ``e = r - y(t - h)``.
    duration : float, optional
        Window length (s); see :func:`loop_response`.
    samples : int
        Number of output samples.

    Returns
    -------
    LoopResponse
    """
    return loop_response(L, delay, duration, kind="step", samples=samples)


def disturbance_response(L: SystemLike, delay: float = 0.0, duration: float | None = None, *,
                         samples: int = 1001) -> LoopResponse:
    """Response ``1 / (1 + L e^{-hs})`` to a unit step added to the loop output (exact delay).

    Parameters
    ----------
    L : SystemLike
        Open loop ``P C``, strictly proper.
    delay : float
        Feedback delay ``h >= 0`` (s).
    duration : float, optional
        Window length (s); see :func:`loop_response`.
    samples : int
        Number of output samples.

    Returns
    -------
    LoopResponse
    """
    return loop_response(L, delay, duration, kind="disturbance", samples=samples)
