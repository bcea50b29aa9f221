"""Excitation design: a finite Fourier series per joint optimised for the regressor's condition.

Swevers et al. (1997): each link angle follows

.. math::

    q_i(t) = c_i + q_{0,i} + \\sum_{l=1}^{H} \\frac{a_{il}}{\\omega_f l}\\sin(\\omega_f l t)
             - \\frac{b_{il}}{\\omega_f l}\\cos(\\omega_f l t),

periodic with period ``2 pi / omega_f``.  The offsets and the first harmonic are eliminated so
that every period starts and ends at rest at the centre ``c`` (``q = c``, ``dq = ddq = 0``):
``a_i1 = -sum_{l>1} a_il``, ``b_i1 = -sum_{l>1} l b_il``, ``q_0i = sum_l b_il / (omega_f l)``.
The centre is 0 (for a planar chain the hanging position), or for a URDF joint whose
``<limit>`` leaves less than ``min(q_max, range / 4)`` on a side of 0, the middle of its range
(:func:`excitation_bounds`).

The design predicts the experiment with the prior robot: the link follows ``q(t)``, the spring
carries ``tau_c = M q'' + C q' + g + tau_fl`` (inverse dynamics, the regressor times the prior's
parameters), so ``theta = q + tau_c / K`` and ``tau_m = J theta'' + tau_fm + tau_c``.  The free
coefficients minimise ``log cond`` of the column-normalised base regressor
(:func:`fjr_symbolic.identify.estimate.condition_number`) over one period, subject to
``|q - c| <= q_max``, ``|dq| <= dq_max`` and ``|tau_m| <= torque_fraction * torque_limit``
(scipy SLSQP, seeded random start); for a URDF chain also within each joint's URDF
``<limit>``: ``lower <= q <= upper``, ``|dq| <= velocity``, ``|tau_m| <= torque_fraction * effort``
(:func:`excitation_bounds`).  The reference written for the position loop is
``theta_ref = theta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.identify.base import BaseParameters
from fjr_symbolic.identify.estimate import condition_number
from fjr_symbolic.identify.parameters import AnyRegressor, lumped_parameters
from fjr_symbolic.progress import Ticker
from fjr_symbolic.robot import Robot, UrdfRobotDescription, chain_joint_limits


@dataclass(frozen=True)
class ExcitationLimits:
    """Bounds the designed motion must respect (the prior's torque limits come from the robot)."""

    q_max: float = 1.2
    """Largest ``|q_i - c_i|`` [rad] (about the centre: the hanging position of a planar chain)."""
    dq_max: float = 2.0
    """Largest ``|dq_i|`` [rad/s]."""
    torque_fraction: float = 0.7
    """Largest predicted ``|tau_m,i|`` as a fraction of the torque limit [-] (margin for the PD's error)."""

    def __post_init__(self) -> None:
        for name in ("q_max", "dq_max", "torque_fraction"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise FJRInputError("<api>", name, f"must be a finite number > 0, got {v!r}")
        if self.torque_fraction > 1:
            raise FJRInputError("<api>", "torque_fraction", f"must be <= 1, got {self.torque_fraction}")


@dataclass(frozen=True, eq=False)
class ExcitationBounds:
    """The per-joint bounds a designed motion respects (:func:`excitation_bounds`)."""

    center: np.ndarray
    """Where every period starts and ends, at rest [rad]."""
    q_lower: np.ndarray
    """Lowest q_i [rad] (below the centre)."""
    q_upper: np.ndarray
    """Highest q_i [rad] (above the centre)."""
    dq_max: np.ndarray
    """Largest ``|dq_i|`` [rad/s]."""
    tau_max: np.ndarray
    """Largest predicted ``|tau_m,i|`` [Nm] (inf: unbounded)."""


def excitation_bounds(prior: Robot, limits: ExcitationLimits = ExcitationLimits()) -> ExcitationBounds:
    """The bounds of the design: ``limits`` and the robot file's torque limits, within a URDF's joint limits
    (module docstring; the centre 0, or the middle of a URDF joint's range that leaves too little room
    on a side of 0)."""
    n = prior.n
    center = np.zeros(n)
    lo, hi = np.full(n, -limits.q_max), np.full(n, limits.q_max)
    dq = np.full(n, limits.dq_max)
    tau = limits.torque_fraction * prior.vector("torque_limit")
    if isinstance(prior, UrdfRobotDescription):
        for i, lim in enumerate(chain_joint_limits(prior)):
            room = min(limits.q_max, (lim.upper - lim.lower) / 4)
            if not lim.lower + room <= 0 <= lim.upper - room:
                center[i] = (lim.lower + lim.upper) / 2
            lo[i], hi[i] = max(lim.lower, center[i] - limits.q_max), min(lim.upper, center[i] + limits.q_max)
            dq[i] = min(dq[i], lim.velocity)
            tau[i] = min(tau[i], limits.torque_fraction * lim.effort)
    return ExcitationBounds(center, lo, hi, dq, tau)


@dataclass(frozen=True, eq=False)
class FourierExcitation:
    """The Fourier series of the module docstring (all harmonics, constraints applied)."""

    base_frequency: float
    """omega_f / (2 pi) [Hz]."""
    a: np.ndarray
    """Sine coefficients (n, H) [rad/s]."""
    b: np.ndarray
    """Cosine coefficients (n, H) [rad/s]."""
    center: np.ndarray | None = None
    """``c``, where every period starts and ends at rest (n,) [rad]; ``None`` is 0."""

    @property
    def period(self) -> float:
        """Period [s]."""
        return 1.0 / self.base_frequency

    @staticmethod
    def from_free(base_frequency: float, free: np.ndarray, n: int, harmonics: int,
                  center: np.ndarray | None = None) -> FourierExcitation:
        """The series from the free coefficients (a_il, b_il for l >= 2), shape (n, 2 (H - 1)), about ``center``."""
        f = np.asarray(free, dtype=float).reshape(n, 2, harmonics - 1)
        ls = np.arange(2, harmonics + 1)
        a = np.column_stack([-f[:, 0].sum(axis=1), f[:, 0]])
        b = np.column_stack([-(f[:, 1] * ls).sum(axis=1), f[:, 1]])
        return FourierExcitation(base_frequency, a, b, None if center is None else np.asarray(center, dtype=float))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq, ddq at times ``t``, each (n, T) [rad], [rad/s], [rad/s^2]."""
        t = np.asarray(t, dtype=float)
        w = 2 * np.pi * self.base_frequency
        H = self.a.shape[1]
        wl = w * np.arange(1, H + 1)
        s, c = np.sin(np.outer(wl, t)), np.cos(np.outer(wl, t))
        q0 = (self.b / wl).sum(axis=1, keepdims=True)
        if self.center is not None:
            q0 = q0 + self.center[:, None]
        q = q0 + (self.a / wl) @ s - (self.b / wl) @ c
        dq = self.a @ c + self.b @ s
        ddq = -(self.a * wl) @ s + (self.b * wl) @ c
        return q, dq, ddq


@dataclass(frozen=True, eq=False)
class ExcitationDesign:
    """An optimised excitation and its prediction on the prior."""

    series: FourierExcitation
    """The link-angle Fourier series."""
    condition: float
    """Predicted condition number of the column-normalised base regressor [-]."""
    initial_condition: float
    """Condition number at the optimiser's (random) start [-]."""
    max_q: np.ndarray
    """Predicted max ``|q_i - c_i|`` [rad] (about the centre)."""
    max_dq: np.ndarray
    """Predicted max ``|dq_i|`` [rad/s]."""
    max_tau: np.ndarray
    """Predicted max ``|tau_m,i|`` [Nm]."""
    bounds: ExcitationBounds | None = None
    """The bounds the design respected."""
    q_range: np.ndarray | None = None
    """Predicted (min q_i, max q_i), shape (n, 2) [rad]."""


def predict(series: FourierExcitation, reg: AnyRegressor, prior: Robot, t: np.ndarray,
            pi: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Predicted q, dq, ddq, theta, dtheta, ddtheta, tau_m (each (n, T)) and Y on the prior (module docstring).

    ``theta''`` is the second central difference of theta on the grid ``t`` (evenly spaced); ``pi`` is the
    prior's lumped vector (computed when not given).
    """
    n = prior.n
    pi = lumped_parameters(prior) if pi is None else pi
    q, dq, ddq = series.evaluate(t)
    zero = np.zeros_like(q)
    Y = reg.evaluate(q, dq, ddq, q, zero, zero)  # theta = q: the spring term vanishes
    tau_c = Y[:, :n] @ pi  # link residual with theta = q is M q'' + C q' + g + tau_fl
    theta = q + tau_c.T / prior.vector("stiffness")[:, None]
    h = float(t[1] - t[0])
    dtheta = np.gradient(theta, h, axis=1)
    ddtheta = np.gradient(dtheta, h, axis=1)
    Ym = reg.evaluate(q, dq, ddq, theta, dtheta, ddtheta)
    tau = Ym[:, n:] @ pi
    return q, dq, ddq, theta, dtheta, ddtheta, tau.T, Ym


def reference(series: FourierExcitation, reg: AnyRegressor, prior: Robot, duration: float,
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The motor-position reference ``(t, theta_ref)`` on the control grid, shape (T,), (n, T)."""
    ticks = round(duration / dt) + 1
    t = np.arange(ticks) * dt
    theta = predict(series, reg, prior, t)[3]
    return t, theta


def design_excitation(prior: Robot, reg: AnyRegressor, base: BaseParameters, *,
                      base_frequency: float = 0.1, harmonics: int = 5,
                      limits: ExcitationLimits = ExcitationLimits(), samples_per_period: int = 200,
                      max_iter: int = 60, seed: int = 0) -> ExcitationDesign:
    """Optimise the free Fourier coefficients for the base regressor's condition (module docstring).

    Parameters
    ----------
    prior : RobotDescription or UrdfRobotDescription
        The prior (torque and joint limits; its other values predict theta and tau_m).
    reg, base
        The regressor and its structural base parameters.
    base_frequency : float
        omega_f / (2 pi) [Hz]; the experiment repeats the period.
    harmonics : int
        H >= 2.
    samples_per_period : int
        Grid of one period on which the condition and the limits are evaluated.
    max_iter : int
        SLSQP iterations.
    seed : int
        Seed of the random start.
    """
    if harmonics < 2:
        raise FJRInputError("<api>", "harmonics", f"must be >= 2, got {harmonics}")
    if not (math.isfinite(base_frequency) and base_frequency > 0):
        raise FJRInputError("<api>", "base_frequency", f"must be > 0 Hz, got {base_frequency!r}")
    n = prior.n
    t = np.arange(samples_per_period) / (samples_per_period * base_frequency)
    bounds = excitation_bounds(prior, limits)
    tau_max = bounds.tau_max
    c = bounds.center[:, None]
    cols = list(base.independent)

    pi = lumped_parameters(prior)

    def parts(x: np.ndarray) -> tuple[np.ndarray, ...]:
        return predict(FourierExcitation.from_free(base_frequency, x, n, harmonics, bounds.center), reg, prior, t, pi)

    cache: dict[bytes, tuple[float, np.ndarray]] = {}
    best: dict[str, Any] = {"f": math.inf, "x": None}

    def evaluate(x: np.ndarray) -> tuple[float, np.ndarray]:
        key = x.tobytes()
        if key not in cache:
            q, dq, _, _, _, _, tau, Y = parts(x)
            cond = condition_number(Y.reshape(-1, reg.p)[:, cols])
            finite_tau = np.where(np.isfinite(tau_max[:, None]), tau_max[:, None], np.inf)
            slack = np.concatenate([
                1 - np.max(q - c, axis=1) / (bounds.q_upper - bounds.center),
                1 - np.max(c - q, axis=1) / (bounds.center - bounds.q_lower),
                1 - np.max(np.abs(dq), axis=1) / bounds.dq_max,
                np.where(np.isfinite(tau_max), 1 - np.max(np.abs(tau) / finite_tau, axis=1), 1.0)])
            f = math.log(cond) if np.isfinite(cond) else 50.0
            cache[key] = (f, slack)
            if np.all(slack >= 0) and f < best["f"]:  # the best feasible point seen (SLSQP may stop infeasible)
                best["f"], best["x"] = f, x.copy()
        return cache[key]

    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, n * 2 * (harmonics - 1))
    # scale the start into the limits (the motion is linear in the coefficients)
    for _ in range(60):
        if np.all(evaluate(x0)[1] > 0.05):
            break
        x0 = 0.7 * x0
    start = evaluate(x0)[0]
    if max_iter > 0:
        tick = Ticker("excitation design (SLSQP)", max_iter)
        iterations = [0]

        def report(xk: np.ndarray) -> None:
            iterations[0] += 1
            tick(iterations[0], f"condition number {math.exp(evaluate(xk)[0]):.4g}")

        res = scipy.optimize.minimize(lambda x: evaluate(x)[0], x0, method="SLSQP",
                                      constraints=[{"type": "ineq", "fun": lambda x: evaluate(x)[1]}],
                                      options={"maxiter": max_iter, "ftol": 1e-4}, callback=report)
        # SLSQP may stop outside the limits: shrink its point (the motion is linear in x) until inside
        x = res.x
        for _ in range(40):
            if np.all(evaluate(x)[1] >= 0):
                break
            x = 0.97 * x
    x = best["x"] if best["x"] is not None else x0
    series = FourierExcitation.from_free(base_frequency, x, n, harmonics, bounds.center)
    q, dq, _, _, _, _, tau, _ = parts(x)
    return ExcitationDesign(series=series, condition=math.exp(evaluate(x)[0]), initial_condition=math.exp(start),
                            max_q=np.max(np.abs(q - c), axis=1), max_dq=np.max(np.abs(dq), axis=1),
                            max_tau=np.max(np.abs(tau), axis=1), bounds=bounds,
                            q_range=np.column_stack([q.min(axis=1), q.max(axis=1)]))
