"""Loaders shared by the subcommands: the robot and gains, vectors typed on the command line."""

from __future__ import annotations

import argparse
import math

from fjr_symbolic.cli.options import CLI
from fjr_symbolic.defaults import default_setpoint
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, load_gains, paper_gains
from fjr_symbolic.robot import Robot, RobotDescription, load_robot


def load_inputs(args: argparse.Namespace) -> tuple[Robot, GainSet]:
    """The robot and gains named by ``--robot`` / ``--gains`` (paper gains by default)."""
    robot = load_robot(args.robot)
    path = getattr(args, "gains", None)
    gains = load_gains(path) if path else paper_gains(robot.n)
    return robot, gains


def parse_vector(text: str | None, n: int, option: str, default: tuple[float, ...]) -> tuple[float, ...]:
    """A comma-separated vector of ``n`` finite numbers (e.g. ``--qd 0.6,0.5``)."""
    if text is None:
        return default
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise FJRInputError(CLI, option, f"must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise FJRInputError(CLI, option, f"must be {n} comma-separated finite numbers, got {text!r}")
    return values


def setpoint(args: argparse.Namespace, n: int) -> tuple[float, ...]:
    """``--qd`` for an ``n``-joint robot (:func:`default_setpoint` if not given)."""
    return parse_vector(args.qd, n, "--qd", default_setpoint(n))


def require_planar(robot: Robot, command: str) -> RobotDescription:
    """The robot as a planar chain, or a one-line refusal for a URDF-backed arm (``command`` is planar-only)."""
    if not isinstance(robot, RobotDescription):
        raise FJRInputError(robot.source, "urdf", f"fjr {command} supports planar-chain robot files only "
                            "(its regressor uses the planar link parameters); a URDF arm is not supported yet")
    return robot
