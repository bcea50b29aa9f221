"""One builder for any robot: :func:`build_model` dispatches on the kind of description."""

from __future__ import annotations

import numpy as np

from fjr_symbolic.model.planar import PLANAR_PARAM_FIELDS, build_planar_model
from fjr_symbolic.model.plant import FJRModel
from fjr_symbolic.model.urdf import DRIVE_PARAM_FIELDS, build_urdf_model
from fjr_symbolic.robot import Robot, RobotDescription


def build_model(robot: Robot, symbolic: bool = False, coulomb_width: float | None = None) -> FJRModel:
    """Build the symbolic plant (1) of a robot description.

    A planar chain goes to :func:`~fjr_symbolic.model.planar.build_planar_model` (M from the
    link kinematics, A1 by the exact vertex certificate), a URDF-backed chain to
    :func:`~fjr_symbolic.model.urdf.build_urdf_model` (M and U_g from adam, A1 by the
    trigonometric bound).

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
        The validated description.
    symbolic : bool
        Keep the physical parameters as SX symbols (``model.params``), for exact symbolic
        proofs and for one simulator of every perturbed robot; their values are in
        ``model.param_values``.
    coulomb_width : float, optional
        Width w of the smooth Coulomb model ``F_c tanh(v / w)`` [rad/s]; default the
        robot file's.

    Returns
    -------
    FJRModel
    """
    if isinstance(robot, RobotDescription):
        return build_planar_model(robot, symbolic, coulomb_width)
    return build_urdf_model(robot, symbolic, coulomb_width)


def parameter_fields(robot: Robot) -> tuple[str, ...]:
    """The per-joint fields kept symbolic by ``build_model(robot, symbolic=True)``, after ``gravity``:
    :data:`~fjr_symbolic.model.planar.PLANAR_PARAM_FIELDS` for a planar chain (links and drives),
    :data:`~fjr_symbolic.model.urdf.DRIVE_PARAM_FIELDS` for a URDF chain (its links are in the URDF)."""
    return PLANAR_PARAM_FIELDS if isinstance(robot, RobotDescription) else DRIVE_PARAM_FIELDS


def parameter_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``build_model(robot, symbolic=True).params``: ``gravity``, then ``<field>_<joint>``
    for each of :func:`parameter_fields` and each joint 1..n."""
    return ("gravity", *(f"{k}_{i + 1}" for k in parameter_fields(robot) for i in range(robot.n)))


def parameter_vector(robot: Robot) -> np.ndarray:
    """The robot's values of :func:`parameter_names` (``build_model(robot, symbolic=True).param_values``),
    shape ``(1 + len(parameter_fields(robot)) n,)``: how the simulator takes a perturbed plant."""
    return np.concatenate([[robot.gravity], *(robot.vector(k) for k in parameter_fields(robot))])
