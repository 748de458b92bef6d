"""Spong's nonlinear acrobot under a linear controller through an exact feedback delay.

Model
-----
Angles from the upright equilibrium (``theta1`` of link 1 from the vertical,
``theta2`` of link 2 relative to link 1), elbow torque ``tau`` (Spong 1995)::

    D(theta) theta'' + c(theta, theta') = G(theta) + [0, 1]^T tau,

    d11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos theta2) + I1 + I2
    d12 = m2 (lc2^2 + l1 lc2 cos theta2) + I2,        d22 = m2 lc2^2 + I2
    c   = [eta theta2'^2 + 2 eta theta1' theta2', -eta theta1'^2],  eta = -m2 l1 lc2 sin theta2
    G   = [(m1 lc1 + m2 l1) g sin theta1 + m2 lc2 g sin(theta1 + theta2),
           m2 lc2 g sin(theta1 + theta2)]

(``G = -dV/dtheta`` for the potential ``V = (m1 lc1 + m2 l1) g cos theta1 + m2
lc2 g cos(theta1 + theta2)``).  Its linearization at the top is
:func:`synth.plants.acrobot`.

Loop
----
The sensor at ``lr`` along link 2 measures ``y = (l1 + lr) theta1 + lr theta2``
(``output="linear"``, the output of :func:`synth.plants.acrobot`) or the exact
horizontal position ``l1 sin theta1 + lr sin(theta1 + theta2)``
(``output="horizontal"``), plus optional sensor noise.  The measurement reaches
the controller ``h`` seconds later; the controller ``C`` (a balanced state-space
realization of ``num/den``) closes the loop with unity negative feedback as in
:mod:`synth.analysis` (characteristic function ``1 + P C e^{-hs}``)::

    xc' = Ac xc + Bc y_m(t - h),     tau = sat(-(Cc xc + Dc y_m(t - h)))

The delay is simulated exactly by the method of steps
(:func:`synth.timedomain.method_of_steps`), not by a Padé model.  Before
``t = 0`` nothing has been measured (zero history) unless ``history="constant"``
(the sensor read ``y(0)`` all along); the controller starts at rest.

Verdict
-------
*fell* when ``max(|theta1|, |theta2|)`` exceeds ``fall_angle`` (the
integration stops there) or when, over the final ``settle_window`` seconds, it
is still above ``settle_tolerance``; *balanced* otherwise.

References
----------
M. W. Spong, "The swing up control problem for the Acrobot", IEEE Control
Systems Magazine, 15(1), 1995.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
from scipy.interpolate import CubicSpline

from .analysis import delay_margin
from .core.serialize import controller_dict
from .core.status import SimulationStatus
from .core.display import Display
from .errors import InvalidSystemError
from .lti import SystemLike, as_rational, coeffs_to_lists, series
from .plants import AcrobotParams, acrobot
from .timedomain import method_of_steps

__all__ = [
    "acrobot_acceleration",
    "balanced_controller",
    "SimulationResult",
    "simulate",
    "DelaySweepResult",
    "sweep_delay",
    "plot_simulation",
    "plot_delay_sweep",
]


def acrobot_acceleration(q: Sequence[float], qd: Sequence[float], tau: float,
                         params: AcrobotParams = AcrobotParams()) -> np.ndarray:
    """Angular accelerations of Spong's acrobot (angles from the upright position).

    Parameters
    ----------
    q : sequence of 2 floats
        ``(theta1, theta2)`` (rad).
    qd : sequence of 2 floats
        Angular velocities (rad/s).
    tau : float
        Elbow torque (N m).
    params : AcrobotParams
        Physical parameters.

    Returns
    -------
    numpy.ndarray
        ``(theta1'', theta2'')``.
    """
    return np.array(_acceleration(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]), float(tau), params))


def _acceleration(q1: float, q2: float, qd1: float, qd2: float, tau: float, p: AcrobotParams) -> tuple[float, float]:
    # on Python floats: the same IEEE operations as on numpy scalars, several times faster (this runs
    # at every right-hand-side evaluation of a simulation)
    d11, d12, d22, _, r1, r2, det = _dynamics_terms(q1, q2, qd1, qd2, tau, p)
    return (d22 * r1 - d12 * r2) / det, (d11 * r2 - d12 * r1) / det


def _dynamics_terms(q1: float, q2: float, qd1: float, qd2: float, tau: float, p: AcrobotParams) -> tuple:
    """``(d11, d12, d22, eta, r1, r2, det)``: the inertia matrix ``D(q2)``, the Coriolis factor, the right-hand side."""
    c2, s2 = math.cos(q2), math.sin(q2)
    d11 = p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * c2) + p.I1 + p.I2
    d12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2 * c2) + p.I2
    d22 = p.m2 * p.lc2**2 + p.I2
    eta = -p.m2 * p.l1 * p.lc2 * s2
    s12 = math.sin(q1 + q2)
    r1 = (p.m1 * p.lc1 + p.m2 * p.l1) * p.g * math.sin(q1) + p.m2 * p.lc2 * p.g * s12 \
        - (eta * qd2 ** 2 + 2 * eta * qd1 * qd2)
    r2 = p.m2 * p.lc2 * p.g * s12 + tau + eta * qd1 ** 2
    det = d11 * d22 - d12 * d12
    return d11, d12, d22, eta, r1, r2, det


JACOBIAN = True  # closed-form Jacobian for the implicit solver (False: finite differences)


def _acceleration_jacobian(q1: float, q2: float, qd1: float, qd2: float, tau: float, p: AcrobotParams
                           ) -> tuple[list[float], list[float]]:
    """Partial derivatives of :func:`_acceleration` by ``(q1, q2, qd1, qd2, tau)``, in closed form.

    ``(a, b) = D(q2)^{-1} (r1, r2)``: the derivative of ``N / det`` is
    ``(N' - (N / det) det') / det`` for the numerators ``N`` of both.
    """
    d11, d12, d22, eta, r1, r2, det = _dynamics_terms(q1, q2, qd1, qd2, tau, p)
    c2, s2, c12 = math.cos(q2), math.sin(q2), math.cos(q1 + q2)
    k = p.m2 * p.l1 * p.lc2
    g1, g2 = (p.m1 * p.lc1 + p.m2 * p.l1) * p.g, p.m2 * p.lc2 * p.g
    a, b = (d22 * r1 - d12 * r2) / det, (d11 * r2 - d12 * r1) / det
    # d / dq2 (the inertia matrix depends on q2)
    d11p, d12p, etap = -2 * k * s2, -k * s2, -k * c2
    r1p = g2 * c12 - (etap * qd2 ** 2 + 2 * etap * qd1 * qd2)
    r2p = g2 * c12 + etap * qd1 ** 2
    detp = d11p * d22 - 2 * d12 * d12p
    a_q2 = (d22 * r1p - d12p * r2 - d12 * r2p - a * detp) / det
    b_q2 = (d11p * r2 + d11 * r2p - d12p * r1 - d12 * r1p - b * detp) / det
    # the other variables enter (r1, r2) only: (r1_x, r2_x) for q1, qd1, qd2, tau
    rows = ((g1 * math.cos(q1) + g2 * c12, g2 * c12), (-2 * eta * qd2, 2 * eta * qd1),
            (-2 * eta * (qd2 + qd1), 0.0), (0.0, 1.0))
    da = [(d22 * u - d12 * v) / det for u, v in rows]
    db = [(d11 * v - d12 * u) / det for u, v in rows]
    return [da[0], a_q2, da[1], da[2], da[3]], [db[0], b_q2, db[1], db[2], db[3]]


def balanced_controller(controller: SystemLike) -> control.StateSpace:
    """A balanced state-space realization of a proper controller.

    Balanced truncation at full order (python-control ``balred``, SLICOT); for
    an unstable controller the stable part is balanced and the unstable part
    kept.  A static gain is returned as a zero-state model.

    Parameters
    ----------
    controller : SystemLike
        Proper SISO controller.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    InvalidSystemError
        For an improper controller or bad coefficients.
    """
    r = as_rational(controller, "controller")
    if r.order == 0:
        return control.ss([], [], [], [[r.high_frequency_gain]])
    ss = control.ss(control.tf(r.num, r.den)) if r.ss is None else r.ss
    return control.balred(ss, ss.nstates, method="truncate")


@dataclass(frozen=True, kw_only=True)
class SimulationResult(Display):
    """Outcome of one nonlinear simulation.

    Attributes
    ----------
    status : SimulationStatus
        ``balanced`` or ``fell``.
    criterion : str
        Why, in words (which bound was crossed, or the settled amplitude).
    delay, lr, duration : float
        Loop delay (s), sensor position (m), requested duration (s).
    x0 : tuple of float
        Initial ``(theta1, theta2, theta1', theta2')``.
    torque_limit : float or None
        Saturation level of the torque (N m), ``None`` for none.
    noise, seed : float, int
        Standard deviation of the sensor noise and its seed.
    fall_time : float or None
        Time at which an angle crossed ``fall_angle`` (s).
    final_amplitude : float
        ``max(|theta1|, |theta2|)`` over the final window (rad).
    peak_torque : float
        Largest ``|tau|`` over the samples and a fine grid after the first
        measurement arrives (where the torque's fastest transient is) (N m).
    controller : dict
        ``{"num": [...], "den": [...]}`` of the controller simulated.
    t, theta1, theta2, dtheta1, dtheta2, torque, output, measured : numpy.ndarray
        Time series: angles, rates, torque, sensor output ``y(t)`` and the
        delayed noisy measurement ``y_m(t - h)`` the controller receives.
    """

    _headline = ("status", ("delay", "s"), ("fall_time", "s"), ("final_amplitude", "rad"), ("peak_torque", "N m"))

    status: SimulationStatus
    criterion: str
    delay: float
    lr: float
    duration: float
    x0: tuple[float, ...]
    torque_limit: float | None
    noise: float
    seed: int | None
    fall_time: float | None
    final_amplitude: float
    peak_torque: float
    controller: dict
    t: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    dtheta1: np.ndarray
    dtheta2: np.ndarray
    torque: np.ndarray
    output: np.ndarray
    measured: np.ndarray

    @property
    def balanced(self) -> bool:
        """True when the verdict is ``balanced``."""
        return self.status == SimulationStatus.BALANCED

    def to_dict(self, series: bool = True) -> dict:
        """Plain data; ``series=False`` leaves out the time series.

        Parameters
        ----------
        series : bool
            Include the time series (``t``, the angles and rates, the torque, the output and the
            measured signal) under ``"series"``.
        """
        out = {
            "status": self.status, "criterion": self.criterion, "delay": self.delay, "lr": self.lr,
            "duration": self.duration, "x0": list(self.x0), "torque_limit": self.torque_limit,
            "noise": self.noise, "seed": self.seed, "fall_time": self.fall_time,
            "final_amplitude": self.final_amplitude, "peak_torque": self.peak_torque,
            "controller": controller_dict(self.controller, self.controller.get("ko")),
        }
        if series:
            out["series"] = {k: getattr(self, k) for k in
                             ("t", "theta1", "theta2", "dtheta1", "dtheta2", "torque", "output", "measured")}
        return out


def _positive(value, name: str, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidSystemError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise InvalidSystemError(f"{name} must be a positive finite number, got {value!r}")
    return v


def simulate(
    controller: SystemLike,
    *,
    lr: float,
    params: AcrobotParams = AcrobotParams(),
    delay: float = 0.0,
    duration: float = 20.0,
    x0: Sequence[float] = (0.01, 0.0, 0.0, 0.0),
    torque_limit: float | None = None,
    noise: float = 0.0,
    seed: int | None = 0,
    noise_interval: float = 0.01,
    output: str = "linear",
    history: str = "zero",
    fall_angle: float = 1.0,
    settle_tolerance: float = 1e-3,
    settle_window: float | None = None,
    samples: int = 2001,
    method: str = "Radau",
    rtol: float = 1e-7,
    atol: float = 1e-10,
) -> SimulationResult:
    """Simulate the nonlinear acrobot under ``controller`` through a delay (module docstring).

    Parameters
    ----------
    controller : SystemLike
        Proper controller ``C`` (negative feedback: ``tau = -C y(t - h)``).
    lr : float
        Sensor position along link 2 (m).
    params : AcrobotParams
        Physical parameters.
    delay : float
        Feedback delay ``h >= 0`` (s).
    duration : float
        Simulated time (s).
    x0 : sequence of 4 floats
        Initial ``(theta1, theta2, theta1', theta2')`` (rad, rad/s).
    torque_limit : float, optional
        Saturate ``|tau|`` at this level (N m).
    noise : float
        Standard deviation of additive sensor noise (m); 0 for none.
    seed : int, optional
        Seed of the noise generator.
    noise_interval : float
        Noise samples are drawn every ``noise_interval`` seconds and joined by
        a cubic spline (smooth, band-limited noise the solver can follow).
    output : {"linear", "horizontal"}
        Sensor model: ``(l1 + lr) theta1 + lr theta2`` or ``l1 sin theta1 + lr sin(theta1 + theta2)``.
    history : {"zero", "constant"}
        The measurement before ``t = 0``: nothing (0), or ``y(0)``.
    fall_angle : float
        The acrobot has fallen when ``|theta1|`` or ``|theta2|`` exceeds this (rad).
    settle_tolerance : float
        Balanced requires both angles within this over the final window (rad).
    settle_window : float, optional
        Length of the final window (s); default a tenth of the duration.
    samples : int
        Number of equally spaced samples of the time series.
    method : str
        :func:`scipy.integrate.solve_ivp` method (the implicit ``"Radau"`` by
        default: controllers with fast poles make the loop stiff).
    rtol, atol : float
        Solver tolerances.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InvalidSystemError
        For a bad controller, sensor position, initial state or setting.
    SolverError
        When the integration fails.
    """
    Cb = balanced_controller(controller)
    Ac, Bc = np.asarray(Cb.A, float), np.asarray(Cb.B, float)[:, 0] if Cb.nstates else np.zeros(0)
    Cc = np.asarray(Cb.C, float)[0, :] if Cb.nstates else np.zeros(0)
    Dc = float(np.asarray(Cb.D, float)[0, 0])
    acrobot(lr, params)  # validates lr
    lr = float(lr)
    duration = _positive(duration, "duration")
    torque_limit = _positive(torque_limit, "torque_limit", allow_none=True)
    fall_angle = _positive(fall_angle, "fall_angle")
    settle_tolerance = _positive(settle_tolerance, "settle_tolerance")
    window = duration / 10 if settle_window is None else _positive(settle_window, "settle_window")
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (4,) or not np.all(np.isfinite(x0)):
        raise InvalidSystemError("x0 must be four finite numbers (theta1, theta2, theta1', theta2')")
    if not (isinstance(noise, (int, float)) and math.isfinite(noise) and noise >= 0):
        raise InvalidSystemError(f"noise must be a finite number >= 0, got {noise!r}")
    if output not in ("linear", "horizontal"):
        raise InvalidSystemError(f"output must be 'linear' or 'horizontal', got {output!r}")
    if history not in ("zero", "constant"):
        raise InvalidSystemError(f"history must be 'zero' or 'constant', got {history!r}")
    noise_interval = _positive(noise_interval, "noise_interval")
    l1 = params.l1
    if noise > 0:
        rng = np.random.default_rng(seed)
        grid = np.arange(0.0, duration + 2 * noise_interval, noise_interval)
        values = noise * rng.standard_normal(grid.size)
        spline = CubicSpline(grid, values)

        def sensor_noise(t):
            return float(spline(t))
    else:
        def sensor_noise(t):
            return 0.0

    def sensor(x):
        if output == "linear":
            return (l1 + lr) * x[0] + lr * x[1]
        return l1 * math.sin(x[0]) + lr * math.sin(x[0] + x[1])

    def signal(t, x):
        return sensor(x) + sensor_noise(t)

    y0 = sensor(x0)

    def past(t):
        return y0 if history == "constant" else 0.0

    nc = Ac.shape[0] if Cb.nstates else 0

    def torque(xc, v):
        u = -(Cc @ xc + Dc * v) if nc else -Dc * v
        if torque_limit is not None:
            u = min(max(u, -torque_limit), torque_limit)
        return u

    def rhs(t, x, v):
        xc = x[4:]
        tau = torque(xc, v)
        out = np.empty(4 + nc)
        out[0:2] = x[2:4]
        out[2:4] = _acceleration(float(x[0]), float(x[1]), float(x[2]), float(x[3]), float(tau), params)
        if nc:
            out[4:] = Ac @ xc + Bc * v
        return out

    def jacobian(t, x, v):
        # d rhs / d x at a given delayed value v (the method of steps: v does not depend on x(t))
        xc = x[4:]
        raw = -(Cc @ xc + Dc * v) if nc else -Dc * v
        tau = torque(xc, v)
        da, db = _acceleration_jacobian(float(x[0]), float(x[1]), float(x[2]), float(x[3]), float(tau), params)
        J = np.zeros((4 + nc, 4 + nc))
        J[0, 2] = J[1, 3] = 1.0
        J[2, :4], J[3, :4] = da[:4], db[:4]
        if nc:
            saturated = torque_limit is not None and abs(float(raw)) > torque_limit
            if not saturated:
                J[2, 4:], J[3, 4:] = -da[4] * Cc.ravel(), -db[4] * Cc.ravel()
            J[4:, 4:] = Ac
        return J

    def stop(t, x):
        return fall_angle - max(abs(x[0]), abs(x[1]))

    X0 = np.concatenate([x0, np.zeros(nc)])
    traj = method_of_steps(rhs, signal, X0, delay, duration, history=past, stop=stop, method=method,
                           rtol=rtol, atol=atol, rhs_jacobian=jacobian if JACOBIAN else None,
                           max_step=noise_interval / 2 if noise > 0 else math.inf)
    t = np.linspace(0.0, traj.t_end, int(samples))
    X = traj.state(t)
    v = traj.delayed(t)
    tau = np.array([torque(X[4:, i], v[i]) for i in range(t.size)])
    y = np.array([sensor(X[:, i]) for i in range(t.size)])
    # the torque's fastest transient follows the jump of the delayed measurement at t = h (or 0):
    # resolve it on a fine grid over a few time constants of the controller's fastest pole
    fast = float(np.max(np.abs(np.linalg.eigvals(Ac)))) if nc else 1.0 / max(traj.t_end, 1e-12)
    t_jump = float(delay) if history == "zero" else 0.0
    if t_jump < traj.t_end:
        tj = np.linspace(t_jump, min(traj.t_end, t_jump + 10.0 / fast), 400)
        Xj, vj = traj.state(tj), traj.delayed(tj)
        peak_tau = max(float(np.max(np.abs(tau))),
                       max(abs(torque(Xj[4:, i], vj[i])) for i in range(tj.size)))
    else:
        peak_tau = float(np.max(np.abs(tau)))
    if traj.stopped:
        fall_time = traj.t_end
        final = float(max(abs(X[0, -1]), abs(X[1, -1])))
        status = SimulationStatus.FELL
        criterion = f"|theta| reached {fall_angle:g} rad at t = {fall_time:.4g} s"
    else:
        fall_time = None
        tail = t >= traj.t_end - window
        final = float(np.max(np.maximum(np.abs(X[0, tail]), np.abs(X[1, tail]))))
        if final <= settle_tolerance:
            status = SimulationStatus.BALANCED
            criterion = (f"max |theta| = {final:.3g} rad <= {settle_tolerance:g} over the last "
                         f"{window:g} s")
        else:
            status = SimulationStatus.FELL
            criterion = (f"not settled: max |theta| = {final:.3g} rad > {settle_tolerance:g} over the last "
                         f"{window:g} s")
    return SimulationResult(
        status=status, criterion=criterion, delay=float(delay), lr=lr, duration=duration,
        x0=tuple(float(a) for a in x0), torque_limit=torque_limit, noise=float(noise),
        seed=seed if noise > 0 else None, fall_time=fall_time, final_amplitude=final,
        peak_torque=peak_tau, controller=coeffs_to_lists(controller),
        t=t, theta1=X[0], theta2=X[1], dtheta1=X[2], dtheta2=X[3], torque=tau, output=y, measured=v,
    )


@dataclass(frozen=True, kw_only=True)
class DelaySweepResult(Display):
    """Region-of-attraction estimate along a delay grid.

    Attributes
    ----------
    delays : numpy.ndarray
        The delays (s).
    largest_angle : numpy.ndarray
        At each delay the largest initial ``theta1`` (rad, other states zero)
        found to be recovered, within ``angle_tolerance`` (bisection); 0 when
        even ``min_angle`` is not recovered.
    unsettled : numpy.ndarray of bool
        Where ``min_angle`` was not recovered without falling: the motion had
        not decayed by the end of the run (a slow loop: try a longer duration).
    angle_tolerance : float
        Width of the final bisection bracket (rad).
    max_angle : float
        Upper end of the search (a value equal to it means "at least").
    delay_margin : float
        The exact delay margin of the linearized loop (:func:`synth.analysis.delay_margin`).
    lr : float
        Sensor position (m).
    controller : dict
        The controller's coefficients.
    """

    _headline = (("delay_margin", "s"), "delays", "largest_angle", ("max_angle", "rad"))

    delays: np.ndarray
    largest_angle: np.ndarray
    unsettled: np.ndarray
    angle_tolerance: float
    max_angle: float
    delay_margin: float
    lr: float
    controller: dict

    def to_dict(self) -> dict:
        return {"delays": self.delays, "largest_angle": self.largest_angle, "unsettled": self.unsettled,
                "angle_tolerance": self.angle_tolerance, "max_angle": self.max_angle,
                "delay_margin": self.delay_margin, "lr": self.lr,
                "controller": controller_dict(self.controller, self.controller.get("ko"))}


def sweep_delay(
    controller: SystemLike,
    delays: Sequence[float],
    *,
    lr: float,
    params: AcrobotParams = AcrobotParams(),
    min_angle: float = 1e-4,
    max_angle: float = 0.5,
    angle_tolerance: float = 1e-3,
    settle_fraction: float = 0.1,
    **settings,
) -> DelaySweepResult:
    """Largest recovered initial angle at each delay (bisection on ``theta1(0)``).

    Parameters
    ----------
    controller : SystemLike
        Proper controller.
    delays : sequence of float
        Delays to test (s).
    lr : float
        Sensor position (m).
    params : AcrobotParams
        Physical parameters.
    min_angle, max_angle : float
        Search range of the initial angle (rad).  A delay at which ``min_angle``
        falls gets 0; one at which ``max_angle`` is recovered gets ``max_angle``.
    angle_tolerance : float
        Bisection stops when the bracket is narrower than this (rad).
    settle_fraction : float
        Unless ``settle_tolerance`` is given, an initial angle ``a`` counts as
        recovered when the angles end within ``settle_fraction * a`` (and never
        pass ``fall_angle``).
    **settings
        Passed to :func:`simulate` (``duration``, ``torque_limit``, ``fall_angle``, ...).

    Returns
    -------
    DelaySweepResult

    Notes
    -----
    Recovery need not be monotone in the angle; bisection finds one boundary
    point, an estimate of the region of attraction along this direction.
    """
    min_angle = _positive(min_angle, "min_angle")
    max_angle = _positive(max_angle, "max_angle")
    angle_tolerance = _positive(angle_tolerance, "angle_tolerance")
    if min_angle >= max_angle:
        raise InvalidSystemError(f"min_angle must be below max_angle, got {min_angle} and {max_angle}")
    if "x0" in settings:
        raise InvalidSystemError("sweep_delay chooses the initial states itself: do not pass x0")
    settle_fraction = _positive(settle_fraction, "settle_fraction")
    fixed_tolerance = settings.pop("settle_tolerance", None)
    dm = delay_margin(series(acrobot(lr, params), controller)).margin

    def run(h, a):
        tol = fixed_tolerance if fixed_tolerance is not None else settle_fraction * a
        return simulate(controller, lr=lr, params=params, delay=h, x0=(a, 0.0, 0.0, 0.0),
                        settle_tolerance=tol, samples=201, **settings)

    def ok(h, a):
        return run(h, a).balanced

    out, unsettled = [], []
    for h in delays:
        first = run(h, min_angle)
        unsettled.append(not first.balanced and first.fall_time is None)
        if not first.balanced:
            out.append(0.0)
            continue
        if ok(h, max_angle):
            out.append(max_angle)
            continue
        lo, hi = min_angle, max_angle
        while hi - lo > angle_tolerance:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(h, mid) else (lo, mid)
        out.append(lo)
    return DelaySweepResult(delays=np.asarray(delays, dtype=float), largest_angle=np.asarray(out),
                            unsettled=np.asarray(unsettled, dtype=bool),
                            angle_tolerance=angle_tolerance, max_angle=max_angle, delay_margin=float(dm),
                            lr=float(lr), controller=coeffs_to_lists(controller))


def _figure(figsize):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def plot_simulation(result: SimulationResult, title: str | None = None):
    """Figure of a simulation: angles, torque and sensor output against time.

    Parameters
    ----------
    result : SimulationResult
        The simulation.
    title : str, optional
        Figure title; the verdict is always added.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure((7.0, 7.0))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ax1.plot(result.t, result.theta1, label=r"$\theta_1$")
    ax1.plot(result.t, result.theta2, label=r"$\theta_2$")
    ax1.set_ylabel("angle (rad)")
    ax1.legend(loc="best", fontsize="small")
    ax2.plot(result.t, result.torque, color="C2")
    if result.torque_limit is not None:
        for s in (-1, 1):
            ax2.axhline(s * result.torque_limit, color="0.6", lw=0.8, ls="--")
    ax2.set_ylabel("torque (N m)")
    ax3.plot(result.t, result.output, color="C3", label="y")
    ax3.plot(result.t, result.measured, color="C4", lw=0.8, ls="--", label="measured, delayed")
    ax3.set_ylabel("sensor y (m)")
    ax3.set_xlabel("t (s)")
    ax3.legend(loc="best", fontsize="small")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
    head = f"h = {result.delay:g} s: {result.status} ({result.criterion})"
    fig.suptitle(f"{title}\n{head}" if title else head, fontsize="medium")
    return fig


def plot_delay_sweep(result: DelaySweepResult, title: str | None = None):
    """Largest recovered initial angle against the delay, beside the linear delay margin.

    Parameters
    ----------
    result : DelaySweepResult
        The sweep.
    title : str, optional
        Axis title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure((6.5, 4.0))
    ax = fig.add_subplot()
    ax.plot(result.delays, result.largest_angle, "o-", ms=3, label="largest recovered $\\theta_1(0)$")
    if np.any(result.unsettled):
        ax.plot(result.delays[result.unsettled], result.largest_angle[result.unsettled], "o", ms=7, mfc="none",
                color="C1", label="not settled by the end (slow, did not fall)")
    if math.isfinite(result.delay_margin):
        ax.axvline(result.delay_margin, color="C3", ls="--",
                   label=f"linear delay margin {result.delay_margin:.4f} s")
    ax.set_xlabel("delay h (s)")
    ax.set_ylabel("initial angle (rad)")
    ax.set_title(title or f"region of attraction along $\\theta_1$ (lr = {result.lr:g} m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig
