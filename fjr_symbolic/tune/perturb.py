"""Seeded perturbed robots: the tuning set and the held-out set of a study.

Every physical parameter named in the study's uncertainty is multiplied by
``1 + s u`` with ``u ~ U[-1, 1]`` drawn independently per joint (``s`` the relative
spread); friction spreads scale all four friction coefficients of a joint together.
Encoder counts per revolution are scaled by ``1 / (1 + s u)`` and rounded (coarser or
finer resolution).  Each perturbed robot is built with :func:`dataclasses.replace`, so it
goes through :class:`~fjr_symbolic.robot.RobotDescription` validation again, assumption
A1 (7) included; a draw that breaks A1 is redrawn (seeded, so the sets are reproducible),
and a spread so wide that A1 keeps failing is refused naming the field.

The first robot of the tuning set is the unperturbed robot; the held-out set is drawn from
an independent stream, so growing one set never changes the other.

A URDF-backed robot (:class:`~fjr_symbolic.robot.urdf.UrdfRobotDescription`) has its links
in the URDF: only its drives (stiffness, motor inertia, friction) and encoders are
perturbed, a non-zero ``link_mass`` or ``link_inertia`` spread is refused, and A1 is
checked against the nominal chain's trigonometric bound (the geometry is not perturbed).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.model import build_model, parameter_vector
from fjr_symbolic.robot import Robot, SensorSpec, UrdfJoint, UrdfRobotDescription
from fjr_symbolic.tune.study import Study, Uncertainty

_FRICTION = ("motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")
_MAX_DRAWS = 200


@dataclass(frozen=True)
class RobotSets:
    """The robots of a study: the tuning set (nominal first) and the held-out set."""

    tuning: tuple[Robot, ...]
    """Robots the optimiser sees; ``tuning[0]`` is the unperturbed robot."""
    held_out: tuple[Robot, ...]
    """Robots used only to report the result (overfitting check)."""


def param_matrix(robots: tuple[Robot, ...] | list[Robot]) -> np.ndarray:
    """:func:`~fjr_symbolic.model.parameter_vector` of each robot as rows (the simulator's ``plant`` input)."""
    return np.stack([parameter_vector(r) for r in robots])


def perturb_robot(robot: Robot, unc: Uncertainty, rng: np.random.Generator,
                  label: str = "perturbed", max_draws: int = _MAX_DRAWS, jg_bound: float | None = None) -> Robot:
    """One perturbed copy of ``robot``; redrawn until it passes validation (A1 included).

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
        The nominal robot.
    unc : Uncertainty
        Relative spreads.
    rng : numpy.random.Generator
        Seeded stream (consumed by each draw, so the result is reproducible).
    label : str
        Appended to the robot's name.
    max_draws : int
        Draws tried before giving up.
    jg_bound : float, optional
        zeta_2 of the nominal URDF chain [Nm/rad] (A1 of a perturbed URDF robot); default: built.

    Raises
    ------
    FJRInputError
        If no draw among many passes validation (the spreads are too wide for A1).
    """
    if isinstance(robot, UrdfRobotDescription):
        return _perturb_urdf(robot, unc, rng, label, max_draws, jg_bound)
    last: FJRInputError | None = None
    for _ in range(max_draws):
        joints = []
        for joint in robot.joints:
            f = {k: 1.0 + getattr(unc, k) * rng.uniform(-1.0, 1.0)
                 for k in ("link_mass", "link_inertia", "motor_inertia", "stiffness", "friction")}
            drive = dataclasses.replace(
                joint.drive, stiffness=joint.drive.stiffness * f["stiffness"],
                motor_inertia=joint.drive.motor_inertia * f["motor_inertia"],
                **{k: getattr(joint.drive, k) * f["friction"] for k in _FRICTION})
            joints.append(dataclasses.replace(joint, link_mass=joint.link_mass * f["link_mass"],
                                              link_inertia=joint.link_inertia * f["link_inertia"], drive=drive))
        sensors = _perturb_sensors(robot.sensors, unc, rng)
        try:
            return dataclasses.replace(robot, name=f"{robot.name} ({label})", joints=tuple(joints), sensors=sensors)
        except FJRInputError as exc:
            last = exc
    raise FJRInputError("<study>", "uncertainty", f"no perturbed robot out of {max_draws} draws passed "
                                                  f"validation; narrow the spreads (last error: {last})")


def _perturb_sensors(sensors: SensorSpec | None, unc: Uncertainty, rng: np.random.Generator) -> SensorSpec | None:
    if sensors is None:
        return None

    def scale(counts: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(max(1, int(round(c / (1.0 + unc.sensor_resolution * rng.uniform(-1.0, 1.0))))) for c in counts)
    return SensorSpec(scale(sensors.motor_counts_per_rev), scale(sensors.link_counts_per_rev), sensors.velocity_filter)


def _perturb_urdf(robot: UrdfRobotDescription, unc: Uncertainty, rng: np.random.Generator, label: str,
                  max_draws: int, jg_bound: float | None) -> UrdfRobotDescription:
    for key in ("link_mass", "link_inertia"):
        if getattr(unc, key) != 0:
            raise FJRInputError(unc.source, f"uncertainty.{key}", "must be 0 for a URDF-backed robot (its links "
                                "come from the URDF; perturbing them is not supported)")
    zeta = build_model(robot).jg_bound if jg_bound is None else jg_bound
    for _ in range(max_draws):
        joints = []
        for joint in robot.joints:
            f = {k: 1.0 + getattr(unc, k) * rng.uniform(-1.0, 1.0) for k in ("motor_inertia", "stiffness", "friction")}
            drive = dataclasses.replace(
                joint.drive, stiffness=joint.drive.stiffness * f["stiffness"],
                motor_inertia=joint.drive.motor_inertia * f["motor_inertia"],
                **{k: getattr(joint.drive, k) * f["friction"] for k in _FRICTION})
            joints.append(UrdfJoint(joint.name, drive))
        sensors = _perturb_sensors(robot.sensors, unc, rng)
        if min(j.drive.stiffness for j in joints) > zeta:
            return dataclasses.replace(robot, name=f"{robot.name} ({label})", joints=tuple(joints), sensors=sensors)
    raise FJRInputError("<study>", "uncertainty", f"no perturbed robot out of {max_draws} draws passed A1 "
                        f"(min K_i > {zeta:.6g} Nm/rad); narrow the stiffness spread")


def robot_sets(robot: Robot, study: Study) -> RobotSets:
    """The study's tuning set (nominal robot first) and held-out set, seeded by ``study.seed``.

    Raises
    ------
    FJRInputError
        If the robot's joint count differs from the study's, or the spreads are too wide.
    """
    if robot.n != study.n:
        raise FJRInputError(study.source, "n", f"the study is for {study.n} joints, the robot has {robot.n}")
    unc = study.uncertainty
    tune_rng, held_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(study.seed).spawn(2))
    zeta = build_model(robot).jg_bound if isinstance(robot, UrdfRobotDescription) else None
    tuning = [robot] + [perturb_robot(robot, unc, tune_rng, f"tuning {i}", jg_bound=zeta)
                        for i in range(1, unc.tuning_robots)]
    held = [perturb_robot(robot, unc, held_rng, f"held-out {i}", jg_bound=zeta)
            for i in range(1, unc.held_out_robots + 1)]
    return RobotSets(tuple(tuning), tuple(held))
