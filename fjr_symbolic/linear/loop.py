"""The closed loop of plant (1) and a control law, to first order: its symbolic part.

:func:`build_loop` writes one named CasADi Function (``fjr_linear_loop``) of the unknowns
``y = (q, theta[, z][, q_bar])`` at rest (``q' = theta' = 0``), the set point, the gains
vector (:func:`fjr_symbolic.laws.gain_names` layout), the plant parameters and dt, with
the outputs

* ``residual`` and its Jacobian ``dresidual`` -- the equilibrium equations

  .. math::

      \\tau_c(\\theta - q) - g(q) = 0, \\qquad \\tau(y) - \\tau_c(\\theta - q) = 0, \\qquad
      \\dot z(y) = 0, \\qquad g_c(\\bar q) - \\tau_{c,c}(\\theta - \\bar q) = 0 \\quad (9)

  (plant (1) at rest, the law's state at rest, and the controller's static equation (9)
  whose solution is the converged Newton iterate (11));
* ``M``, ``F_x``, ``J`` -- plant (1) linearised in ``x = (q, theta, q', theta')``:
  ``M q'' = F_l``, ``J theta'' = F_m`` with ``F_x = d(F_l, F_m)/dx``, so that
  ``x' = A x + B tau_m`` with ``A = [[0, I], [M^{-1} dF_l/dx], [J^{-1} dF_m/dx]]`` and
  ``B = [0; J^{-1}]`` (the forces vanish at the equilibrium, so ``d(M^{-1} F_l) = M^{-1} dF_l``
  there);
* ``T_x``, ``T_z``, ``Z_x``, ``Z_z`` -- the law's torque and state rate per measured state
  ``(q, theta, q', theta')`` and per law state ``z``.  The law reads q_bar(theta) of the
  controller's model; by the implicit-function theorem on (9),
  ``d q_bar / d theta = J_qbar = J_t(q_bar)^{-1} J_c`` (14), so
  ``T_x = dtau/dx + dtau/dq_bar J_qbar`` on the theta columns (the same for ``Z_x``).
  A converged Newton iteration has the same derivative (the Newton map's derivative in its
  warm start vanishes at the root), so the simulator's warm-start states carry eigenvalue 0
  and are left out;
* ``tau`` -- the law's torque [Nm] and ``viscous`` -- the friction coefficients used.

Friction is linearised **viscous only**: the slope of ``tau_fl``, ``tau_fm`` at a speed far
outside the Coulomb and Stribeck transitions, ``|v| = 50 max(w, v_s)`` (where the tanh term's
slope is below 1e-40 F_c / w and the Stribeck term's below exp(-2500)).  Coulomb's slope
``F_c / w`` at rest is the smoothing of a discontinuity, not a damper, and is not counted.

The controller reads the nominal model ``controller`` (numeric), the plant is ``plant``
(symbolic parameters ``plant.params`` -- order :func:`fjr_symbolic.model.parameter_names`
for ``build_model(robot, symbolic=True)`` -- or a numeric model with none).  The law is a
:class:`~fjr_symbolic.laws.LawName` or any expression builder of the signature
:data:`fjr_symbolic.laws.common.LawExpr` (verify injects broken ones), reading the gains of
a layout law.  z is a state only when the torque depends on it (not for EGC (52)), q_bar
only when the law reads it (the proxy laws).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fjr_symbolic.energy import J_qbar, static_residual, theta_d
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import (
    Design,
    LawLike,
    LawSignals,
    LawSpec,
    ProxyScheme,
    gain_sizes,
    law_spec,
    param_sizes,
    split_params,
)
from fjr_symbolic.laws.common import LawExpr
from fjr_symbolic.linear.lqr import law_parameters
from fjr_symbolic.linear.plant import plant_forces
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import Robot

LOOP_OUTPUTS = ("residual", "dresidual", "M", "F_x", "J", "T_x", "T_z", "Z_x", "Z_z", "tau", "viscous")
"""Outputs of the loop Function, in order (module docstring)."""


@dataclass(frozen=True, eq=False)
class LinearLoop:
    """A law on a plant, to first order at rest: the Functions that :func:`~fjr_symbolic.linear.linearise` evaluates."""

    n: int
    """Joints [-]."""
    law_state: bool
    """Whether the law state z is a state of the loop (the torque depends on it) [-]."""
    uses_qbar: bool
    """Whether the law reads q_bar (then (9) is one of the equilibrium equations) [-]."""
    gain_size: int
    """Length of the gains vector [-] (:func:`fjr_symbolic.laws.gain_names`)."""
    plant_size: int
    """Length of the plant parameter vector (0 for a numeric plant) [-]."""
    fn: ca.Function
    """``fjr_linear_loop``: inputs ``y, qd, gains, plant, dt``, outputs :data:`LOOP_OUTPUTS`."""
    start: ca.Function
    """``fjr_linear_start``: ``qd, plant -> theta_d`` (51) of the plant [rad], where the search starts."""
    design: Callable[[np.ndarray, np.ndarray, float], np.ndarray] | None = None
    """``(gains (N, G), qd (N, n), dt) -> params (N, P)`` for a law with a design step (LQR), else ``None``:
    ``fn`` takes the parameters as its ``gains`` input."""

    @property
    def unknowns(self) -> int:
        """Length of y = (q, theta[, z][, q_bar]) [-]."""
        return (2 + self.law_state + self.uses_qbar) * self.n


def _law_expr(law: LawLike | LawExpr, layout: LawLike | None) -> tuple[LawExpr, LawSpec]:
    if callable(law) and not isinstance(law, (str, LawSpec)):
        if layout is None:
            raise ValueError("a law expression builder needs the layout law of its gains vector")
        return law, law_spec(layout)
    spec = law_spec(law)
    return spec.expr, law_spec(layout) if layout is not None else spec


def build_loop(controller: FJRModel, plant: FJRModel, law: LawLike | LawExpr,
               scheme: ProxyScheme = ProxyScheme.EXPLICIT, layout: LawLike | None = None) -> LinearLoop:
    """The closed loop's first-order pieces as CasADi Functions (module docstring).

    Parameters
    ----------
    controller : FJRModel
        The controller's model (numeric parameters): q_bar (9), J_qbar (14) and the law read it.
    plant : FJRModel
        The plant (1); its ``params`` (if any) are the ``plant`` input.
    law : LawSpec, LawName, str or LawExpr
        A law, or an expression builder ``law(model, signals, scheme) -> LawOutput``.
    scheme : ProxyScheme
        The proxy discretisation (the implicit one makes the law depend on dt).
    layout : LawSpec, LawName or str, optional
        The law whose gains-vector layout the builder reads (default: ``law`` itself).  A law with
        a design step (LQR) is linearised at its designed parameters
        (:func:`~fjr_symbolic.linear.law_parameters`, applied by :func:`~fjr_symbolic.linear.linearise`).

    Returns
    -------
    LinearLoop
    """
    expr, lay = _law_expr(law, layout)
    n = controller.n
    if plant.n != n:
        raise ValueError(f"the plant has {plant.n} joints, the controller {n}")
    gains = ca.SX.sym("gains", sum(param_sizes(lay, n).values()))
    # the measured signals are the controller's own state symbols (as verify's signals are)
    q, th, dq, dth = controller.q, controller.theta, controller.dq, controller.dtheta
    z, qbar, qd = (ca.SX.sym(k, n) for k in ("z", "qbar", "qd"))
    dt = ca.SX.sym("dt")
    out = expr(controller, LawSignals(q=q, theta=th, dq=dq, dtheta=dth, z=z, qbar=qbar, qd=qd, dt=dt,
                                      gains=split_params(lay, gains, n)), scheme)
    tau, zdot = ca.SX(out.tau), ca.SX(out.z_dot)
    law_state = bool(ca.depends_on(tau, z))
    uses_qbar = bool(ca.depends_on(ca.vertcat(tau, zdot), qbar))
    meas = ca.vertcat(q, th, dq, dth)
    chain = ca.horzcat(ca.SX.zeros(n, n), J_qbar(controller, qbar), ca.SX.zeros(n, 2 * n))  # d q_bar / d meas
    law_jac = [ca.jacobian(tau, meas) + ca.mtimes(ca.jacobian(tau, qbar), chain), ca.jacobian(tau, z),
               ca.jacobian(zdot, meas) + ca.mtimes(ca.jacobian(zdot, qbar), chain), ca.jacobian(zdot, z)]

    # plant (1) with viscous friction, in the plant's own state symbols: M q'' = F_l, J theta'' = F_m
    tau_m = ca.SX.sym("tau_m", n)
    x, f_link, f_motor, D_l, D_m = plant_forces(plant, tau_m)

    # the unknowns at rest, substituted everywhere
    yq, yth = ca.SX.sym("y_q", n), ca.SX.sym("y_theta", n)
    yz = ca.SX.sym("y_z", n) if law_state else ca.SX.zeros(n)
    yqbar = ca.SX.sym("y_qbar", n) if uses_qbar else ca.SX.zeros(n)
    y = ca.vertcat(yq, yth, *([yz] if law_state else []), *([yqbar] if uses_qbar else []))
    rest = ca.SX.zeros(n)
    tau_eq, zdot_eq, *law_jac_eq = _subst([tau, zdot, *law_jac], ca.vertcat(q, th, dq, dth, z, qbar),
                                          ca.vertcat(yq, yth, rest, rest, yz, yqbar))
    f_link_eq, f_motor_eq, F_x, M, J, D_l_eq, D_m_eq = _subst(
        [f_link, f_motor, ca.jacobian(ca.vertcat(f_link, f_motor), x), plant.M, plant.J, D_l, D_m],
        ca.vertcat(x, tau_m), ca.vertcat(yq, yth, rest, rest, tau_eq))
    res = [f_link_eq, f_motor_eq]
    if law_state:
        res.append(zdot_eq)
    if uses_qbar:
        res.append(static_residual(controller, yqbar, yth))
    residual = ca.vertcat(*res)
    inputs = {"y": y, "qd": qd, "gains": gains, "plant": plant.params, "dt": dt}
    outputs = dict(zip(LOOP_OUTPUTS, (residual, ca.jacobian(residual, y), M, F_x, J, *law_jac_eq, tau_eq,
                                      ca.vertcat(ca.diag(D_l_eq), ca.diag(D_m_eq)))))
    fn = named_function("fjr_linear_loop", inputs, outputs)
    start = named_function("fjr_linear_start", {"qd": qd, "plant": plant.params}, {"theta_d": theta_d(plant, qd)})
    design = None
    if lay.design is not Design.NONE:
        design = functools.partial(law_parameters, lay, controller)
    return LinearLoop(n=n, law_state=law_state, uses_qbar=uses_qbar, gain_size=sum(gain_sizes(lay, n).values()),
                      plant_size=int(plant.params.numel()), fn=fn, start=start, design=design)


def _subst(exprs: list, old: ca.SX, new: ca.SX) -> list:
    """``exprs`` with the symbols ``old`` replaced by ``new``, in one pass."""
    return list(ca.substitute([ca.SX(e) for e in exprs], [old], [new]))


@functools.lru_cache(maxsize=32)
def robot_loop(robot: Robot, law: LawLike, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LinearLoop:
    """The loop of ``law`` on a robot, built once per process: the nominal numeric model as the
    controller, ``build_model(robot, symbolic=True)`` as the plant (its parameter vector is an input)."""
    return build_loop(build_model(robot), build_model(robot, symbolic=True), law_spec(law), scheme)
