"""Robot descriptions: what a robot file says, validated, as frozen dataclasses.

Layout (imports flow down; this face re-exports)::

    drives.py   DriveSpec, FrictionSpec, SensorSpec: the pieces every robot file has
       |
       +--> planar.py   RobotDescription: a planar chain (links in the file, exact A1 certificate)
       +--> urdf.py     UrdfRobotDescription: the chain of a URDF with elastic drives
       |
    files.py    Robot = either; load_robot reads a file of either kind

Nothing here imports CasADi: :mod:`fjr_symbolic.model` turns a description into the plant (1).
"""

from fjr_symbolic.robot.drives import (
    COULOMB_WIDTH,
    DRIVE_FIELDS,
    MAX_JOINTS,
    DriveSpec,
    FrictionModel,
    FrictionSpec,
    SensorSpec,
    parse_sensors,
    validate_drive,
    validate_sensors,
)
from fjr_symbolic.robot.files import Robot, builtin_robot_path, load_robot
from fjr_symbolic.robot.planar import JointSpec, RobotDescription, gravity_hessian_bound, parse_robot
from fjr_symbolic.robot.urdf import (
    JointLimits,
    UrdfJoint,
    UrdfRobotDescription,
    chain_joint_limits,
    load_urdf_robot,
    parse_urdf_robot,
)

__all__ = ["COULOMB_WIDTH", "DRIVE_FIELDS", "MAX_JOINTS", "DriveSpec", "FrictionModel", "FrictionSpec", "JointLimits",
           "JointSpec", "Robot", "RobotDescription", "SensorSpec", "UrdfJoint", "UrdfRobotDescription",
           "builtin_robot_path", "chain_joint_limits", "gravity_hessian_bound", "load_robot", "load_urdf_robot",
           "parse_robot", "parse_sensors", "parse_urdf_robot", "validate_drive", "validate_sensors"]
