"""The lumped parameters of either kind of robot: one face over the planar and the URDF regressor.

=========================  ==========================================  =========================
                           planar chain (:mod:`.regressor`)            URDF chain (:mod:`.urdf_regressor`)
=========================  ==========================================  =========================
link parameters per joint  m, h = m lc, Izz (3)                        m, m c, I about the joint (10)
drive parameters           K, J, motor and link viscous and Coulomb    the same (6)
link side of Y             ``d e / d pi`` of ``build_model`` (CasADi)  Pinocchio's joint-torque regressor
=========================  ==========================================  =========================

Everything downstream (base parameters, the fit, the excitation design, the report) works on
``Y`` through :data:`AnyRegressor` and on ``pi`` through the functions here.
:func:`regressor_residual` checks a regressor against the robot's own model (1).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from fjr_symbolic.functions import named_function
from fjr_symbolic.identify.regressor import (
    UNITS,
    Regressor,
    build_planar_regressor,
    planar_lumped_parameters,
    planar_robot_from_lumped,
    random_states,
)
from fjr_symbolic.identify.urdf_file import urdf_robot_from_lumped
from fjr_symbolic.identify.urdf_regressor import (
    URDF_UNITS,
    UrdfRegressor,
    build_urdf_regressor,
    urdf_lumped_parameters,
)
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import Robot, RobotDescription

AnyRegressor = Regressor | UrdfRegressor
"""The regressor of a planar or of a URDF chain (same interface: ``n``, ``names``, ``p``, ``scale``,
``coulomb``, ``evaluate``)."""


def build_regressor(prior: Robot) -> AnyRegressor:
    """The regressor of ``prior``'s arm: planar (:func:`~.regressor.build_planar_regressor`) or URDF
    (:func:`~.urdf_regressor.build_urdf_regressor`)."""
    if isinstance(prior, RobotDescription):
        return build_planar_regressor(prior)
    return build_urdf_regressor(prior)


def lumped_parameters(robot: Robot) -> np.ndarray:
    """The lumped vector pi of a robot (order of its regressor's ``names``)."""
    if isinstance(robot, RobotDescription):
        return planar_lumped_parameters(robot)
    return urdf_lumped_parameters(robot)


def robot_from_lumped(prior: Robot, pi: np.ndarray, name: str | None = None, source: str = "<identified>") -> Robot:
    """The robot with the lumped parameters ``pi`` and the prior's measured fields (validated when built).

    Raises
    ------
    FJRInputError
        If ``pi`` is not a valid robot of the prior's kind.
    """
    if isinstance(prior, RobotDescription):
        return planar_robot_from_lumped(prior, pi, name, source)
    return urdf_robot_from_lumped(prior, pi, name, source)


def parameter_unit(name: str) -> str:
    """Unit of a lumped parameter ``<kind>_<joint>``."""
    kind = name.rsplit("_", 1)[0]
    return UNITS.get(kind) or URDF_UNITS[kind]


def regressor_residual(reg: AnyRegressor, robot: Robot, samples: int = 50, seed: int = 0) -> float:
    """Largest ``|Y pi - e| / max(1, |e|)`` at seeded random states, ``pi`` the robot's lumped vector and
    ``e`` the residuals of (1) of ``build_model(robot)`` (for a URDF chain adam's M, C, g: another library
    than the regressor's Pinocchio).

    .. math::

        e = \\begin{pmatrix} M(q)\\ddot q + C(q,\\dot q)\\dot q + g(q) + \\tau_{fl} - K(\\theta - q) \\\\
            J\\ddot\\theta + \\tau_{fm} + K(\\theta - q) \\end{pmatrix}
    """
    model = build_model(robot)
    n = model.n
    ddq, ddth = ca.SX.sym("ddq", n), ca.SX.sym("ddtheta", n)
    link = ca.mtimes(model.M, ddq) + ca.mtimes(model.C, model.dq) + model.g + model.tau_fl - model.tau_c(model.phi)
    motor = model.J * ddth + model.tau_fm + model.tau_c(model.phi)
    f = named_function("fjr_model_residual", {"q": model.q, "dq": model.dq, "ddq": ddq, "theta": model.theta,
                                              "dtheta": model.dtheta, "ddtheta": ddth}, {"e": ca.vertcat(link, motor)})
    states = random_states(n, samples, np.random.default_rng(seed))
    e = np.array(f.map(samples)(*states)).T
    Y = reg.evaluate(*states)
    pred = np.einsum("kij,j->ki", Y, lumped_parameters(robot))
    return float(np.max(np.abs(pred - e) / np.maximum(1.0, np.abs(e))))
