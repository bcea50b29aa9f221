"""URDF-backed robot description: a serial chain of a URDF, with elastic drives on its joints.

A robot file with ``urdf = "arm.urdf"`` describes the chain of the URDF between
``base_link`` (fixed in the world) and ``tip_link``; each ``[[joint]]`` table names one
movable joint of that chain (base to tip, every movable joint once) and gives its
elastic drive (the fields of :class:`~fjr_symbolic.robot.drives.DriveSpec`).  The links, their
geometry and inertias come from the URDF; :mod:`fjr_symbolic.model.urdf` turns the
description into the plant (1).

What this module checks (each an :class:`~fjr_symbolic.errors.FJRInputError`, one line):
the URDF file can be read and parsed, its joints form a tree (no link is the child of two
joints, no cycle), ``base_link``/``tip_link`` are links of it and the tip lies below the
base, the chain's movable joints are revolute or continuous (a prismatic, planar or
floating joint in the chain is refused), the ``[[joint]]`` names are exactly the chain's
movable joints in order, and every inertial of the links that move
is physically valid (mass >= 0, inertia matrix symmetric positive semidefinite with the
triangle inequalities ``I_xx + I_yy >= I_zz`` etc.; a ``<mass>`` needs its value).

The URDF handed to the dynamics library (:attr:`UrdfRobotDescription.chain_urdf`) is the
subtree of ``base_link`` with only names, inertials, origins and axes, every number written
out (an absent origin, inertia entry or axis takes the URDF specification's default, so
the library never meets a missing attribute): fixed joints stay
fixed (the library merges them), movable joints that are not in the chain (e.g. a
gripper's fingers) are locked at their zero position and listed in
:attr:`UrdfRobotDescription.locked_joints`.  Nothing here imports CasADi.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fjr_symbolic.checks import API, is_number, read_toml, take, vector
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot.drives import (
    DRIVE_FIELDS,
    DRIVE_REQUIRED,
    MAX_JOINTS,
    DriveSpec,
    FrictionSpec,
    SensorSpec,
    parse_sensors,
    validate_drive,
    validate_sensors,
)

CHAIN_JOINT_TYPES = ("revolute", "continuous")
"""URDF joint types allowed between ``base_link`` and ``tip_link`` (besides ``fixed``)."""
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
"""Gravity vector in the base frame when the file gives none [m/s^2]."""
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class UrdfJoint:
    """One actuated joint of the chain: the URDF joint it drives and its elastic drive."""

    name: str
    """Name of the URDF joint (revolute or continuous, in the chain)."""
    drive: DriveSpec
    """The joint's spring, motor, friction and torque limit."""


@dataclass(frozen=True)
class UrdfRobotDescription:
    """A serial chain of a URDF with flexible joints, validated when built.

    Raises
    ------
    FJRInputError
        For an unreadable or invalid URDF, unknown link or joint names, an unsupported
        joint type in the chain, an invalid inertial, or an invalid drive or sensor field.
    """

    name: str
    """Robot name (free text)."""
    urdf: Path
    """The URDF file (absolute path)."""
    base_link: str
    """URDF link fixed in the world; the chain starts here."""
    tip_link: str
    """URDF link at the end of the chain."""
    joints: tuple[UrdfJoint, ...]
    """Actuated joints from base to tip."""
    gravity_vector: tuple[float, float, float] = DEFAULT_GRAVITY
    """Gravitational acceleration in the frame of ``base_link`` [m/s^2]."""
    sensors: SensorSpec | None = None
    """Encoder resolutions, or ``None`` for exact measurement."""
    source: str = field(default=API, compare=False)
    """Where the description came from (file path or ``"<api>"``), used in error messages."""
    urdf_text: str | None = field(default=None, compare=False, repr=False)
    """The URDF's text when it is not read from :attr:`urdf` (an identified arm before its files are
    written, :mod:`fjr_symbolic.identify`); ``None`` reads the file."""
    chain_urdf: str = field(default="", init=False, compare=False, repr=False)
    """The reduced URDF text given to the dynamics library (set when built)."""
    locked_joints: tuple[str, ...] = field(default=(), init=False, compare=False)
    """Movable URDF joints below ``base_link`` outside the chain, locked at 0 (set when built)."""
    digest: str = field(default="", init=False)
    """SHA-256 of :attr:`chain_urdf` (first 16 hex digits): identifies the geometry (set when built)."""

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(self.name, str) or not self.name.strip():
            raise FJRInputError(src, "name", "must be a non-empty string")
        object.__setattr__(self, "gravity_vector", gravity_vector(self.gravity_vector, src))
        if not self.joints:
            raise FJRInputError(src, "joint", "at least one [[joint]] table is required")
        if len(self.joints) > MAX_JOINTS:
            raise FJRInputError(src, "joint", f"{len(self.joints)} joints; at most {MAX_JOINTS} are supported")
        for i, joint in enumerate(self.joints, start=1):
            validate_drive(joint.drive, src, f"joint[{i}].")
        if self.sensors is not None:
            validate_sensors(self.sensors, self.n, src)
        text, locked = reduced_chain_urdf(Path(self.urdf), self.base_link, self.tip_link,
                                          tuple(j.name for j in self.joints), src, self.urdf_text)
        object.__setattr__(self, "chain_urdf", text)
        object.__setattr__(self, "locked_joints", locked)
        object.__setattr__(self, "digest", hashlib.sha256(text.encode()).hexdigest()[:16])

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self.joints)

    @property
    def friction(self) -> FrictionSpec:
        """The friction law: the default smooth Coulomb model (a URDF robot file has no friction-model fields)."""
        return FrictionSpec(source=self.source)

    @property
    def gravity(self) -> float:
        """Magnitude of the gravity vector [m/s^2]."""
        return float(np.linalg.norm(self.gravity_vector))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """URDF names of the actuated joints, base to tip."""
        return tuple(j.name for j in self.joints)

    def urdf_source(self) -> str:
        """The URDF's text (:attr:`urdf_text`, or the file's content)."""
        if self.urdf_text is not None:
            return self.urdf_text
        return Path(self.urdf).read_text(encoding="utf-8")

    def vector(self, name: str) -> np.ndarray:
        """Per-joint values of a :class:`~fjr_symbolic.robot.DriveSpec` field, shape (n,).

        Raises
        ------
        FJRInputError
            For a link field (``link_mass``, ...): the links of a URDF arm are in the URDF.
        """
        if name not in DRIVE_FIELDS:
            raise FJRInputError(self.source, name, "a URDF-backed robot has no such per-joint field "
                                "(its links come from the URDF)")
        return np.array([getattr(j.drive, name) for j in self.joints], dtype=float)


@dataclass(frozen=True)
class JointLimits:
    """The ``<limit>`` of one chain joint in the URDF (``inf`` where the URDF gives none)."""

    lower: float
    """Lowest joint angle [rad] (``-inf`` for a continuous joint or none given)."""
    upper: float
    """Highest joint angle [rad] (``inf`` likewise)."""
    velocity: float
    """Largest ``|dq|`` [rad/s] (``inf`` when absent or 0)."""
    effort: float
    """Largest ``|tau|`` [Nm] (``inf`` when absent or 0)."""


def chain_joint_limits(robot: UrdfRobotDescription) -> tuple[JointLimits, ...]:
    """The URDF ``<limit>`` of each actuated joint, base to tip (the chain URDF drops them)."""
    root = ET.fromstring(robot.urdf_source().encode("utf-8"))
    by_name = {str(j.get("name")): j for j in root.findall("joint")}
    out = []
    for i, name in enumerate(robot.joint_names, start=1):
        joint = by_name[name]
        limit = joint.find("limit")
        where = f"joint {name!r} limit"

        def value(key: str, default: float, limit: ET.Element | None = limit, where: str = where) -> float:
            text = None if limit is None else limit.get(key)
            return default if text is None else _floats(text, 1, (default,), robot.source, f"{where} {key}")[0]

        lower, upper = (-math.inf, math.inf) if joint.get("type") == "continuous" else (
            value("lower", -math.inf), value("upper", math.inf))
        if not lower < upper:
            raise FJRInputError(robot.source, f"joint[{i}].name", f"URDF joint {name!r} has lower limit {lower:g} "
                                f"not below its upper limit {upper:g}")
        vel, eff = value("velocity", math.inf), value("effort", math.inf)
        out.append(JointLimits(lower, upper, vel if vel > 0 else math.inf, eff if eff > 0 else math.inf))
    return tuple(out)


def gravity_vector(value: object, src: str) -> tuple[float, float, float]:
    """Three finite numbers, the gravity vector in the base frame [m/s^2]."""
    vals = vector(value, src, "gravity")
    if len(vals) != 3:
        raise FJRInputError(src, "gravity", f"must be a vector of 3 numbers (base frame, m/s^2), got {value!r}")
    return (vals[0], vals[1], vals[2])


# --------------------------------------------------------------------------- URDF parsing
def _floats(text: str | None, count: int, default: tuple[float, ...], src: str, where: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError:
        raise FJRInputError(src, where, f"must be {count} numbers, got {text!r}") from None
    if len(vals) != count or not all(math.isfinite(v) for v in vals):
        raise FJRInputError(src, where, f"must be {count} finite numbers, got {text!r}")
    return vals


def _sub(el: ET.Element, tag: str, key: str) -> str | None:
    """Attribute ``key`` of the child ``<tag>`` of ``el`` (None when either is absent)."""
    child = el.find(tag)
    return None if child is None else child.get(key)


def _text(values: tuple[float, ...]) -> str:
    """Numbers as a URDF attribute (shortest round-trip repr)."""
    return " ".join(repr(float(v)) for v in values)


def _origin(el: ET.Element, src: str, where: str) -> dict[str, str]:
    """The ``<origin>`` child of ``el`` checked and written out in full (``xyz`` and ``rpy``, default 0)."""
    zero = (0.0, 0.0, 0.0)
    return {"xyz": _text(_floats(_sub(el, "origin", "xyz"), 3, zero, src, where + " origin xyz")),
            "rpy": _text(_floats(_sub(el, "origin", "rpy"), 3, zero, src, where + " origin rpy"))}


def _check_inertial(link: ET.Element, src: str) -> dict[str, dict[str, str]] | None:
    """Mass >= 0 and a physically valid rotational inertia (PSD, triangle inequalities).

    Returns the inertial's ``origin``, ``mass`` and ``inertia`` attributes, every number written
    out (an absent inertia entry or origin is 0, as in the URDF specification), or ``None`` for a
    link without an inertial.
    """
    inertial = link.find("inertial")
    if inertial is None:
        return None
    name = link.get("name")
    where = f"link {name!r} inertial"
    mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
    if mass_el is None or inertia_el is None:
        raise FJRInputError(src, where, "needs <mass> and <inertia>")
    if mass_el.get("value") is None:
        raise FJRInputError(src, where + " mass", "needs a value attribute [kg]")
    (mass,) = _floats(mass_el.get("value"), 1, (math.nan,), src, where + " mass")
    if mass < 0:
        raise FJRInputError(src, where, f"mass must be >= 0 kg, got {mass:g}")
    vals = {k: _floats(inertia_el.get(k, "0"), 1, (0.0,), src, f"{where} {k}")[0] for k in _INERTIA_KEYS}
    inertia = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]], [vals["ixy"], vals["iyy"], vals["iyz"]],
                        [vals["ixz"], vals["iyz"], vals["izz"]]])
    eig = np.linalg.eigvalsh(inertia)
    scale = 1e-9 * float(np.max(np.abs(eig)))
    a, b, c = eig
    if eig[0] < -scale or a + b < c - scale:
        raise FJRInputError(src, where, "is not physically valid: the inertia matrix must be positive "
                            f"semidefinite with principal moments obeying the triangle inequality, got "
                            f"principal moments {[float(f'{e:.6g}') for e in eig]} kg m^2")
    return {"origin": _origin(inertial, src, where), "mass": {"value": repr(mass)},
            "inertia": {k: repr(v) for k, v in vals.items()}}


def reduced_chain_urdf(path: Path, base_link: str, tip_link: str, joint_names: tuple[str, ...],
                       src: str, text: str | None = None) -> tuple[str, tuple[str, ...]]:
    """Check the chain ``base_link`` .. ``tip_link`` and write the URDF of the subtree of ``base_link``.

    Parameters
    ----------
    path : pathlib.Path
        The URDF file.
    base_link, tip_link : str
        Ends of the chain.
    joint_names : tuple of str
        The actuated joints as given in the robot file (``[[joint]] name``).
    src : str
        The robot file, for messages.
    text : str, optional
        The URDF's content (then ``path`` is not read).

    Returns
    -------
    (str, tuple of str)
        The reduced URDF (links with inertials only; chain joints as they are, fixed joints
        fixed, other movable joints turned fixed) and the names of those locked joints.
    """
    try:
        root = ET.fromstring(path.read_bytes() if text is None else text.encode("utf-8"))
    except OSError as exc:
        raise FJRInputError(src, "urdf", f"cannot read {path}: {exc.strerror or exc}") from None
    except ET.ParseError as exc:
        raise FJRInputError(src, "urdf", f"{path} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise FJRInputError(src, "urdf", f"{path} is not a URDF (root element <{root.tag}>, expected <robot>)")
    links = {str(el.get("name")): el for el in root.findall("link")}
    joints = {str(el.get("name")): el for el in root.findall("joint")}
    parent_of: dict[str, ET.Element] = {}
    children: dict[str, list[ET.Element]] = {}
    for j in joints.values():
        parent, child = _sub(j, "parent", "link"), _sub(j, "child", "link")
        if parent is None or child is None:
            raise FJRInputError(src, "urdf", f"joint {j.get('name')!r} of {path.name} needs <parent link> and "
                                "<child link>")
        if child in parent_of:
            raise FJRInputError(src, "urdf", f"link {child!r} of {path.name} is the child of two joints "
                                f"({parent_of[child].get('name')!r}, {j.get('name')!r}); a URDF is a tree")
        parent_of[child] = j
        children.setdefault(parent, []).append(j)
    for key, link in (("base_link", base_link), ("tip_link", tip_link)):
        if not isinstance(link, str) or link not in links:
            raise FJRInputError(src, key, f"{link!r} is not a link of {path.name} "
                                f"(links: {', '.join(sorted(str(k) for k in links))})")
    chain: list[ET.Element] = []
    node, seen = tip_link, {tip_link}
    while node != base_link:
        if node not in parent_of:
            raise FJRInputError(src, "tip_link", f"{tip_link!r} is not below base_link {base_link!r} in {path.name}")
        chain.insert(0, parent_of[node])
        node = str(_sub(parent_of[node], "parent", "link"))
        if node in seen:
            raise FJRInputError(src, "urdf", f"the joints of {path.name} form a cycle through link {node!r}; "
                                "a URDF is a tree")
        seen.add(node)
    movable = []
    for j in chain:
        kind = j.get("type")
        if kind == "fixed":
            continue
        if kind not in CHAIN_JOINT_TYPES:
            raise FJRInputError(src, "urdf", f"joint {j.get('name')!r} of the chain {base_link} .. {tip_link} is "
                                f"{kind!r}; only revolute and continuous joints (and fixed ones) are supported")
        movable.append(str(j.get("name")))
    for i, name in enumerate(joint_names, start=1):
        if name not in joints:
            raise FJRInputError(src, f"joint[{i}].name", f"{name!r} is not a joint of {path.name}")
        if name not in movable:
            raise FJRInputError(src, f"joint[{i}].name", f"{name!r} is not a movable joint of the chain "
                                f"{base_link} .. {tip_link} (those are: {', '.join(movable)})")
    if tuple(joint_names) != tuple(movable):
        raise FJRInputError(src, "joint", f"the [[joint]] tables must name the chain's movable joints once each, "
                            f"base to tip: {', '.join(movable)}; got {', '.join(joint_names)}")
    # the subtree of base_link
    keep_links: list[str] = [base_link]
    keep_joints: list[ET.Element] = []
    stack = [base_link]
    while stack:
        for j in children.get(stack.pop(), []):
            child = str(_sub(j, "child", "link"))
            if child not in links:
                raise FJRInputError(src, "urdf", f"joint {j.get('name')!r} names an unknown child link {child!r}")
            if child in keep_links:
                raise FJRInputError(src, "urdf", f"the joints of {path.name} form a cycle through link {child!r}; "
                                    "a URDF is a tree")
            keep_joints.append(j)
            keep_links.append(child)
            stack.append(child)
    inertials = {name: _check_inertial(links[name], src) for name in keep_links}
    out = ET.Element("robot", {"name": root.get("name", "robot")})
    for name in keep_links:
        link_el = ET.SubElement(out, "link", {"name": name})
        inertial = inertials[name]
        if inertial is not None:
            new = ET.SubElement(link_el, "inertial")
            for tag in ("origin", "mass", "inertia"):
                ET.SubElement(new, tag, inertial[tag])
    locked = []
    for j in keep_joints:
        name = str(j.get("name"))
        kind = j.get("type", "")
        if name not in joint_names and kind != "fixed":
            locked.append(name)
            kind = "fixed"
        joint_el = ET.SubElement(out, "joint", {"name": name, "type": kind})
        for tag in ("parent", "child"):
            ET.SubElement(joint_el, tag, {"link": str(_sub(j, tag, "link"))})
        # every number written out: the dynamics library reads no defaults (an absent origin or axis,
        # or an axis without xyz, made adam fail with a traceback)
        ET.SubElement(joint_el, "origin", _origin(j, src, f"joint {name!r}"))
        if kind in CHAIN_JOINT_TYPES:
            axis = _floats(_sub(j, "axis", "xyz"), 3, (1.0, 0.0, 0.0), src, f"joint {name!r} axis")
            if not abs(float(np.linalg.norm(axis)) - 1.0) < 1e-6:
                raise FJRInputError(src, "urdf", f"joint {name!r} axis {axis} is not a unit vector")
            ET.SubElement(joint_el, "axis", {"xyz": _text(axis)})
            ET.SubElement(joint_el, "limit", {"effort": "0", "velocity": "0", "lower": "-1e9", "upper": "1e9"})
    return ET.tostring(out, encoding="unicode"), tuple(locked)


# --------------------------------------------------------------------------- robot file
_TOP_FIELDS = ("name", "urdf", "base_link", "tip_link", "gravity", "joint", "sensors", "identification")
"""Top-level fields of a URDF-backed robot file (``identification``, the provenance table that
``fjr identify`` writes, is accepted and ignored)."""


def parse_urdf_robot(data: dict[str, Any], source: str = API, base_dir: Path | None = None) -> UrdfRobotDescription:
    """Build a :class:`UrdfRobotDescription` from a parsed robot TOML with an ``urdf`` field.

    Parameters
    ----------
    data : dict
        The TOML document (schema in docs/guide/robot-file.md, "Arms that are not planar chains").
    source : str
        Name used in error messages (the file path).
    base_dir : pathlib.Path, optional
        Directory a relative ``urdf`` path is resolved against (the robot file's); default
        the current directory.

    Raises
    ------
    FJRInputError
        Naming the source, the field and the reason.
    """
    top = take(data, _TOP_FIELDS, ("name", "urdf", "base_link", "tip_link", "joint"), source, "", word="field")
    for key in ("urdf", "base_link", "tip_link"):
        if not isinstance(top[key], str) or not top[key]:
            raise FJRInputError(source, key, f"must be a non-empty string, got {top[key]!r}")
    urdf = Path(top["urdf"])
    if not urdf.is_absolute():
        urdf = (base_dir or Path.cwd()) / urdf
    if not urdf.is_file():
        raise FJRInputError(source, "urdf", f"URDF file {urdf} does not exist")
    if not isinstance(top["joint"], list) or not all(isinstance(j, dict) for j in top["joint"]):
        raise FJRInputError(source, "joint", "must be an array of tables ([[joint]])")
    joints = []
    for i, tab in enumerate(top["joint"], start=1):
        prefix = f"joint[{i}]."
        raw = take(tab, ("name", *DRIVE_FIELDS), ("name", *DRIVE_REQUIRED), source, prefix, word="field")
        name = raw.pop("name")
        if not isinstance(name, str) or not name:
            raise FJRInputError(source, prefix + "name", f"must be a non-empty string, got {name!r}")
        for key, value in raw.items():
            if not is_number(value):
                raise FJRInputError(source, prefix + key, f"must be a number, got {type(value).__name__} {value!r}")
        joints.append(UrdfJoint(name, DriveSpec(**{k: float(v) for k, v in raw.items()})))
    sensors = parse_sensors(top["sensors"], source) if "sensors" in top else None
    gravity = gravity_vector(top.get("gravity", DEFAULT_GRAVITY), source)
    return UrdfRobotDescription(name=top["name"], urdf=urdf.resolve(), base_link=top["base_link"],
                                tip_link=top["tip_link"], joints=tuple(joints),
                                gravity_vector=gravity, sensors=sensors, source=source)


def load_urdf_robot(path: str | Path) -> UrdfRobotDescription:
    """Load a URDF-backed robot file (the ``urdf`` path is relative to the file)."""
    path = Path(path)
    return parse_urdf_robot(read_toml(path), str(path), path.parent)
