"""The symbolic flexible-joint robot: Spong's reduced model (1) in CasADi SX, any n.

.. math::

    M(q)\\ddot q + C(q,\\dot q)\\dot q + g(q) + \\tau_{fl}(\\dot q) = \\tau_c(\\phi), \\qquad
    J\\ddot\\theta + \\tau_{fm}(\\dot\\theta) + \\tau_c(\\phi) = \\tau_m, \\qquad \\phi = \\theta - q.

:class:`FJRModel` holds the primitive expressions (M, C, U_g, g, J_g, K, J, friction) and
derives everything else (U_c, tau_c, U_t, J_t, the plant right-hand side) from them, so a
deliberately broken variant for a negative test is ``dataclasses.replace(model, C=2 * model.C)``.

This module holds the pieces every builder shares (the model type, C by Christoffel symbols,
the friction law, the parameters of a robot, the RK4 hold); the builders are
:mod:`fjr_symbolic.model.planar`, :mod:`fjr_symbolic.model.urdf` and
:mod:`fjr_symbolic.model.expressions`, dispatched by :func:`fjr_symbolic.model.build_model`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np

from fjr_symbolic.robot import COULOMB_WIDTH, FrictionModel, FrictionSpec, Robot, SensorSpec

JgBoundMethod = Literal["vertex", "user", "sampled", "trig"]


@dataclass(frozen=True, eq=False)
class FJRModel:
    """Symbolic plant (1) of an n-joint flexible-joint robot.

    All vectors are SX column vectors of length ``n``; expressions depend on the state
    symbols ``q, dq, theta, dtheta`` and, with symbolic parameters, on ``params``.
    """

    name: str
    """Robot name."""
    q: ca.SX
    """Link positions [rad] (symbols)."""
    dq: ca.SX
    """Link velocities [rad/s] (symbols)."""
    theta: ca.SX
    """Motor positions, link side [rad] (symbols)."""
    dtheta: ca.SX
    """Motor velocities [rad/s] (symbols)."""
    M: ca.SX
    """Link inertia matrix M(q) [kg m^2], symmetric positive definite (P1)."""
    C: ca.SX
    """Coriolis/centrifugal matrix C(q, dq) [kg m^2/s], with M' - 2C skew (P2)."""
    U_g: ca.SX
    """Gravitational potential energy U_g(q) [J]."""
    g: ca.SX
    """Gravity torque g(q) = dU_g/dq [Nm], eq. (4)."""
    J_g: ca.SX
    """Gravity Hessian J_g(q) = dg/dq [Nm/rad], eq. (5)."""
    K: ca.SX
    """Joint stiffnesses, diagonal of K [Nm/rad]."""
    J: ca.SX
    """Motor inertias, diagonal of J, link side [kg m^2]."""
    tau_fl: ca.SX
    """Link-side friction torque tau_fl(dq) [Nm] (viscous + smooth Coulomb)."""
    tau_fm: ca.SX
    """Motor-side friction torque tau_fm(dtheta) [Nm] (viscous + smooth Coulomb)."""
    torque_limit: np.ndarray
    """Bound on ``|tau_m|`` per joint [Nm] (``inf`` = unbounded)."""
    sensors: SensorSpec | None
    """Encoder resolutions, or ``None`` for exact measurement."""
    jg_bound: float
    """zeta_2 of (6): a bound on ||J_g(q)|| over all q [Nm/rad]."""
    jg_bound_method: JgBoundMethod
    """How ``jg_bound`` was obtained: exact vertex certificate, user-given, sampled, or the
    trigonometric-polynomial bound of a URDF chain (:mod:`fjr_symbolic.model.urdf`)."""
    jg_sampled: float = float("nan")
    """Largest ||J_g(q)|| at sampled q, a lower bound of zeta_2 [Nm/rad] (NaN: not sampled)."""
    coulomb_width: float = COULOMB_WIDTH
    """Velocity width of the smooth Coulomb model [rad/s] (``friction.coulomb_width``)."""
    friction: FrictionSpec = FrictionSpec()
    """Friction law of tau_fl and tau_fm (Coulomb or Stribeck) and its smoothing."""
    params: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    """Physical parameters kept symbolic (empty for a numeric model)."""
    param_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Numeric values of ``params``."""
    param_names: tuple[str, ...] = ()
    """Names of ``params``."""
    gear_ratio: np.ndarray | None = None
    """Gear ratio N per joint [-] (motor revolutions per link revolution; ``None``: 1), for the motor
    encoder's step on the link side, ``2 pi / (counts per motor revolution x N)``."""

    def encoder_steps(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Quantisation steps (motor, link) of theta and q on the link side [rad/count], the gear included
        (:meth:`~fjr_symbolic.robot.SensorSpec.resolution`); ``None`` without sensors."""
        if self.sensors is None:
            return None
        return self.sensors.resolution(self.gear_ratio)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.numel())

    @property
    def phi(self) -> ca.SX:
        """Spring deflection phi = theta - q [rad]."""
        return self.theta - self.q

    @property
    def state(self) -> ca.SX:
        """Plant state x = (q, theta, dq, dtheta)."""
        return ca.vertcat(self.q, self.theta, self.dq, self.dtheta)

    def at(self, expr: ca.SX, q: ca.SX | None = None, dq: ca.SX | None = None,
           theta: ca.SX | None = None, dtheta: ca.SX | None = None) -> ca.SX:
        """``expr`` with the given state symbols replaced by other expressions."""
        old, new = [], []
        for sym, val in ((self.q, q), (self.dq, dq), (self.theta, theta), (self.dtheta, dtheta)):
            if val is not None:
                old.append(sym)
                new.append(ca.SX(val))
        return ca.substitute([expr], old, new)[0] if old else expr

    def numeric(self, expr: ca.SX) -> ca.SX:
        """``expr`` with symbolic parameters replaced by their values."""
        if self.params.numel() == 0:
            return expr
        return ca.substitute([expr], [self.params], [ca.SX(self.param_values)])[0]

    def tau_c(self, phi: ca.SX) -> ca.SX:
        """Spring torque tau_c(phi) = K phi [Nm] (linear spring)."""
        return self.K * phi

    def U_c(self, phi: ca.SX) -> ca.SX:
        """Elastic energy U_c(phi) = 1/2 phi^T K phi [J]."""
        return 0.5 * ca.dot(phi, self.K * phi)

    @property
    def J_c(self) -> ca.SX:
        """Spring Hessian J_c = dtau_c/dphi = diag(K) [Nm/rad], eq. (5)."""
        return ca.diag(self.K)

    def U_t(self, q: ca.SX, theta: ca.SX) -> ca.SX:
        """Total potential U_t(q, theta) = U_g(q) + U_c(theta - q) [J]."""
        return self.at(self.U_g, q=q) + self.U_c(theta - q)

    def J_t(self, q: ca.SX) -> ca.SX:
        """q-Hessian of U_t: J_t = J_g(q) + J_c [Nm/rad], eq. (8)."""
        return self.at(self.J_g, q=q) + self.J_c

    def M_dot(self) -> ca.SX:
        """Time derivative of M(q) along dq [kg m^2/s]."""
        n = self.n
        return ca.reshape(ca.mtimes(ca.jacobian(ca.vec(self.M), self.q), self.dq), n, n)

    def link_acceleration(self, tau_ext: ca.SX | None = None, friction: bool = True) -> ca.SX:
        """q'' from the first line of (1), ``tau_ext`` an external link torque [rad/s^2]."""
        rhs = self.tau_c(self.phi) - ca.mtimes(self.C, self.dq) - self.g
        if friction:
            rhs = rhs - self.tau_fl
        if tau_ext is not None:
            rhs = rhs + tau_ext
        return ca.solve(self.M, rhs)

    def motor_acceleration(self, tau_m: ca.SX) -> ca.SX:
        """theta'' from the second line of (1) [rad/s^2]."""
        return (tau_m - self.tau_fm - self.tau_c(self.phi)) / self.J

    def rhs(self, tau_m: ca.SX, tau_ext: ca.SX | None = None) -> ca.SX:
        """Plant right-hand side dx/dt of (1) for x = (q, theta, dq, dtheta)."""
        return ca.vertcat(self.dq, self.dtheta, self.link_acceleration(tau_ext),
                          self.motor_acceleration(tau_m))


def rk4_hold(rhs: Callable[..., ca.SX], x: ca.SX, h: ca.SX | float, substeps: int, *held: ca.SX) -> ca.SX:
    """``substeps`` classical RK4 steps of ``dx/dt = rhs(x, *held)`` with ``held`` constant (ZOH).

    The fixed-step integrator of the plant (1) between control ticks, shared by the
    simulator and the generated controller's closed-loop checks.
    """
    for _ in range(substeps):
        k1 = rhs(x, *held)
        k2 = rhs(x + h / 2 * k1, *held)
        k3 = rhs(x + h / 2 * k2, *held)
        k4 = rhs(x + h * k3, *held)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def coriolis_matrix(M: ca.SX, q: ca.SX, dq: ca.SX) -> ca.SX:
    """C(q, dq) from the Christoffel symbols of M (so that M' - 2C is skew, P2).

    ``C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k``.
    """
    n = int(q.numel())
    dM = [ca.reshape(ca.jacobian(ca.vec(M), q[k]), n, n) for k in range(n)]  # dM[k][i, j] = dM_ij / dq_k
    C = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * dq[k] for k in range(n))
    return C


def friction_torque(v: ca.SX, viscous: ca.SX, coulomb: ca.SX, spec: FrictionSpec,
                    tanh: Callable[[ca.SX], ca.SX] = ca.tanh) -> ca.SX:
    """Friction torque of :class:`~fjr_symbolic.robot.FrictionSpec`, elementwise [Nm] (dissipative, A2 (15)).

    Coulomb: ``b v + F_c tanh(v / w)``; Stribeck: ``b v + F_c (1 + (r_s - 1) exp(-(v / v_s)^2)) tanh(v / w)``.
    Both satisfy ``v f(v) >= 0`` since ``b, F_c >= 0``, ``r_s >= 1`` and ``v tanh(v / w) >= 0``.
    ``tanh`` may be replaced by an identical form (the simulator's :func:`~fjr_symbolic.sim.plant.tanh_exp`).
    """
    level = coulomb
    if spec.model is FrictionModel.STRIBECK:
        level = coulomb * (1 + (spec.breakaway_ratio - 1) * ca.exp(-(v / spec.stribeck_velocity) ** 2))
    return viscous * v + level * tanh(v / spec.coulomb_width)


def state_symbols(n: int) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """The state symbols ``q, dq, theta, dtheta`` of an n-joint model (SX columns)."""
    return (ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("theta", n), ca.SX.sym("dtheta", n))


def robot_parameters(robot: Robot, names: Sequence[str], symbolic: bool
                     ) -> tuple[ca.SX | float, dict[str, list[Any]], ca.SX, np.ndarray, tuple[str, ...]]:
    """Gravity and the per-joint fields ``names`` of a robot as the model's parameters.

    Returns ``(gravity, {name: one entry per joint}, params, param_values, param_names)``: with
    ``symbolic`` the entries are SX symbols ``<name>_<i>`` and ``params`` stacks them after
    ``gravity`` (``param_values`` their values); otherwise the entries are the robot's numbers
    and ``params`` is empty.
    """
    n = robot.n
    values = {k: robot.vector(k) for k in names}
    if not symbolic:
        return robot.gravity, {k: [float(x) for x in v] for k, v in values.items()}, ca.SX(0, 1), np.zeros(0), ()
    syms = {k: ca.vertcat(*(ca.SX.sym(f"{k}_{i + 1}") for i in range(n))) for k in names}
    grav = ca.SX.sym("gravity")
    return (grav, {k: [syms[k][i] for i in range(n)] for k in names}, ca.vertcat(grav, *syms.values()),
            np.concatenate([[robot.gravity], *values.values()]),
            ("gravity", *(f"{k}_{i + 1}" for k in names for i in range(n))))


