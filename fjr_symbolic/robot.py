"""Robot description: frozen, validated dataclasses and the TOML loader.

A robot file describes a planar serial arm of ``n`` flexible joints moving in a vertical
plane; joint angles are relative to the previous link, ``q = 0`` hangs straight down.
The schema (see the README) is a contract: unknown keys are refused.

The description is only data.  :mod:`fjr_symbolic.model` turns it into the symbolic
plant (1); nothing here imports CasADi.  A robot file with an ``urdf`` field describes a
chain of a URDF instead (:mod:`fjr_symbolic.robot_urdf`); :func:`load_robot` reads both.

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
from dataclasses import dataclass, field, fields
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fjr_symbolic.checks import enum_value, is_number, number, read_toml, take
from fjr_symbolic.errors import FJRInputError

if TYPE_CHECKING:
    from fjr_symbolic.robot_urdf import UrdfRobotDescription

_API = "<api>"


@dataclass(frozen=True)
class DriveSpec:
    """The elastic drive of one joint: spring, motor, friction, torque bound."""

    stiffness: float
    """K_i, joint spring stiffness [Nm/rad]."""
    motor_inertia: float
    """J_i, motor inertia reflected to the link side [kg m^2]."""
    motor_viscous: float = 0.0
    """Motor-side viscous friction coefficient [Nm s/rad]."""
    motor_coulomb: float = 0.0
    """Motor-side Coulomb friction level [Nm]."""
    link_viscous: float = 0.0
    """Link-side viscous friction coefficient [Nm s/rad]."""
    link_coulomb: float = 0.0
    """Link-side Coulomb friction level [Nm]."""
    torque_limit: float = math.inf
    """Bound on |tau_m| for this joint [Nm]; ``inf`` means unbounded."""


class FrictionModel(str, Enum):
    """Friction law of every drive (link and motor side), elementwise in the velocity v."""

    COULOMB = "coulomb"
    """Viscous plus smooth Coulomb: ``b v + F_c tanh(v / w)``."""
    STRIBECK = "stribeck"
    """Viscous plus smooth Stribeck: ``b v + F_c (1 + (r_s - 1) exp(-(v / v_s)^2)) tanh(v / w)``, a
    breakaway (static) torque ``F_s = r_s F_c`` near rest falling to ``F_c`` above ``v_s``."""


COULOMB_WIDTH = 0.01
"""Default velocity width w of the smooth Coulomb term ``tanh(v / w)`` [rad/s]."""


@dataclass(frozen=True)
class FrictionSpec:
    """How the drives' friction levels (``*_viscous``, ``*_coulomb``) become torques.

    Both models are dissipative (A2, (15)): ``v f(v) = b v^2 + level(v) v tanh(v / w) >= 0``
    with ``level(v) > 0``.  The width ``w`` only smooths the sign function; the
    linearisation (:mod:`fjr_symbolic.sim.linear`) removes the Coulomb terms, so the modes
    and the certificate do not depend on it.
    """

    model: FrictionModel = FrictionModel.COULOMB
    """Friction law (robot-file field ``friction_model``)."""
    coulomb_width: float = COULOMB_WIDTH
    """Velocity width w of the smooth sign ``tanh(v / w)`` [rad/s] (robot-file field ``coulomb_width``)."""
    breakaway_ratio: float = 1.5
    """Stribeck only: breakaway over Coulomb torque ``r_s = F_s / F_c`` [-], >= 1 (field ``breakaway_ratio``)."""
    stribeck_velocity: float = 0.05
    """Stribeck only: velocity ``v_s`` over which the breakaway torque falls to F_c [rad/s]
    (field ``stribeck_velocity``)."""
    source: str = field(default="<api>", compare=False, repr=False)
    """Where the values came from, for error messages."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", enum_value(FrictionModel, self.model, self.source, "friction_model"))
        for key, lo, lo_open, hi, unit in (("coulomb_width", 0.0, True, 10.0, "rad/s"),
                                           ("breakaway_ratio", 1.0, False, 100.0, ""),
                                           ("stribeck_velocity", 0.0, True, 100.0, "rad/s")):
            object.__setattr__(self, key, number(getattr(self, key), self.source, key, lo, lo_open, hi, unit))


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
class SensorSpec:
    """Encoder resolutions; absent in the file means exact measurement."""

    motor_counts_per_rev: tuple[int, ...]
    """Motor encoder counts per link-side revolution, one per joint [counts/rev]."""
    link_counts_per_rev: tuple[int, ...]
    """Link encoder counts per revolution, one per joint [counts/rev]."""
    velocity_filter: float = 0.0
    """Time constant of the firmware's first-order low-pass on the differenced velocities [s]
    (field ``velocity_filter``, optional, default 0 = raw differences)."""

    def resolution(self) -> tuple[np.ndarray, np.ndarray]:
        """Quantisation steps (motor, link) [rad/count]."""
        return (2 * np.pi / np.asarray(self.motor_counts_per_rev, dtype=float),
                2 * np.pi / np.asarray(self.link_counts_per_rev, dtype=float))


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
    source: str = field(default=_API, compare=False)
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


MAX_JOINTS = 12
"""Largest number of joints a robot file may have (the A1 certificate costs 2^n eigenvalue solves)."""
_FRICTION_KEYS = ("friction_model", "coulomb_width", "breakaway_ratio", "stribeck_velocity")
_JOINT_FIELDS = ("link_mass", "link_length", "link_com", "link_inertia")
_DRIVE_FIELDS = tuple(f.name for f in fields(DriveSpec))
_DRIVE_REQUIRED = ("stiffness", "motor_inertia")
_POSITIVE = ("link_mass", "link_length", "link_inertia", "stiffness", "motor_inertia")
_NONNEGATIVE = ("link_com", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")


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
        _check_values({k: getattr(joint, k) for k in _JOINT_FIELDS}, src, f"joint[{i}].")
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


def validate_sensors(sensors: SensorSpec, n: int, src: str) -> None:
    """Raise :class:`FJRInputError` unless both count lists have ``n`` positive integers."""
    for key in ("motor_counts_per_rev", "link_counts_per_rev"):
        counts = getattr(sensors, key)
        if len(counts) != n:
            raise FJRInputError(src, f"sensors.{key}", f"needs one entry per joint ({n}), got {len(counts)}")
        for c in counts:
            if isinstance(c, bool) or not isinstance(c, int) or c <= 0:
                raise FJRInputError(src, f"sensors.{key}", f"entries must be positive integers, got {c!r}")


def validate_drive(drive: DriveSpec, source: str, prefix: str) -> None:
    """Raise :class:`FJRInputError` (field ``prefix + name``) for an invalid drive value."""
    _check_values({k: getattr(drive, k) for k in _DRIVE_FIELDS}, source, prefix)


def _check_values(values: dict[str, Any], src: str, prefix: str) -> None:
    for key, value in values.items():
        where = prefix + key
        if not is_number(value) or math.isnan(value):
            raise FJRInputError(src, where, f"must be a number, got {value!r}")
        if key != "torque_limit" and not math.isfinite(value):
            raise FJRInputError(src, where, f"must be finite, got {value!r}")
        if key in _POSITIVE and value <= 0:
            raise FJRInputError(src, where, f"must be > 0, got {value!r}")
        if key in _NONNEGATIVE and value < 0:
            raise FJRInputError(src, where, f"must be >= 0, got {value!r}")
        if key == "torque_limit" and value <= 0:
            raise FJRInputError(src, where, f"must be > 0 (or omitted for unbounded), got {value!r}")


def parse_robot(data: dict[str, Any], source: str = _API) -> RobotDescription:
    """Build a :class:`RobotDescription` from the parsed TOML table.

    Parameters
    ----------
    data : dict
        The TOML document as a dict (see the README for the schema).
    source : str
        Name used in error messages (the file path).

    Raises
    ------
    FJRInputError
        Naming the source, the field and the reason.
    """
    top = take(data, ("name", "gravity", "joint", "sensors", *_FRICTION_KEYS), ("name", "gravity", "joint"),
               source, "", word="field")
    if not isinstance(top["joint"], list) or not all(isinstance(j, dict) for j in top["joint"]):
        raise FJRInputError(source, "joint", "must be an array of tables ([[joint]])")
    joints = []
    for i, table in enumerate(top["joint"], start=1):
        prefix = f"joint[{i}]."
        raw = take(table, _JOINT_FIELDS + _DRIVE_FIELDS, _JOINT_FIELDS + _DRIVE_REQUIRED, source, prefix, word="field")
        for key, value in raw.items():
            if not is_number(value):
                raise FJRInputError(source, prefix + key, f"must be a number, got {type(value).__name__} {value!r}")
        drive = DriveSpec(**{k: float(raw[k]) for k in _DRIVE_FIELDS if k in raw})
        joints.append(JointSpec(**{k: float(raw[k]) for k in _JOINT_FIELDS}, drive=drive))
    sensors = parse_sensors(top["sensors"], source) if "sensors" in top else None
    friction = FrictionSpec(**{("model" if k == "friction_model" else k): top[k]
                               for k in _FRICTION_KEYS if k in top}, source=source)
    return RobotDescription(name=top["name"], gravity=top["gravity"], joints=tuple(joints),
                            sensors=sensors, friction=friction, source=source)


def parse_sensors(value: object, source: str) -> SensorSpec:
    """The ``[sensors]`` table of a robot file (counts are checked by the description)."""
    if not isinstance(value, dict):
        raise FJRInputError(source, "sensors", "must be a table")
    keys = ("motor_counts_per_rev", "link_counts_per_rev")
    raw = take(value, (*keys, "velocity_filter"), keys, source, "sensors.", word="field")
    for key in keys:
        if not isinstance(raw[key], list):
            raise FJRInputError(source, f"sensors.{key}", "must be a list of integers")
    tf = number(raw.get("velocity_filter", 0.0), source, "sensors.velocity_filter", 0.0, hi=1.0, unit="s")
    return SensorSpec(tuple(raw[keys[0]]), tuple(raw[keys[1]]), tf)


def load_robot(path: str | Path | None = None) -> RobotDescription | UrdfRobotDescription:
    """Load and validate a robot TOML file; ``None`` loads the built-in paper platform.

    A file with an ``urdf`` field is a URDF-backed chain
    (:func:`fjr_symbolic.robot_urdf.parse_urdf_robot`); otherwise a planar chain.

    Raises
    ------
    FJRInputError
        For an unreadable file, invalid TOML, or any invalid field.
    """
    if path is None:
        path = builtin_robot_path()
    path = Path(path)
    data = read_toml(path)
    if "urdf" in data:
        from fjr_symbolic.robot_urdf import parse_urdf_robot  # imports this module

        return parse_urdf_robot(data, str(path), path.parent)
    return parse_robot(data, str(path))


def builtin_robot_path(name: str = "nankai_2dof") -> Path:
    """Path of a robot file shipped with the package (``nankai_2dof``, ``planar_3dof``)."""
    return Path(str(resources.files("fjr_symbolic") / "data" / "robots" / f"{name}.toml"))
