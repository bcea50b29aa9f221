"""The plant (1) of a URDF-backed chain: M(q) and U_g(q) from adam (CasADi), A1 by a trigonometric bound.

The kinematics and inertias come from a maintained library, ``adam-robotics`` (its CasADi
backend, pinned in the ``urdf`` extra), not from code written here: M(q) is the joint
block of adam's composite-rigid-body mass matrix with the base fixed at the identity, and
``U_g(q) = -m_total g . p_com(q)`` with adam's total mass and centre of mass; g and J_g
follow by AD as for every model (4), (5).  (adam 0.5.0 builds a 12 x 1 motion subspace for
a prismatic joint, so it fails on any URDF that has one, e.g. the Panda's fingers; the
chain URDF of :mod:`fjr_symbolic.robot.urdf` locks such joints as fixed, which avoids it.)
Pinocchio's numeric ``crba``/``computeGeneralizedGravity`` is the independent check
(tests/model/test_urdf.py).

Assumption A1 (7) needs ``zeta_2 = max_q ||J_g(q)||``.  For a chain of revolute joints each
link's centre of mass is ``T_1(q_1) ... T_k(q_k) p``, affine in ``(cos q_j, sin q_j)`` for
every j, so U_g is a trigonometric polynomial of degree at most one in each joint:
``U_g(q) = sum_{a in {-1,0,1}^n} d_a exp(i a . q)``.  Its coefficients are exact from the
``3^n`` values of U_g on the grid ``q_j in {0, 2 pi/3, 4 pi/3}`` (an n-dimensional DFT), and
``|d^2 U_g / dq_i dq_j| <= B_ij = sum_a |d_a| |a_i| |a_j|`` for every q, so
``||J_g(q)||_2 <= || |J_g(q)| ||_2 <= ||B||_2`` (Perron-Frobenius).  The reconstruction is
checked at random q (a non-polynomial U_g is refused) and B is padded for rounding.  The
largest ``||J_g||`` at seeded random q is reported beside it as a lower bound.
"""

from __future__ import annotations

import contextlib
import io
import math

import casadi as ca
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.model.plant import FJRModel, coriolis_matrix, friction_torque, robot_parameters, state_symbols
from fjr_symbolic.robot import FrictionSpec, UrdfRobotDescription

DRIVE_PARAM_FIELDS = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")
"""Per-joint parameters of ``build_urdf_model(robot, symbolic=True).params`` after ``gravity``."""
A1_SAMPLES = 4000
"""Seeded random q for the positive-definiteness check of M and the sampled lower bound of zeta_2."""
TRIG_GRID_MAX_JOINTS = 12
"""Largest n for the 3^n-point trigonometric bound (531441 evaluations of U_g)."""


def adam_expressions(robot: UrdfRobotDescription, q: ca.SX) -> tuple[ca.SX, ca.SX]:
    """M(q) [kg m^2] and the unit-gravity potential ``-m_total d . p_com(q)`` [kg m] from adam.

    ``d`` is the unit gravity direction in the base frame (zero for zero gravity), so
    ``U_g = |gravity| * second output``.
    """
    try:
        from adam.casadi import KinDynComputations
    except ImportError:  # pragma: no cover - the urdf extra is part of the test extra
        raise FJRInputError(robot.source, "urdf", "needs adam-robotics (pip install 'fjr-workbench[urdf]')") from None
    grav = np.asarray(robot.gravity_vector, dtype=float)
    direction = grav / robot.gravity if robot.gravity > 0 else np.zeros(3)
    with contextlib.redirect_stdout(io.StringIO()):  # adam prints its joint list
        kin = KinDynComputations(robot.chain_urdf, list(robot.joint_names), gravity=np.r_[grav, 0.0, 0.0, 0.0])
    base = ca.SX.eye(4)
    M = ca.SX(kin.mass_matrix(base, q))[6:, 6:]
    com = ca.SX(kin.CoM_position(base, q))
    mass = float(np.asarray(kin.get_total_mass()))
    return M, -mass * ca.dot(ca.SX(direction), com)


def coriolis_vector(robot: UrdfRobotDescription, q: ca.SX, dq: ca.SX) -> ca.SX:
    """``C(q, dq) dq`` [Nm] by adam's recursive Newton-Euler bias force (base fixed, no gravity).

    O(n) where the Christoffel product of :func:`fjr_symbolic.model.coriolis_matrix` costs
    n^3 derivatives of M (about 1,700 against 11,000 CasADi instructions for the Panda).
    """
    from adam.casadi import KinDynComputations

    with contextlib.redirect_stdout(io.StringIO()):
        kin = KinDynComputations(robot.chain_urdf, list(robot.joint_names), gravity=np.zeros(6))
    return ca.SX(kin.bias_force(ca.SX.eye(4), q, ca.SX.zeros(6), dq))[6:]


def trig_bound(u_fn: ca.Function, n: int, source: str, seed: int = 0) -> float:
    """Rigorous upper bound of ``max_q ||d^2 u / dq^2||_2`` for a degree-one-per-joint trig polynomial u.

    Parameters
    ----------
    u_fn : casadi.Function
        ``q (n) -> u (1)``.
    n : int
        Number of joints.
    source : str
        For the error message.

    Raises
    ------
    FJRInputError
        If u is not a trigonometric polynomial of degree one in each joint (then the
        bound would not hold), or n is above :data:`TRIG_GRID_MAX_JOINTS`.
    """
    if n > TRIG_GRID_MAX_JOINTS:
        raise FJRInputError(source, "joint", f"the A1 bound evaluates 3^n points; at most "
                            f"{TRIG_GRID_MAX_JOINTS} joints")
    nodes = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    grid = np.array(np.meshgrid(*([nodes] * n), indexing="ij")).reshape(n, -1)
    values = np.array(u_fn.map(grid.shape[1])(grid)).reshape((3,) * n)
    coef = np.fft.fftn(values) / 3 ** n          # u(q) = sum_k coef[k] exp(i k . q), index 2 is frequency -1
    freq = np.array([0.0, 1.0, -1.0])
    ks = np.array(np.meshgrid(*([freq] * n), indexing="ij")).reshape(n, -1)
    mag = np.abs(coef).ravel()
    rng = np.random.default_rng(seed)
    qs = rng.uniform(-np.pi, np.pi, (n, 64))
    recon = np.real(np.exp(1j * (ks.T @ qs)).T @ coef.ravel())
    exact = np.array(u_fn.map(qs.shape[1])(qs)).ravel()
    scale = float(mag.sum()) + 1e-300
    if np.max(np.abs(recon - exact)) > 1e-9 * scale:
        raise FJRInputError(source, "urdf", "U_g(q) is not a trigonometric polynomial of degree one per joint; "
                            "the A1 bound does not apply")
    absk = np.abs(ks)
    B = (absk * mag) @ absk.T
    pad = 1e-12 * scale * n * n           # rounding of the DFT and of the U_g values
    return float(np.linalg.eigvalsh(B)[-1] + pad)


def build_urdf_model(robot: UrdfRobotDescription, symbolic: bool = False,
                     coulomb_width: float | None = None) -> FJRModel:
    """Build the plant (1) of a URDF-backed chain of flexible joints.

    Parameters
    ----------
    robot : UrdfRobotDescription
        The validated description.
    symbolic : bool
        Keep the gravity magnitude and every drive parameter (:data:`DRIVE_PARAM_FIELDS`)
        as SX symbols (``model.params``); M(q) and the gravity direction stay numeric.
    coulomb_width : float, optional
        Width w of the smooth Coulomb model ``F_c tanh(v / w)`` [rad/s]; default
        :data:`fjr_symbolic.robot.COULOMB_WIDTH` (a URDF robot file uses the Coulomb model).

    Raises
    ------
    FJRInputError
        If M(q) is not positive definite at a sampled q (a joint moves no mass), or
        assumption A1 (7) fails against the trigonometric bound.
    """
    spec = FrictionSpec() if coulomb_width is None else FrictionSpec(coulomb_width=coulomb_width)
    n = robot.n
    q, dq, theta, dtheta = state_symbols(n)
    M, u_unit = adam_expressions(robot, q)
    grav, entries, params, param_values, param_names = robot_parameters(robot, DRIVE_PARAM_FIELDS, symbolic)
    p = {k: ca.SX(ca.vertcat(*v)) for k, v in entries.items()}
    U_g = grav * u_unit
    g = ca.gradient(U_g, q)
    u_fn = named_function("urdf_unit_potential", {"q": q}, {"u": u_unit})
    zeta = robot.gravity * trig_bound(u_fn, n, robot.source)
    lower = _check_samples(robot, q, M, robot.gravity * ca.hessian(u_unit, q)[0])
    K = robot.vector("stiffness")
    if not K.min() > zeta:
        softest = int(np.argmin(K)) + 1
        raise FJRInputError(robot.source, f"joint[{softest}].stiffness",
                            f"assumption A1 (7) fails: min K_i = {K.min():.6g} Nm/rad is not above the bound "
                            f"{zeta:.6g} Nm/rad on max_q ||J_g(q)|| (sampled: {lower:.6g} Nm/rad); stiffen the "
                            f"springs")
    return FJRModel(
        name=robot.name, q=q, dq=dq, theta=theta, dtheta=dtheta, M=M, C=coriolis_matrix(M, q, dq),
        U_g=U_g, g=g, J_g=ca.jacobian(g, q), K=p["stiffness"], J=p["motor_inertia"],
        tau_fl=friction_torque(dq, p["link_viscous"], p["link_coulomb"], spec),
        tau_fm=friction_torque(dtheta, p["motor_viscous"], p["motor_coulomb"], spec),
        torque_limit=robot.vector("torque_limit"), sensors=robot.sensors, gear_ratio=robot.vector("gear_ratio"),
        jg_bound=zeta, jg_bound_method="trig", jg_sampled=lower, coulomb_width=spec.coulomb_width, friction=spec,
        params=params, param_values=param_values, param_names=param_names)


def _check_samples(robot: UrdfRobotDescription, q: ca.SX, M: ca.SX, J_g: ca.SX, seed: int = 0) -> float:
    """M positive definite at seeded random q; the largest ||J_g(q)|| there [Nm/rad]."""
    fn = named_function("urdf_samples", {"q": q}, {"M": M, "J_g": J_g})
    qs = np.random.default_rng(seed).uniform(-np.pi, np.pi, (robot.n, A1_SAMPLES))
    out = fn.map(A1_SAMPLES)(qs)
    n = robot.n
    Ms = np.array(out[0]).reshape(n, A1_SAMPLES, n).transpose(1, 0, 2)
    Js = np.array(out[1]).reshape(n, A1_SAMPLES, n).transpose(1, 0, 2)
    eig = np.linalg.eigvalsh(Ms)
    bad = np.flatnonzero(~(eig[:, 0] > 1e-12 * np.maximum(1.0, eig[:, -1])))
    if bad.size:
        raise FJRInputError(robot.source, "urdf", f"M(q) of the chain {robot.base_link} .. {robot.tip_link} is not "
                            f"positive definite at q = {np.round(qs[:, bad[0]], 4).tolist()} (does every joint "
                            f"move some mass or inertia?)")
    lower = float(np.max(np.abs(np.linalg.eigvalsh(Js))))
    return lower if math.isfinite(lower) else math.inf
