"""The identified robot file(s): one writer for planar and URDF-backed arms, with provenance and marks.

A planar prior gives ``ARM.toml``; a URDF prior gives ``ARM.toml`` and, beside it, ``ARM.urdf``
(the prior's URDF with the identified inertials, :mod:`fjr_symbolic.identify.urdf_file`),
which the TOML names by a relative path.  Both carry everything of the prior that
identification does not estimate: gravity, link lengths or the URDF's geometry, torque
limits, the friction law and the whole ``[sensors]`` table (velocity filter included).

Every file ends with an ``[identification]`` table that the robot loaders accept and ignore:

* the workbench version, the prior file and its SHA-256, the number of base parameters, the
  condition number, the samples per equation and the rank tolerance of the base parameters;
* ``[[identification.log]]`` per fitting and validation log: its file, SHA-256 of its bytes,
  use (``fit`` or ``validation``), derivative cut-off [Hz] (and whether chosen from the log),
  motor-torque NRMSE and link-side NRMSE per joint
  (:class:`~fjr_symbolic.identify.estimate.TorqueTrace`);
* ``[identification.marks]``: each physical field of the file (``gravity``,
  ``joint[k].<field>``, ``sensors``, for a URDF arm ``link.<name>.mass`` / ``.origin`` / ``.inertia``)
  marked ``identified`` (fixed by the data on its own), ``prior`` (carried from the prior) or
  ``not separately identifiable`` (only a combination with other fields is fixed; the value
  is the consistent one nearest the prior that keeps the identified base parameters).
  The same mark follows each ``[[joint]]`` field as a comment.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
import tomllib
from collections.abc import Sequence
from enum import Enum
from pathlib import Path

import numpy as np

from fjr_symbolic.identify.base import RANK_TOL
from fjr_symbolic.identify.estimate import Identification, TorqueTrace
from fjr_symbolic.identify.parameters import lumped_parameters
from fjr_symbolic.identify.urdf_file import chain_bodies, relocate_files
from fjr_symbolic.robot import Robot, RobotDescription, SensorSpec, UrdfRobotDescription, load_robot
from fjr_symbolic.version import __version__

_JOINT_KEYS = ("link_mass", "link_length", "link_com", "link_inertia")
_DRIVE_KEYS = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb",
               "torque_limit", "gear_ratio")
_ESTIMATED_DRIVE_KEYS = _DRIVE_KEYS[:6]
"""The drive fields identification estimates; ``torque_limit`` and ``gear_ratio`` come from the prior."""


class Mark(str, Enum):
    """What the data say about a field of the identified robot file."""

    IDENTIFIED = "identified"
    """Fixed by the data on its own (its lumped parameters are base parameters by themselves)."""
    PRIOR = "prior"
    """Carried over from the prior unchanged (measured, or not estimated)."""
    NOT_SEPARATELY_IDENTIFIABLE = "not separately identifiable"
    """Only a combination with other fields is fixed by the data."""


def field_marks(result: Identification) -> dict[str, Mark]:
    """The mark of every physical field of the identified robot file (module docstring)."""
    sep = set(result.separately_identified())
    prior = result.prior
    marks: dict[str, Mark] = {"gravity": Mark.PRIOR}

    def by(*names: str) -> Mark:
        return Mark.IDENTIFIED if all(name in sep for name in names) else Mark.NOT_SEPARATELY_IDENTIFIABLE

    for k in range(1, prior.n + 1):
        if isinstance(prior, RobotDescription):
            m, h, izz = f"link_mass_{k}", f"link_first_moment_{k}", f"link_joint_inertia_{k}"
            marks[f"joint[{k}].link_mass"] = by(m)
            marks[f"joint[{k}].link_length"] = Mark.PRIOR
            marks[f"joint[{k}].link_com"] = by(m, h)
            marks[f"joint[{k}].link_inertia"] = by(m, h, izz)
        for key in _ESTIMATED_DRIVE_KEYS:
            marks[f"joint[{k}].{key}"] = by(f"{key}_{k}")
        marks[f"joint[{k}].torque_limit"] = Mark.PRIOR
        marks[f"joint[{k}].gear_ratio"] = Mark.PRIOR
    if isinstance(prior, UrdfRobotDescription):
        marks["urdf.geometry"] = Mark.PRIOR
        for k, body in enumerate(chain_bodies(prior), start=1):
            inertial = [f"{kind}_{k}" for kind in ("link_mass", "link_mx", "link_my", "link_mz", "link_ixx",
                                                   "link_ixy", "link_iyy", "link_ixz", "link_iyz", "link_izz")]
            marks[f"link.{body.link}.mass"] = by(inertial[0])
            marks[f"link.{body.link}.origin"] = by(*inertial[:4])
            marks[f"link.{body.link}.inertia"] = by(*inertial)
            for other in body.merged:
                marks[f"link.{other}.inertial"] = Mark.NOT_SEPARATELY_IDENTIFIABLE
    if isinstance(prior, RobotDescription):
        marks["friction_model"] = Mark.PRIOR
        marks["coulomb_width"] = Mark.PRIOR
    if prior.sensors is not None:
        marks["sensors"] = Mark.PRIOR
    return marks


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _floats(values: Sequence[float] | np.ndarray) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def _sensors_lines(sensors: SensorSpec | None) -> list[str]:
    if sensors is None:
        return []
    return ["[sensors]", f"motor_counts_per_rev = {list(sensors.motor_counts_per_rev)}",
            f"link_counts_per_rev = {list(sensors.link_counts_per_rev)}",
            f"velocity_filter = {float(sensors.velocity_filter)!r}", ""]


def _drive_lines(drive: object, k: int, marks: dict[str, Mark]) -> list[str]:
    lines = []
    for key in _DRIVE_KEYS:
        value = float(getattr(drive, key))
        if (key == "torque_limit" and math.isinf(value)) or (key == "gear_ratio" and value == 1.0):
            continue  # the defaults: unbounded, no gear
        mark = marks.get(f"joint[{k}].{key}")
        lines.append(f"{key} = {value!r}" + (f"  # {mark.value}" if mark else ""))
    return lines


def robot_toml(robot: Robot, header: str = "", identification: Sequence[str] = (), urdf: str | None = None,
               marks: dict[str, Mark] | None = None) -> str:
    """The robot file of a description (``repr`` of every float: it reloads to the same numbers).

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
    header : str
        Comment lines at the top.
    identification : sequence of str
        The ``[identification]`` table's lines (:func:`identification_lines`), appended.
    urdf : str, optional
        For a URDF-backed robot: the ``urdf`` field (path relative to the file); default the
        description's URDF path.
    marks : dict, optional
        Field marks written as comments after the ``[[joint]]`` fields.
    """
    marks = marks or {}
    lines = [f"# {line}" for line in header.splitlines()]
    lines.append(f"name = {_quote(robot.name)}")
    if isinstance(robot, UrdfRobotDescription):
        lines += [f"urdf = {_quote(urdf if urdf is not None else str(robot.urdf))}",
                  f"base_link = {_quote(robot.base_link)}", f"tip_link = {_quote(robot.tip_link)}",
                  f"gravity = {_floats(robot.gravity_vector)}", ""]
        for k, urdf_joint in enumerate(robot.joints, start=1):
            lines += ["[[joint]]", f"name = {_quote(urdf_joint.name)}", *_drive_lines(urdf_joint.drive, k, marks), ""]
    else:
        lines.append(f"gravity = {float(robot.gravity)!r}")
        friction = robot.friction
        lines += [f"friction_model = {_quote(friction.model.value)}",
                  f"coulomb_width = {float(friction.coulomb_width)!r}"]
        if friction.model.value == "stribeck":
            lines += [f"breakaway_ratio = {float(friction.breakaway_ratio)!r}",
                      f"stribeck_velocity = {float(friction.stribeck_velocity)!r}"]
        lines.append("")
        for k, joint in enumerate(robot.joints, start=1):
            lines.append("[[joint]]")
            for key in _JOINT_KEYS:
                mark = marks.get(f"joint[{k}].{key}")
                lines.append(f"{key} = {float(getattr(joint, key))!r}" + (f"  # {mark.value}" if mark else ""))
            lines += [*_drive_lines(joint.drive, k, marks), ""]
    lines += _sensors_lines(robot.sensors)
    lines += list(identification)
    return "\n".join(lines).rstrip("\n") + "\n"


def _sha256(path: str | Path) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def identification_lines(result: Identification, validation: Sequence[TorqueTrace] = (),
                         prior_file: str | Path | None = None) -> list[str]:
    """The ``[identification]`` table (module docstring) as TOML lines."""
    prior_file = prior_file if prior_file is not None else result.prior.source
    lines = ["[identification]", f"workbench_version = {_quote(__version__)}", f"prior = {_quote(str(prior_file))}",
             f"prior_sha256 = {_quote(_sha256(prior_file))}"]
    if isinstance(result.prior, UrdfRobotDescription):
        lines += [f"prior_urdf = {_quote(str(result.prior.urdf))}",
                  f"prior_urdf_sha256 = {_quote(_sha256(result.prior.urdf))}"]
    lines += [f"base_parameters = {result.base.r}", f"condition_number = {float(result.condition)!r}",
              f"samples_per_equation = {result.samples}", f"rank_tolerance = {RANK_TOL!r}", ""]
    chosen = {src: ch for src, _, ch in result.cutoffs}
    for use, traces in (("fit", result.fit_traces), ("validation", tuple(validation))):
        for tr in traces:
            lines += ["[[identification.log]]", f"file = {_quote(tr.source)}", f"sha256 = {_quote(tr.sha256)}",
                      f"use = {_quote(use)}", f"cutoff_hz = {float(tr.cutoff)!r}"]
            if use == "fit":
                lines.append(f"cutoff_chosen_from_log = {'true' if chosen.get(tr.source) else 'false'}")
            lines += [f"nrmse = {_floats(tr.nrmse)}", f"link_nrmse = {_floats(tr.link_nrmse)}", ""]
    lines.append("[identification.marks]")
    lines += [f"{_quote(key)} = {_quote(mark.value)}" for key, mark in field_marks(result).items()]
    return lines + [""]


def output_paths(prior: Robot, out: str | Path) -> tuple[Path, ...]:
    """The files :func:`identified_files` writes for ``out``: ``(out,)`` for a planar prior, ``(out with the suffix
    .urdf, out)`` for a URDF prior."""
    out = Path(out)
    if not isinstance(prior, UrdfRobotDescription):
        return (out,)
    return (out.with_suffix(".urdf") if out.suffix else out.with_name(out.name + ".urdf"), out)


def identified_files(result: Identification, out: str | Path, validation: Sequence[TorqueTrace] = (),
                     prior_file: str | Path | None = None, header: str = "") -> tuple[tuple[Path, str], ...]:
    """The files of the identified robot, ``((path, text), ...)``: ``out`` (TOML) and, for a URDF arm,
    the URDF beside it (``out`` with the suffix ``.urdf``), named in the TOML by its file name."""
    out = Path(out)
    table = identification_lines(result, validation, prior_file)
    marks = field_marks(result)
    robot = result.robot
    if not isinstance(robot, UrdfRobotDescription):
        return ((out, robot_toml(robot, header, table, marks=marks)),)
    assert robot.urdf_text is not None  # an identified URDF arm holds its URDF in memory
    urdf_path = output_paths(result.prior, out)[0]
    text = relocate_files(robot.urdf_text, Path(robot.urdf).parent, urdf_path.resolve().parent)
    return ((urdf_path, text), (out, robot_toml(robot, header, table, urdf=urdf_path.name, marks=marks)))


def check_files(result: Identification, files: Sequence[tuple[Path, str]]) -> float:
    """Load the files (written to a temporary folder) as a robot file; the largest relative error of the
    base parameters it gives, ``|beta_i(file) - beta_i| / sum_j |E_ij pi_j|`` (each relative to the size
    of the terms it is made of).

    Raises
    ------
    FJRInputError
        If the loaded robot is invalid (its loader's message).
    """
    with tempfile.TemporaryDirectory() as tmp:
        for path, text in files:
            (Path(tmp) / path.name).write_text(text, encoding="utf-8")
        toml = Path(tmp) / files[-1][0].name
        tomllib.loads(toml.read_text(encoding="utf-8"))
        pi = lumped_parameters(load_robot(toml))
    size = np.abs(result.base.E) @ np.abs(result.pi)
    return float(np.max(np.abs(result.base.beta(pi) - result.beta) / np.maximum(size, 1e-300)))
