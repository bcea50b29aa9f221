"""Reading a robot file of either kind: the :data:`Robot` type and :func:`load_robot`.

A robot TOML file with an ``urdf`` field is a URDF-backed chain
(:func:`fjr_symbolic.robot.urdf.parse_urdf_robot`); any other is a planar chain
(:func:`fjr_symbolic.robot.planar.parse_robot`).  This module sits on top of both.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fjr_symbolic.checks import read_toml
from fjr_symbolic.robot.planar import RobotDescription, parse_robot
from fjr_symbolic.robot.urdf import UrdfRobotDescription, parse_urdf_robot

Robot = RobotDescription | UrdfRobotDescription
"""Any robot description: a planar chain or a URDF-backed chain."""


def load_robot(path: str | Path | None = None) -> Robot:
    """Load and validate a robot TOML file; ``None`` loads the built-in paper platform.

    A file with an ``urdf`` field is a URDF-backed chain
    (:func:`~fjr_symbolic.robot.urdf.parse_urdf_robot`, the URDF path relative to the file);
    otherwise a planar chain (:func:`~fjr_symbolic.robot.planar.parse_robot`).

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
        return parse_urdf_robot(data, str(path), path.parent)
    return parse_robot(data, str(path))


def builtin_robot_path(name: str = "nankai_2dof") -> Path:
    """Path of a robot file shipped with the package (``nankai_2dof``, ``planar_3dof``)."""
    return Path(str(resources.files("fjr_symbolic") / "data" / "robots" / f"{name}.toml"))
