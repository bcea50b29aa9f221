"""Loaders shared by the subcommands: the robot and gains, vectors typed on the command line."""

from __future__ import annotations

import argparse
import math
import sys

from fjr_symbolic.cli.options import CLI
from fjr_symbolic.defaults import default_setpoint
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, load_gains
from fjr_symbolic.laws import LawRegistry, LawSpec, law_registry
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import Robot, RobotDescription, load_robot
from fjr_symbolic.robot_gains import derived_gains, is_paper_arm


def load_inputs(args: argparse.Namespace) -> tuple[Robot, GainSet]:
    """The robot and gains named by ``--robot`` / ``--gains``; without ``--gains`` the gains derived from
    the robot (:func:`~fjr_symbolic.robot_gains.derived_gains`: the paper's and the practitioners' starting
    gains for the paper's arm), and for another arm a line on stderr saying which gains those are; a gains
    file may hold the tables of the ``--law-file`` laws."""
    robot, gains, _ = load_all(args)
    return robot, gains


def default_gains_line(robot: Robot) -> str:
    """Which gains a command uses without ``--gains``."""
    if is_paper_arm(robot):
        return "gains: the paper's (no --gains given)"
    return (f"gains: no --gains given; the paper's gains scaled to {robot.name} by each joint's stiffness, inertia "
            "and torque limit (a starting point, not tuned: fjr tune writes tuned gains)")


def load_all(args: argparse.Namespace) -> tuple[Robot, GainSet, LawRegistry]:
    """The robot, the gains and the law registry (the built-in laws and the ``--law-file`` ones)."""
    robot = load_robot(args.robot)
    files = getattr(args, "law_file", None) or []
    registry = law_registry(files, build_model(robot) if files else None)
    path = getattr(args, "gains", None)
    if path:
        return robot, load_gains(path, user=registry.gain_classes()), registry
    if not is_paper_arm(robot):  # the paper's gains on the paper's arm are the documented default: no line
        print(default_gains_line(robot), file=sys.stderr)
    return robot, derived_gains(robot), registry


def chosen_law(args: argparse.Namespace, registry: LawRegistry, default: str | None = None) -> LawSpec:
    """The law of ``--law``: a registry name; without it the only ``--law-file``'s law, else ``default``
    (the command's, :func:`fjr_symbolic.cli.options.law`)."""
    name = getattr(args, "law", None)
    if name is None and len(registry.user) == 1:
        return registry.user[0]
    name = name or default or getattr(args, "law_default", None)
    if name is None:
        raise FJRInputError(CLI, "--law", "names no law")
    return registry.get(name)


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
