r"""What every robot file has, planar or URDF-backed: the elastic drives, the friction law, the encoders.

The fields of a ``[[joint]]`` table that describe the drive (spring, motor, friction, torque
limit, gear ratio), the friction-model fields and the ``[sensors]`` table mean the same for both
kinds of robot file; :mod:`fjr_symbolic.robot.planar` adds the links of a planar chain,
:mod:`fjr_symbolic.robot.urdf` takes them from a URDF.  Nothing here imports CasADi.

**Everything is on the link side** (after the gear), as the plant (1) is written: the motor
position theta_i, the motor inertia J_i, the motor friction and the torque tau_m,i (and its
limit) are those seen at the gear's output.  A drive with gear ratio N_i (``gear_ratio``, motor
revolutions per link revolution) and a motor whose rotor inertia is J_rotor, viscous friction
b_rotor, Coulomb friction F_rotor and torque tau_rotor has

.. math::

    \theta_i = \theta_{motor,i} / N_i,\qquad J_i = N_i^2 J_{rotor,i},\qquad
    b_{m,i} = N_i^2 b_{rotor,i},\qquad F_{m,i} = N_i F_{rotor,i},\qquad
    \tau_{m,i} = N_i \tau_{rotor,i}

(an ideal gear: no backlash, efficiency 1).  The only field on the motor side is the motor
encoder's resolution, ``[sensors] motor_counts_per_rev``: counts per *motor* revolution, the
encoder sitting on the motor shaft before the gear, so one count is ``2 pi / (counts N_i)`` rad
of theta_i (:meth:`SensorSpec.resolution`).  Without ``gear_ratio`` (N_i = 1) the counts are per
link-side revolution, which is how a file with gears folded into the counts reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import Enum
from typing import Any

import numpy as np

from fjr_symbolic.checks import enum_value, is_number, number, take
from fjr_symbolic.errors import FJRInputError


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
    """Bound on ``|tau_m|`` for this joint [Nm]; ``inf`` means unbounded."""
    gear_ratio: float = 1.0
    """N_i, motor revolutions per link revolution [-] (>= 1 is usual; any value > 0): the motor encoder
    counts per motor revolution, every other drive field is on the link side (module docstring)."""


class FrictionModel(str, Enum):
    """Friction law of every drive (link and motor side), elementwise in the velocity v."""

    COULOMB = "coulomb"
    """Viscous plus smooth Coulomb: ``b v + F_c tanh(v / w)``."""
    STRIBECK = "stribeck"
    """Viscous plus smooth Stribeck: ``b v + F_c (1 + (r_s - 1) exp(-(v / v_s)^2)) tanh(v / w)``: a
    breakaway torque near rest falling to ``F_c`` above ``v_s``.  Its peak reaches ``r_s F_c`` only
    when ``w << v_s`` (the tanh has risen before the exponential falls); with the defaults
    (``w = 0.01``, ``v_s = 0.05`` rad/s, ``r_s = 1.5``) it is lower
    (:meth:`FrictionSpec.breakaway_peak`)."""


COULOMB_WIDTH = 0.01
"""Default velocity width w of the smooth Coulomb term ``tanh(v / w)`` [rad/s]."""


@dataclass(frozen=True)
class FrictionSpec:
    """How the drives' friction levels (``*_viscous``, ``*_coulomb``) become torques.

    Both models are dissipative (A2, (15)): ``v f(v) = b v^2 + level(v) v tanh(v / w) >= 0``
    with ``level(v) > 0``.  The width ``w`` only smooths the sign function; the
    linearisation (:mod:`fjr_symbolic.linear`) keeps the viscous terms only, so the modes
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

    def level(self, v: np.ndarray | float) -> np.ndarray:
        """The friction torque per unit Coulomb level without the viscous term, ``f(v) / F_c`` for ``b = 0``:
        ``tanh(v / w)`` (Coulomb) or ``(1 + (r_s - 1) exp(-(v / v_s)^2)) tanh(v / w)`` (Stribeck) [-]."""
        v = np.asarray(v, dtype=float)
        out = np.tanh(v / self.coulomb_width)
        if self.model is FrictionModel.STRIBECK:
            out = out * (1 + (self.breakaway_ratio - 1) * np.exp(-(v / self.stribeck_velocity) ** 2))
        return out

    def breakaway_peak(self) -> tuple[float, float]:
        """The largest friction torque per unit Coulomb level and the velocity it is reached at: ``(max_v f(v) /
        F_c, argmax)`` for ``b = 0`` [-, rad/s]; ``(1, inf)`` for the Coulomb model (approached as v grows).

        The Stribeck curve's peak lies below ``r_s`` unless ``w << v_s``: the smooth sign ``tanh(v / w)`` has
        not risen to 1 where ``exp(-(v / v_s)^2)`` already falls (with the defaults 1.38 at 0.022 rad/s, not
        1.5).  Found on a log grid from ``w / 1000`` to ``10 (w + v_s)`` and refined by golden sections.
        """
        if self.model is FrictionModel.COULOMB or self.breakaway_ratio == 1.0:
            return 1.0, math.inf
        grid = np.geomspace(self.coulomb_width / 1000, 10 * (self.coulomb_width + self.stribeck_velocity), 4001)
        k = int(np.argmax(self.level(grid)))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        ratio = (math.sqrt(5) - 1) / 2
        for _ in range(80):
            a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
            lo, hi = (lo, b) if self.level(a) > self.level(b) else (a, hi)
        v = 0.5 * (lo + hi)
        return float(self.level(v)), float(v)


@dataclass(frozen=True)
class SensorSpec:
    """Encoder resolutions; absent in the file means exact measurement."""

    motor_counts_per_rev: tuple[int, ...]
    """Motor encoder counts per motor revolution (before the gear), one per joint [counts/rev];
    per link-side revolution when the joint has no ``gear_ratio`` (N = 1)."""
    link_counts_per_rev: tuple[int, ...]
    """Link encoder counts per revolution, one per joint [counts/rev]."""
    velocity_filter: float = 0.0
    """Time constant of the firmware's first-order low-pass on the differenced velocities [s]
    (field ``velocity_filter``, optional, default 0 = raw differences)."""

    def resolution(self, gear_ratio: np.ndarray | tuple[float, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        r"""Quantisation steps (motor, link) of the link-side angles theta and q [rad/count].

        .. math:: \Delta\theta_i = 2\pi / (c_{m,i} N_i), \qquad \Delta q_i = 2\pi / c_{l,i}

        with ``c`` the counts per revolution and ``N`` the gear ratios (default 1: counts per link-side
        revolution).
        """
        gear = np.ones(len(self.motor_counts_per_rev)) if gear_ratio is None else np.asarray(gear_ratio, dtype=float)
        return (2 * np.pi / (np.asarray(self.motor_counts_per_rev, dtype=float) * gear),
                2 * np.pi / np.asarray(self.link_counts_per_rev, dtype=float))


MAX_JOINTS = 12
"""Largest number of joints a robot file may have (the A1 certificate costs 2^n eigenvalue solves)."""
DRIVE_FIELDS = tuple(f.name for f in fields(DriveSpec))
"""The drive fields of a ``[[joint]]`` table, in :class:`DriveSpec` order."""
DRIVE_REQUIRED = ("stiffness", "motor_inertia")
"""Drive fields a ``[[joint]]`` table must give."""
_POSITIVE = ("link_mass", "link_length", "link_inertia", "stiffness", "motor_inertia", "gear_ratio")
_NONNEGATIVE = ("link_com", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")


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
    check_values({k: getattr(drive, k) for k in DRIVE_FIELDS}, source, prefix)


def check_values(values: dict[str, Any], src: str, prefix: str) -> None:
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
