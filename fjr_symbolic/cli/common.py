"""Arguments and loaders shared by the subcommands."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, load_gains, paper_gains
from fjr_symbolic.robot import Robot, RobotDescription, load_robot
from fjr_symbolic.sim import Backend, backend_status


def add_robot_args(parser: argparse.ArgumentParser, gains: bool = True) -> None:
    """``--robot FILE`` (default: the built-in paper platform) and ``--gains FILE``."""
    parser.add_argument("--robot", metavar="FILE", help="robot description (TOML); default: built-in nankai-2dof")
    if gains:
        parser.add_argument("--gains", metavar="FILE", help="gains file (TOML); default: the paper's gains")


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
        raise FJRInputError("<command line>", option, f"must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise FJRInputError("<command line>", option, f"must be {n} comma-separated finite numbers, got {text!r}")
    return values


def default_setpoint(n: int) -> tuple[float, ...]:
    """The paper's set point q_d = (0.6, 0.5) rad, continued by steps of -0.1 rad for n > 2."""
    return tuple(round(0.6 - 0.1 * i, 10) for i in range(n))


def report_backend(backend: Backend | str = Backend.AUTO) -> None:
    """Say once, on stderr, which simulator backend the command runs on and why (no silent fallback)."""
    print(backend_status(Backend(backend)).message(), file=sys.stderr)


def require_planar(robot: Robot, command: str) -> RobotDescription:
    """The robot as a planar chain, or a one-line refusal for a URDF-backed arm (``command`` is planar-only)."""
    if not isinstance(robot, RobotDescription):
        raise FJRInputError(robot.source, "urdf", f"fjr {command} supports planar-chain robot files only "
                            "(its regressor uses the planar link parameters); a URDF arm is not supported yet")
    return robot


def writable_output(path: str | None, flag: str) -> None:
    """Refuse an output path before the run rather than fail after it: its directory must exist, it must
    not be a directory, and a ``--plot`` file needs a format matplotlib writes."""
    if path is None:
        return
    target = Path(path)
    if not target.resolve().parent.is_dir():
        raise FJRInputError("<command line>", flag, f"directory of {path!r} does not exist")
    if target.is_dir():
        raise FJRInputError("<command line>", flag, f"{path!r} is a directory, not a file")
    if flag == "--plot":
        from matplotlib.figure import Figure
        formats = Figure().canvas.get_supported_filetypes()
        if target.suffix.lstrip(".").lower() not in formats:
            raise FJRInputError("<command line>", flag, f"unsupported plot format {target.suffix!r} "
                                f"(use one of: {', '.join(sorted(formats))})")
