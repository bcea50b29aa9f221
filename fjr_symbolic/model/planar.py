"""The plant (1) of a planar chain: M from the link kinematics, U_g in closed form, any n."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import casadi as ca

from fjr_symbolic.model.plant import FJRModel, coriolis_matrix, friction_torque, robot_parameters, state_symbols
from fjr_symbolic.robot import RobotDescription

PLANAR_PARAM_FIELDS = ("link_mass", "link_length", "link_com", "link_inertia", "stiffness", "motor_inertia",
                       "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")
"""Per-joint parameters of ``build_planar_model(robot, symbolic=True).params`` after ``gravity``."""


def planar_gravity_coefficients(gravity: Any, mass: Sequence[Any], length: Sequence[Any],
                                com: Sequence[Any]) -> list[Any]:
    """``c_k = gravity (m_k lc_k + l_k sum_{j > k} m_j)`` of a planar chain, with
    ``U_g(q) = -sum_k c_k cos(sum_{j <= k} q_j)`` [Nm], for numbers or SX alike (the closed form
    that the simulator's fast plant and verify's hand-derived reference both use)."""
    n = len(mass)
    return [gravity * (mass[k] * com[k] + length[k] * sum(mass[k + 1:], 0 * gravity)) for k in range(n)]


def build_planar_model(robot: RobotDescription, symbolic: bool = False,
                       coulomb_width: float | None = None) -> FJRModel:
    """Build the symbolic plant (1) of a planar chain of flexible joints.

    M from the link kinematics (absolute angles, ``q = 0`` hanging down), C by the
    Christoffel symbols of M, g by AD of U_g (4), J_g (5).

    Parameters
    ----------
    robot : RobotDescription
        The validated planar description.
    symbolic : bool
        Keep every physical parameter as an SX symbol (``model.params``), for exact
        symbolic proofs; numeric values are in ``model.param_values``.
    coulomb_width : float, optional
        Width w of the smooth Coulomb model ``F_c tanh(v / w)`` [rad/s]; default the
        robot file's ``coulomb_width`` (``robot.friction``).

    Returns
    -------
    FJRModel
    """
    spec = robot.friction if coulomb_width is None else dataclasses.replace(robot.friction, coulomb_width=coulomb_width)
    n = robot.n
    q, dq, theta, dtheta = state_symbols(n)
    grav, p, params, param_values, param_names = robot_parameters(robot, PLANAR_PARAM_FIELDS, symbolic)

    # Planar kinematics: absolute angles s_k, q = 0 hanging down, y up.
    s = [sum(q[j] for j in range(k + 1)) for k in range(n)]
    joint_x, joint_y = ca.SX(0), ca.SX(0)
    M = ca.SX.zeros(n, n)
    U_g = ca.SX(0)
    for k in range(n):
        x_c = joint_x + p["link_com"][k] * ca.sin(s[k])
        y_c = joint_y - p["link_com"][k] * ca.cos(s[k])
        jac = ca.jacobian(ca.vertcat(x_c, y_c), q)
        u = ca.jacobian(s[k], q)
        M = M + p["link_mass"][k] * ca.mtimes(jac.T, jac) + p["link_inertia"][k] * ca.mtimes(u.T, u)
        U_g = U_g + p["link_mass"][k] * grav * y_c
        joint_x = joint_x + p["link_length"][k] * ca.sin(s[k])
        joint_y = joint_y - p["link_length"][k] * ca.cos(s[k])
    M = ca.simplify(M)
    g = ca.gradient(U_g, q)
    vec = lambda key: ca.vertcat(*p[key])  # noqa: E731
    return FJRModel(
        name=robot.name, q=q, dq=dq, theta=theta, dtheta=dtheta, M=M,
        C=coriolis_matrix(M, q, dq), U_g=U_g, g=g, J_g=ca.jacobian(g, q),
        K=vec("stiffness"), J=vec("motor_inertia"),
        tau_fl=friction_torque(dq, vec("link_viscous"), vec("link_coulomb"), spec),
        tau_fm=friction_torque(dtheta, vec("motor_viscous"), vec("motor_coulomb"), spec),
        torque_limit=robot.vector("torque_limit"), sensors=robot.sensors, gear_ratio=robot.vector("gear_ratio"),
        jg_bound=robot.gravity_hessian_bound(), jg_bound_method="vertex",
        coulomb_width=spec.coulomb_width, friction=spec, params=params, param_values=param_values,
        param_names=param_names)


