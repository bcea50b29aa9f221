"""The identified URDF: a copy of the prior's URDF with the identified inertials, geometry untouched.

Each moving body k of the chain is the child link of joint k plus the links rigidly attached
to it in the chain URDF (fixed joints, and movable joints outside the chain, locked at 0):
:func:`chain_bodies`.  The data determine only the body's total inertia (Pinocchio merges
the links the same way), so the copy carries it on the child link, in the child link's frame
(``origin xyz`` = the centre of mass, ``rpy = 0``, the inertia about the centre of mass), and
the inertials of the other links of the body are replaced by a comment saying where they went.

Everything else is byte for byte the prior's file: the edits are spliced into the original
text at the positions the XML parser (``xml.parsers.expat``) reports, so joint origins, axes,
names, limits, visuals, collisions, comments and formatting are untouched
(:func:`identified_urdf_text`).  Only when the copy is written into another directory are
relative mesh and texture file names rewritten to point at the same files
(:func:`relocate_files`).
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
import xml.parsers.expat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fjr_symbolic.identify.urdf_regressor import body_columns
from fjr_symbolic.robot import DriveSpec, UrdfJoint, UrdfRobotDescription

_DRIVE = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")


@dataclass(frozen=True)
class ChainBody:
    """One moving body of a URDF chain."""

    joint: str
    """The actuated URDF joint that moves it."""
    link: str
    """That joint's child link (the body's frame)."""
    merged: tuple[str, ...]
    """The other links rigidly attached to it in the chain URDF that carry an inertial."""


def chain_bodies(robot: UrdfRobotDescription) -> tuple[ChainBody, ...]:
    """The moving bodies of the robot's chain, base to tip (module docstring)."""
    root = ET.fromstring(robot.chain_urdf)
    with_inertial = {str(link.get("name")) for link in root.findall("link") if link.find("inertial") is not None}

    def end(joint: ET.Element, tag: str) -> str:
        el = joint.find(tag)
        return "" if el is None else str(el.get("link"))

    rigid: dict[str, list[str]] = {}
    child_of = {}
    for j in root.findall("joint"):
        child_of[str(j.get("name"))] = end(j, "child")
        if str(j.get("name")) not in robot.joint_names:
            rigid.setdefault(end(j, "parent"), []).append(end(j, "child"))
    out = []
    for name in robot.joint_names:
        link = child_of[name]
        merged, stack = [], list(rigid.get(link, []))
        while stack:
            other = stack.pop(0)
            if other in with_inertial:
                merged.append(other)
            stack += rigid.get(other, [])
        out.append(ChainBody(joint=name, link=link, merged=tuple(merged)))
    return tuple(out)


def body_inertial(params: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """``(m, c, I_c)`` of a body from its ten parameters (m, m c, I about the frame origin).

    ``c = (m c) / m`` and ``I_c = I - m (|c|^2 1 - c c^T)`` (parallel-axis theorem) [kg, m, kg m^2].
    """
    m = float(params[0])
    c = np.asarray(params[1:4], dtype=float) / m
    ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in params[4:10])
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return m, c, inertia - m * (float(c @ c) * np.eye(3) - np.outer(c, c))


def inertial_xml(m: float, c: np.ndarray, inertia: np.ndarray, note: str) -> str:
    """An ``<inertial>`` element (``repr`` of every float: it parses back to the same numbers)."""
    xyz = " ".join(repr(float(x)) for x in c)
    i = {key: repr(float(inertia[a, b])) for key, a, b in (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2),
                                                           ("iyy", 1, 1), ("iyz", 1, 2), ("izz", 2, 2))}
    return (f'<inertial><!-- {note} --><origin xyz="{xyz}" rpy="0 0 0"/><mass value="{m!r}"/>'
            f'<inertia ixx="{i["ixx"]}" ixy="{i["ixy"]}" ixz="{i["ixz"]}" iyy="{i["iyy"]}" iyz="{i["iyz"]}" '
            f'izz="{i["izz"]}"/></inertial>')


@dataclass
class _Span:
    start: int
    end: int = -1
    empty: bool = False


def _element_spans(data: bytes) -> tuple[dict[str, _Span], dict[str, _Span]]:
    """Byte spans of each top-level ``<link>`` (by name) and of its first ``<inertial>``."""
    links: dict[str, _Span] = {}
    inertials: dict[str, _Span] = {}
    parser = xml.parsers.expat.ParserCreate()
    stack: list[tuple[str, _Span]] = []
    current = [""]

    def tag_end(start: int) -> int:
        return data.index(b">", start) + 1

    def start(name: str, attrs: dict[str, str]) -> None:
        idx = parser.CurrentByteIndex
        span = _Span(idx, empty=data[idx:tag_end(idx)].rstrip().endswith(b"/>"))
        if name == "link" and len(stack) == 1:
            current[0] = attrs.get("name", "")
            links[current[0]] = span
        elif name == "inertial" and len(stack) == 2 and stack[-1][0] == "link" and current[0] not in inertials:
            inertials[current[0]] = span
        stack.append((name, span))

    def end(name: str) -> None:
        _, span = stack.pop()
        span.end = tag_end(span.start) if span.empty else tag_end(parser.CurrentByteIndex)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.Parse(data, True)
    return links, inertials


def identified_urdf_text(prior: UrdfRobotDescription, pi: np.ndarray, note: str = "identified by fjr identify"
                         ) -> str:
    """The prior's URDF text with each chain body's inertial set from the lumped vector ``pi`` (module docstring)."""
    data = prior.urdf_source().encode("utf-8")
    links, inertials = _element_spans(data)
    n = prior.n
    edits: list[tuple[int, int, bytes]] = []
    for k, body in enumerate(chain_bodies(prior)):
        m, c, inertia = body_inertial(np.asarray(pi, dtype=float)[body_columns(n, k)])
        text = inertial_xml(m, c, inertia, note + (f"; includes {', '.join(body.merged)}" if body.merged else ""))
        if body.link in inertials:
            span = inertials[body.link]
            edits.append((span.start, span.end, text.encode()))
        else:
            span = links[body.link]
            head = data[span.start:data.index(b">", span.start) + 1]
            if span.empty:
                opened = head[:head.rindex(b"/")].rstrip() + b">"
                edits.append((span.start, span.end, opened + text.encode() + b"</link>"))
            else:
                edits.append((span.start + len(head), span.start + len(head), text.encode()))
        for other in body.merged:
            span = inertials[other]
            edits.append((span.start, span.end, f"<!-- inertial lumped into link '{body.link}' by fjr identify "
                                                "(rigidly attached in the chain) -->".encode()))
    for start, end, new in sorted(edits, reverse=True):
        data = data[:start] + new + data[end:]
    return data.decode("utf-8")


_FILENAME = re.compile(rb"""(\bfilename\s*=\s*)(["'])(.*?)\2""", re.S)


def relocate_files(text: str, source_dir: Path, target_dir: Path) -> str:
    """``text`` with every relative ``filename`` attribute (meshes, textures) rewritten so that a copy in
    ``target_dir`` names the same files as the original in ``source_dir``; URLs (``package://``,
    ``file://``) and absolute paths are kept."""
    source_dir, target_dir = Path(source_dir).resolve(), Path(target_dir).resolve()
    if source_dir == target_dir:
        return text

    def fix(match: re.Match[bytes]) -> bytes:
        name = match.group(3).decode("utf-8")
        if "://" in name or os.path.isabs(name) or not name:
            return match.group(0)
        new = os.path.relpath(source_dir / name, target_dir).replace(os.sep, "/")
        return match.group(1) + match.group(2) + new.encode("utf-8") + match.group(2)

    data = text.encode("utf-8")
    starts: list[int] = []
    parser = xml.parsers.expat.ParserCreate()
    parser.StartElementHandler = lambda name, attrs: starts.append(parser.CurrentByteIndex) if "filename" in attrs \
        else None
    parser.Parse(data, True)
    for start in reversed(starts):
        end = data.index(b">", start) + 1
        data = data[:start] + _FILENAME.sub(fix, data[start:end]) + data[end:]
    return data.decode("utf-8")


def urdf_robot_from_lumped(prior: UrdfRobotDescription, pi: np.ndarray, name: str | None = None,
                           source: str = "<identified>") -> UrdfRobotDescription:
    """The URDF-backed robot with the lumped parameters ``pi`` and the prior's geometry and measured fields.

    Its URDF is :func:`identified_urdf_text` held in memory (``urdf_text``; the nominal path is the
    prior's with ``-identified`` appended) until the files are written; the description is
    validated when built (every inertial physically valid).
    """
    n = prior.n
    pi = np.asarray(pi, dtype=float)
    offset = 10 * n
    joints = []
    for i, joint in enumerate(prior.joints):
        values = {kind: float(pi[offset + c * n + i]) for c, kind in enumerate(_DRIVE)}
        joints.append(UrdfJoint(joint.name, DriveSpec(**values, torque_limit=joint.drive.torque_limit,
                                                         gear_ratio=joint.drive.gear_ratio)))
    urdf = Path(prior.urdf).with_name(Path(prior.urdf).stem + "-identified.urdf")
    return UrdfRobotDescription(name=name or prior.name, urdf=urdf, base_link=prior.base_link,
                                tip_link=prior.tip_link, joints=tuple(joints), gravity_vector=prior.gravity_vector,
                                sensors=prior.sensors, source=source, urdf_text=identified_urdf_text(prior, pi))
