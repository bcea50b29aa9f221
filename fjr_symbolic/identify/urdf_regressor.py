"""The identification regressor of a URDF-backed chain: Pinocchio's link regressor beside the drive columns.

The link side of (1), ``M(q) q'' + C(q, q') q' + g(q)``, is linear in the ten standard inertial
parameters of each moving body ``k`` (the child link of joint k with every link rigidly
attached to it in the chain URDF of :mod:`fjr_symbolic.robot.urdf`: fixed joints and locked
joints)::

    link_mass_k                              m_k                      [kg]
    link_mx_k, link_my_k, link_mz_k          m_k c_k                  [kg m]
    link_ixx_k, link_ixy_k, link_iyy_k,      I_k about joint k's origin [kg m^2]
    link_ixz_k, link_iyz_k, link_izz_k

all in the frame of joint k (the frame of its child link: URDF puts both at the same place),
``c_k`` the centre of mass and ``I_k = I_{c,k} + m_k (|c_k|^2 1 - c_k c_k^T)``.  The rows of
that regressor are Pinocchio's ``computeJointTorqueRegressor(model, data, q, v, a)`` (a maintained
library; its parameter order is ``Inertia.toDynamicParameters()``), evaluated numerically per
sample on the chain URDF with the robot file's gravity vector (about 3 us a sample: a 30 s log
at 1 kHz costs 0.1 s).  The drive columns (stiffness, motor inertia, the four friction
coefficients) are ``d e / d p`` of the drive terms of the URDF model itself,
``build_urdf_model(prior, symbolic=True)``: the spring ``K (theta - q)``, ``J theta''`` and the
friction law with its fixed width w.  Stacked as for a planar chain,

.. math::

    e_{link} = Y_{rb}(q, \\dot q, \\ddot q)\\,\\pi_{rb} + \\tau_{fl}(\\dot q) - K(\\theta - q) = 0, \\qquad
    e_{motor} = J\\ddot\\theta + \\tau_{fm}(\\dot\\theta) + K(\\theta - q) = \\tau_m,

with ``pi`` kind-major (:data:`URDF_KINDS`, one entry per joint each).  The check of the whole
(:func:`fjr_symbolic.identify.parameters.regressor_residual`) compares ``Y pi`` with the residual
of adam's model of the same robot (M, C, g from adam, not Pinocchio) at random states.

Gravity and A1.  ``U_g(q) = P(q) pi`` with Pinocchio's potential-energy regressor P: the
coefficients of U_g as a trigonometric polynomial (:func:`fjr_symbolic.model.trig_bound`) are
a linear map of pi, ``d = D pi`` (:meth:`UrdfRegressor.potential_coefficients`), which makes the
A1 bound of the model a convex function of the inertial parameters
(:mod:`fjr_symbolic.identify.consistency`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.identify.regressor import evaluate_samples
from fjr_symbolic.model import DRIVE_PARAM_FIELDS, build_urdf_model
from fjr_symbolic.robot import UrdfRobotDescription

URDF_LINK_KINDS = ("link_mass", "link_mx", "link_my", "link_mz", "link_ixx", "link_ixy", "link_iyy", "link_ixz",
                   "link_iyz", "link_izz")
"""The ten inertial parameters of a body, in the order of Pinocchio's ``Inertia.toDynamicParameters()``."""
URDF_KINDS = URDF_LINK_KINDS + DRIVE_PARAM_FIELDS
"""Lumped parameter kinds of a URDF chain, each with one entry per joint, in this order (kind-major)."""
URDF_UNITS = {"link_mass": "kg", **{k: "kg m" for k in ("link_mx", "link_my", "link_mz")},
              **{k: "kg m^2" for k in URDF_LINK_KINDS[4:]}}
"""Units of the inertial kinds (the drive kinds as for a planar chain)."""


def urdf_parameter_names(n: int) -> tuple[str, ...]:
    """Names of the lumped vector pi of a URDF chain: ``<kind>_<joint>``, kind-major (:data:`URDF_KINDS`)."""
    return tuple(f"{k}_{i + 1}" for k in URDF_KINDS for i in range(n))


def body_columns(n: int, k: int) -> list[int]:
    """Indices into pi of the ten inertial parameters of body k (0-based), Pinocchio's order."""
    return [c * n + k for c in range(len(URDF_LINK_KINDS))]


def pinocchio_chain(robot: UrdfRobotDescription) -> tuple[Any, Any]:
    """Pinocchio's model and data of the robot's chain URDF, with the robot file's gravity.

    Continuous joints become revolute ones (Pinocchio would give them the configuration
    (cos q, sin q)); the joints must be the robot's, base to tip.
    """
    import pinocchio as pin

    root = ET.fromstring(robot.chain_urdf)
    for joint in root.findall("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
    model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    model.gravity.linear = np.asarray(robot.gravity_vector, dtype=float)
    names = tuple(model.names[i] for i in range(1, model.njoints))
    if names != robot.joint_names or model.nq != robot.n:  # pragma: no cover - the chain URDF guarantees it
        raise FJRInputError(robot.source, "urdf", f"Pinocchio reads the joints {names}, the robot has "
                            f"{robot.joint_names}")
    return model, model.createData()


def joint_axes(robot: UrdfRobotDescription) -> np.ndarray:
    """The unit axis of each actuated joint in the base frame at q = 0, (n, 3)."""
    import pinocchio as pin

    model, data = pinocchio_chain(robot)
    pin.forwardKinematics(model, data, np.zeros(model.nq))
    root = ET.fromstring(robot.chain_urdf)
    local = {}
    for joint in root.findall("joint"):
        axis = joint.find("axis")
        local[str(joint.get("name"))] = np.array([float(x) for x in (axis.get("xyz", "1 0 0") if axis is not None
                                                                     else "1 0 0").split()])
    return np.array([data.oMi[i].rotation @ local[name] for i, name in enumerate(robot.joint_names, start=1)])


def body_parameters(robot: UrdfRobotDescription) -> np.ndarray:
    """The inertial parameters of each moving body, (n, 10) in Pinocchio's order (joint frames)."""
    model, _ = pinocchio_chain(robot)
    return np.array([np.asarray(model.inertias[i].toDynamicParameters()).ravel() for i in range(1, model.njoints)])


def urdf_lumped_parameters(robot: UrdfRobotDescription) -> np.ndarray:
    """The lumped vector pi of a URDF-backed robot (order :func:`urdf_parameter_names`), from Pinocchio."""
    bodies = body_parameters(robot)
    return np.concatenate([bodies.T.ravel(), *(robot.vector(k) for k in DRIVE_PARAM_FIELDS)])


def urdf_parameter_scale(robot: UrdfRobotDescription) -> np.ndarray:
    """A typical size of every lumped parameter of the prior (units of each), for scaling.

    Body k: its mass m_k, ``m_k L_k`` for the first moments and ``m_k L_k^2`` for the
    inertias, with ``L_k = sqrt(tr(I_k) / (2 m_k))`` the radius of gyration about the joint's
    origin; drives: the prior's values, frictions at least 1e-3 of the largest spring torque
    over 0.1 rad (per rad/s for the viscous ones).
    """
    n = robot.n
    bodies = body_parameters(robot)
    scale = np.zeros(len(URDF_KINDS) * n)
    for k in range(n):
        m = max(float(bodies[k, 0]), 1e-6)
        trace = float(bodies[k, 4] + bodies[k, 6] + bodies[k, 9])
        length = max(math.sqrt(max(trace, 0.0) / (2 * m)), 1e-3)
        scale[body_columns(n, k)] = [m] + [m * length] * 3 + [m * length ** 2] * 6
    drive = {k: robot.vector(k) for k in DRIVE_PARAM_FIELDS}
    floor = 1e-3 * 0.1 * float(np.max(drive["stiffness"]))
    for c, kind in enumerate(DRIVE_PARAM_FIELDS):
        values = np.abs(drive[kind])
        if kind not in ("stiffness", "motor_inertia"):
            values = np.maximum(values, floor)
        start = (len(URDF_LINK_KINDS) + c) * n
        scale[start:start + n] = values
    return scale


@dataclass(frozen=True, eq=False)
class UrdfRegressor:
    """The regressor of the stacked equations (1) of a URDF chain, linear in the lumped parameters.

    Same interface as the planar :class:`~fjr_symbolic.identify.regressor.Regressor`: rows
    ``0..n-1`` link equations (right-hand side 0), ``n..2n-1`` motor equations (tau_m).
    """

    robot: UrdfRobotDescription
    """The prior: its chain's geometry (the inertials of its URDF do not enter Y)."""
    names: tuple[str, ...]
    """Names of the p lumped parameters (:func:`urdf_parameter_names`)."""
    scale: np.ndarray
    """A typical size of each parameter (:func:`urdf_parameter_scale`)."""
    drive_fn: ca.Function
    """``fjr_drive_regressor(q, dq, ddq, theta, dtheta, ddtheta) -> Yd`` (2 n x 6 n): the drive columns."""
    coulomb: tuple[int, ...] = ()
    """Indices of the Coulomb columns (``tanh(v / w)``)."""
    _cache: dict = field(default_factory=dict, repr=False)
    """Pinocchio's model and data, maps of ``drive_fn`` by N, the potential coefficients."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

    @property
    def p(self) -> int:
        """Number of lumped parameters (16 n)."""
        return len(self.names)

    def _pinocchio(self) -> tuple[Any, Any]:
        if "pin" not in self._cache:
            self._cache["pin"] = pinocchio_chain(self.robot)
        return self._cache["pin"]

    def evaluate(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, theta: np.ndarray,
                 dtheta: np.ndarray, ddtheta: np.ndarray, coulomb_only: bool = False) -> np.ndarray:
        """Y at N samples (inputs shaped (n, N)) as an array (N, 2 n, p) (or only the Coulomb columns)."""
        import pinocchio as pin

        n = self.n
        states = tuple(np.asarray(x, dtype=float) for x in (q, dq, ddq, theta, dtheta, ddtheta))
        N = states[0].shape[1]
        drives = evaluate_samples(self.drive_fn, states, self._cache)
        nl = len(URDF_LINK_KINDS) * n
        if coulomb_only:
            return drives[:, :, [j - nl for j in self.coulomb]]
        Y = np.zeros((N, 2 * n, self.p))
        Y[:, :, nl:] = drives
        model, data = self._pinocchio()
        perm = np.array([c * n + k for k in range(n) for c in range(len(URDF_LINK_KINDS))])  # body-major -> kind-major
        block = np.empty((N, n, nl))
        qs, vs, acc = (np.ascontiguousarray(x.T) for x in states[:3])
        for s in range(N):
            block[s] = pin.computeJointTorqueRegressor(model, data, qs[s], vs[s], acc[s])
        Y[:, :n, perm] = block
        return Y

    def potential_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """``(D, A)``: ``U_g(q) = sum_a (D pi)_a exp(i a . q)`` over ``a in {-1, 0, 1}^n`` (D complex, (3^n, p))
        and the frequency vectors ``A`` ((n, 3^n)), from Pinocchio's potential-energy regressor on the
        grid ``q_j in {0, 2 pi/3, 4 pi/3}`` (an n-dimensional DFT, as :func:`fjr_symbolic.model.trig_bound`)."""
        if "potential" not in self._cache:
            import pinocchio as pin

            n = self.n
            model, data = self._pinocchio()
            nodes = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
            grid = np.array(np.meshgrid(*([nodes] * n), indexing="ij")).reshape(n, -1)
            P = np.array([np.asarray(pin.computePotentialEnergyRegressor(model, data, grid[:, s])).ravel()
                          for s in range(grid.shape[1])])                       # (3^n, 10 n) body-major
            coef = np.fft.fftn(P.reshape((3,) * n + (P.shape[1],)), axes=tuple(range(n))) / 3 ** n
            D = np.zeros((3 ** n, self.p), dtype=complex)
            perm = np.array([c * n + k for k in range(n) for c in range(len(URDF_LINK_KINDS))])
            D[:, perm] = coef.reshape(3 ** n, -1)
            freq = np.array([0.0, 1.0, -1.0])
            A = np.array(np.meshgrid(*([freq] * n), indexing="ij")).reshape(n, -1)
            self._cache["potential"] = (D, A)
        return self._cache["potential"]


def build_urdf_regressor(prior: UrdfRobotDescription) -> UrdfRegressor:
    """The regressor of ``prior``'s chain (module docstring); its drive columns from ``build_urdf_model``."""
    model = build_urdf_model(prior, symbolic=True)
    n = model.n
    names = urdf_parameter_names(n)
    drive = model.params[1:]                      # after gravity: DRIVE_PARAM_FIELDS kind-major
    ddq, ddtheta = ca.SX.sym("ddq", n), ca.SX.sym("ddtheta", n)
    e_link = model.tau_fl - model.tau_c(model.phi)
    e_motor = model.J * ddtheta + model.tau_fm + model.tau_c(model.phi)
    Yd = ca.jacobian(ca.vertcat(e_link, e_motor), drive)
    # e is linear in the drive parameters: Y does not depend on them
    Yd = ca.substitute([Yd], [drive], [ca.SX.ones(drive.numel())])[0]
    inputs = {"q": model.q, "dq": model.dq, "ddq": ddq, "theta": model.theta, "dtheta": model.dtheta,
              "ddtheta": ddtheta}
    fn = named_function("fjr_drive_regressor", inputs, {"Yd": ca.densify(Yd)}, cse=True)
    coulomb = tuple(j for j, name in enumerate(names) if "_coulomb_" in name)
    return UrdfRegressor(robot=prior, names=names, scale=urdf_parameter_scale(prior), drive_fn=fn, coulomb=coulomb)
