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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import RobotDescription, SensorSpec
from fjr_symbolic.tune.study import Study, Uncertainty

PARAM_FIELDS: tuple[str, ...] = ("link_mass", "link_length", "link_com", "link_inertia", "stiffness",
                                 "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")
"""Per-joint fields in the order of ``build_model(robot, symbolic=True).params`` (after gravity)."""

_FRICTION = ("motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")
_MAX_DRAWS = 200


@dataclass(frozen=True)
class RobotSets:
    """The robots of a study: the tuning set (nominal first) and the held-out set."""

    tuning: tuple[RobotDescription, ...]
    """Robots the optimiser sees; ``tuning[0]`` is the unperturbed robot."""
    held_out: tuple[RobotDescription, ...]
    """Robots used only to report the result (overfitting check)."""


def param_vector(robot: RobotDescription) -> np.ndarray:
    """The robot's physical parameters in the layout of ``build_model(robot, symbolic=True).param_values``.

    ``[gravity, link_mass_1..n, link_length_1..n, ..., link_coulomb_1..n]``, shape
    ``(1 + 10 n,)``; this is how the simulator takes a perturbed plant.
    """
    return np.concatenate([[robot.gravity], *(robot.vector(k) for k in PARAM_FIELDS)])


def param_matrix(robots: tuple[RobotDescription, ...] | list[RobotDescription]) -> np.ndarray:
    """:func:`param_vector` of each robot as rows, shape ``(len(robots), 1 + 10 n)``."""
    return np.stack([param_vector(r) for r in robots])


def perturb_robot(robot: RobotDescription, unc: Uncertainty, rng: np.random.Generator,
                  label: str = "perturbed", max_draws: int = _MAX_DRAWS) -> RobotDescription:
    """One perturbed copy of ``robot``; redrawn until it passes validation (A1 included).

    Parameters
    ----------
    robot : RobotDescription
        The nominal robot.
    unc : Uncertainty
        Relative spreads.
    rng : numpy.random.Generator
        Seeded stream (consumed by each draw, so the result is reproducible).
    label : str
        Appended to the robot's name.
    max_draws : int
        Draws tried before giving up.

    Raises
    ------
    FJRInputError
        If no draw among many passes validation (the spreads are too wide for A1).
    """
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
        sensors = robot.sensors
        if sensors is not None:
            def scale(counts: tuple[int, ...]) -> tuple[int, ...]:
                return tuple(max(1, int(round(c / (1.0 + unc.sensor_resolution * rng.uniform(-1.0, 1.0)))))
                             for c in counts)
            sensors = SensorSpec(scale(sensors.motor_counts_per_rev), scale(sensors.link_counts_per_rev),
                                 sensors.velocity_filter)
        try:
            return dataclasses.replace(robot, name=f"{robot.name} ({label})", joints=tuple(joints), sensors=sensors)
        except FJRInputError as exc:
            last = exc
    raise FJRInputError("<study>", "uncertainty", f"no perturbed robot out of {max_draws} draws passed "
                                                  f"validation; narrow the spreads (last error: {last})")


def robot_sets(robot: RobotDescription, study: Study) -> RobotSets:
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
    tuning = [robot] + [perturb_robot(robot, unc, tune_rng, f"tuning {i}") for i in range(1, unc.tuning_robots)]
    held = [perturb_robot(robot, unc, held_rng, f"held-out {i}") for i in range(1, unc.held_out_robots + 1)]
    return RobotSets(tuple(tuning), tuple(held))
