"""A planar chain of flexible joints: frozen, validated dataclasses and the TOML parser.

A planar robot file describes a serial arm of ``n`` flexible joints moving in a vertical
plane; joint angles are relative to the previous link, ``q = 0`` hangs straight down.
The schema (see the docs) is a contract: unknown keys are refused.  The drives, friction
law and encoders are the shared pieces of :mod:`fjr_symbolic.robot.drives`.

The description is only data.  :mod:`fjr_symbolic.model` turns it into the symbolic
plant (1); nothing here imports CasADi.

Assumption A1 (7) is checked when a description is built, with an exact certificate:
for a planar chain ``U_g(q) = -sum_k c_k cos(s_k)`` with ``s_k = q_1 + ... + q_k``, so
``J_g(q) = sum_k c_k cos(s_k) u_k u_k^T`` (``u_k`` = ones in the first ``k`` places).
``||J_g||_2`` is a convex function of the vector ``(cos s_1, ..., cos s_n)`` in the box
``[-1, 1]^n``, and every vertex of the box is reached by some ``q`` (``q -> s`` is a
bijection), so the largest ``||J_g(q)||`` over all ``q`` is the largest over the
``2^n`` vertices.  That number is ``zeta_2`` of (6).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fjr_symbolic.checks import API, is_number, take
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot.drives import (
    DRIVE_FIELDS,
    DRIVE_REQUIRED,
    MAX_JOINTS,
    DriveSpec,
    FrictionSpec,
    SensorSpec,
    check_values,
    parse_sensors,
    validate_drive,
    validate_sensors,
)


@dataclass(frozen=True)
class JointSpec:
    """One joint of a planar chain: its link (rigid body) and its elastic drive."""

    link_mass: float
    """Link mass [kg]."""
    link_length: float
    """Distance from this joint's axis to the next joint's axis [m]."""
    link_com: float
    """Distance from the joint axis to the link's centre of mass, along the link [m]."""
    link_inertia: float
    """Link inertia about its centre of mass, normal to the plane [kg m^2]."""
    drive: DriveSpec
    """The joint's spring, motor, friction and torque limit."""


@dataclass(frozen=True)
class RobotDescription:
    """A planar serial arm of flexible joints in a vertical plane, validated when built.

    Raises
    ------
    FJRInputError
        If any field is out of range or assumption A1 (7) fails.
    """

    name: str
    """Robot name (free text)."""
    gravity: float
    """Gravitational acceleration [m/s^2], acting in the plane, ``q = 0`` hangs down."""
    joints: tuple[JointSpec, ...]
    """Joints from base to tip."""
    sensors: SensorSpec | None = None
    """Encoder resolutions, or ``None`` for exact measurement."""
    friction: FrictionSpec = FrictionSpec()
    """Friction law and its smoothing (robot-file fields ``friction_model``, ``coulomb_width``, ...)."""
    source: str = field(default=API, compare=False)
    """Where the description came from (file path or ``"<api>"``), used in error messages."""

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def vector(self, name: str) -> np.ndarray:
        """Per-joint values of a :class:`JointSpec` or :class:`DriveSpec` field, shape (n,)."""
        if name in _JOINT_FIELDS:
            return np.array([getattr(j, name) for j in self.joints], dtype=float)
        return np.array([getattr(j.drive, name) for j in self.joints], dtype=float)

    def gravity_coefficients(self) -> np.ndarray:
        """``c_k`` with ``U_g(q) = -sum_k c_k cos(q_1 + ... + q_k)`` [Nm]."""
        m, lc, ll = self.vector("link_mass"), self.vector("link_com"), self.vector("link_length")
        outboard = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused by validation
            return self.gravity * (m * lc + ll * outboard)

    def gravity_hessian_bound(self) -> float:
        """``zeta_2 = max_q ||J_g(q)||_2`` of (6), exact (vertex enumeration, see module doc)."""
        return gravity_hessian_bound(self.gravity_coefficients())

    def a1_margin(self) -> float:
        """``min_i K_i - zeta_2`` [Nm/rad]; assumption A1 (7) holds iff it is positive."""
        return float(self.vector("stiffness").min() - self.gravity_hessian_bound())


_FRICTION_KEYS = ("friction_model", "coulomb_width", "breakaway_ratio", "stribeck_velocity")
_JOINT_FIELDS = ("link_mass", "link_length", "link_com", "link_inertia")


def gravity_hessian_bound(coefficients: np.ndarray) -> float:
    """Largest spectral norm of ``sum_k s_k c_k u_k u_k^T`` over signs ``s in {-1, 1}^n``.

    Parameters
    ----------
    coefficients : numpy.ndarray
        ``c_k`` of ``U_g = -sum_k c_k cos(q_1 + ... + q_k)`` [Nm].

    Returns
    -------
    float
        ``max_q ||J_g(q)||_2`` [Nm/rad] (exact for a planar chain).
    """
    c = np.asarray(coefficients, dtype=float)
    if not np.all(np.isfinite(c)):
        return math.inf
    n = c.size
    outer = [np.outer(u, u) for u in (np.r_[np.ones(k + 1), np.zeros(n - k - 1)] for k in range(n))]
    best = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=n):
        jg = sum(s * ck * uu for s, ck, uu in zip(signs, c, outer))
        best = max(best, float(np.max(np.abs(np.linalg.eigvalsh(jg)))))
    return best


def _validate(robot: RobotDescription) -> None:
    src = robot.source
    if not isinstance(robot.name, str) or not robot.name.strip():
        raise FJRInputError(src, "name", "must be a non-empty string")
    if not is_number(robot.gravity) or not math.isfinite(robot.gravity) or robot.gravity < 0:
        raise FJRInputError(src, "gravity", f"must be a finite number >= 0 m/s^2, got {robot.gravity!r}")
    if len(robot.joints) == 0:
        raise FJRInputError(src, "joint", "at least one [[joint]] table is required")
    if len(robot.joints) > MAX_JOINTS:
        raise FJRInputError(src, "joint", f"{len(robot.joints)} joints; at most {MAX_JOINTS} are supported "
                            f"(the exact A1 certificate enumerates 2^n sign patterns)")
    for i, joint in enumerate(robot.joints, start=1):
        check_values({k: getattr(joint, k) for k in _JOINT_FIELDS}, src, f"joint[{i}].")
        validate_drive(joint.drive, src, f"joint[{i}].")
        if joint.link_com > joint.link_length:
            raise FJRInputError(src, f"joint[{i}].link_com",
                                f"must lie in [0, link_length = {joint.link_length}] m, got {joint.link_com}")
    if robot.sensors is not None:
        validate_sensors(robot.sensors, robot.n, src)
    if not np.all(np.isfinite(robot.gravity_coefficients())):
        raise FJRInputError(src, "joint[*].link_mass", "the gravity torques m g l overflow (values too large)")
    margin = robot.a1_margin()
    if not margin > 0:
        softest = int(np.argmin(robot.vector("stiffness"))) + 1
        raise FJRInputError(
            src, f"joint[{softest}].stiffness",
            f"assumption A1 (7) fails: min K_i = {robot.vector('stiffness').min():.6g} Nm/rad is not above "
            f"max_q ||J_g(q)|| = {robot.gravity_hessian_bound():.6g} Nm/rad; stiffen the springs "
            f"or lighten the links")


def parse_robot(data: dict[str, Any], source: str = API) -> RobotDescription:
    """Build a :class:`RobotDescription` from the parsed TOML table.

    Parameters
    ----------
    data : dict
        The TOML document as a dict (schema in docs/guide/robot-file.md).
    source : str
        Name used in error messages (the file path).

    Raises
    ------
    FJRInputError
        Naming the source, the field and the reason.
    """
    # ``identification`` (the provenance table ``fjr identify`` writes) is accepted and ignored
    top = take(data, ("name", "gravity", "joint", "sensors", "identification", *_FRICTION_KEYS),
               ("name", "gravity", "joint"), source, "", word="field")
    if not isinstance(top["joint"], list) or not all(isinstance(j, dict) for j in top["joint"]):
        raise FJRInputError(source, "joint", "must be an array of tables ([[joint]])")
    joints = []
    for i, table in enumerate(top["joint"], start=1):
        prefix = f"joint[{i}]."
        raw = take(table, _JOINT_FIELDS + DRIVE_FIELDS, _JOINT_FIELDS + DRIVE_REQUIRED, source, prefix, word="field")
        for key, value in raw.items():
            if not is_number(value):
                raise FJRInputError(source, prefix + key, f"must be a number, got {type(value).__name__} {value!r}")
        drive = DriveSpec(**{k: float(raw[k]) for k in DRIVE_FIELDS if k in raw})
        joints.append(JointSpec(**{k: float(raw[k]) for k in _JOINT_FIELDS}, drive=drive))
    sensors = parse_sensors(top["sensors"], source) if "sensors" in top else None
    friction = FrictionSpec(**{("model" if k == "friction_model" else k): top[k]
                               for k in _FRICTION_KEYS if k in top}, source=source)
    return RobotDescription(name=top["name"], gravity=top["gravity"], joints=tuple(joints),
                            sensors=sensors, friction=friction, source=source)


