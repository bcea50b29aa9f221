"""Generate the spatial (URDF) arms of the identification tests (run once, then never adjusted).

    python tests/data/identify_urdf/make_arms.py

Three seeded random 3-joint arms, each a URDF plus a true robot file and a prior robot file:

* ``dev_yse``: a yaw-shoulder-elbow arm (vertical first axis, two horizontal pitch axes),
  the arm the URDF identification was developed on (with the SO-100 of example-robot-data);
* ``heldout_vertical``: another draw of the same kind (vertical first axis): held out;
* ``heldout_offdiag``: a pitch-roll-pitch arm whose link inertias have off-diagonal terms
  (principal axes rotated by random angles) and a tool flange fixed to the last link:
  held out.

The held-out files were generated before the identification was written and are never
adjusted; nothing in the identification was chosen on them.  Each true arm has Coulomb and
viscous friction on both sides and the issue's encoders (65,536 link counts, 1.6e6 motor
counts per link-side revolution); its springs are 1.5-4 times the A1 bound of its chain.
The prior of each arm has the true geometry (joint origins, axes, limits: what a CAD model
or a tape measure gives) and the true torque limits and sensors; its inertials are a
rough guess (masses off by factors 0.6-1.6, centres of mass on the link axis at mid-link,
the diagonal inertia of a uniform rod) and its drive values are off by factors 0.6-1.6.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot

HERE = Path(__file__).parent
ARMS = (("dev_yse", "vertical", 2201), ("heldout_vertical", "vertical", 2202),
        ("heldout_offdiag", "offdiag", 2203))
GRAVITY = 9.81
DRIVE_KEYS = ("motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")


def rotation(rpy: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def box_inertia(mass: float, dims: np.ndarray) -> np.ndarray:
    """Inertia of a solid box about its centre, axes along its edges [kg m^2]."""
    a, b, c = dims
    return mass / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def draw(kind: str, rng: np.random.Generator) -> dict:
    """Geometry and inertials of one arm: joints (origin, axis), links (mass, com, inertia), tool."""
    lengths = rng.uniform(0.15, 0.4, 3)
    masses = np.sort(rng.uniform(0.4, 2.5, 3))[::-1]
    if kind == "vertical":
        # joint 1 about z at the base; link 1 a short column; joints 2, 3 about y; links 2, 3 along x
        h1 = rng.uniform(0.08, 0.2)
        joints = [((0.0, 0.0, 0.05), (0.0, 0.0, 1.0)),
                  ((0.0, rng.uniform(-0.05, 0.05), h1), (0.0, 1.0, 0.0)),
                  ((lengths[1], rng.uniform(-0.04, 0.04), 0.0), (0.0, 1.0, 0.0))]
        axes_of_links = [np.array([0.0, 0.0, h1]), np.array([lengths[1], 0, 0]), np.array([lengths[2], 0, 0])]
        tool = None
    else:
        # joint 1 about y (horizontal), joint 2 about the link's own axis (roll), joint 3 about y;
        # the links hang along -z at q = 0; a tool flange is fixed to link 3
        joints = [((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                  ((rng.uniform(-0.03, 0.03), 0.0, -lengths[0]), (0.0, 0.0, 1.0)),
                  ((0.0, rng.uniform(-0.03, 0.03), -lengths[1]), (0.0, 1.0, 0.0))]
        axes_of_links = [np.array([0, 0, -lengths[0]]), np.array([0, 0, -lengths[1]]), np.array([0, 0, -lengths[2]])]
        tool = {"origin": (0.0, 0.0, -lengths[2]), "mass": float(rng.uniform(0.1, 0.4)),
                "com": (float(rng.uniform(-0.01, 0.01)), 0.0, float(-rng.uniform(0.01, 0.04)))}
    links = []
    for k in range(3):
        seg = axes_of_links[k]
        length = float(np.linalg.norm(seg))
        com = seg * rng.uniform(0.3, 0.7) + rng.uniform(-0.1, 0.1, 3) * length
        dims = np.abs(seg) + rng.uniform(0.03, 0.08, 3)
        inertia = box_inertia(masses[k], dims)
        if kind == "offdiag":
            R = rotation(rng.uniform(-0.6, 0.6, 3))
            inertia = R @ inertia @ R.T
        links.append({"mass": float(masses[k]), "com": com, "inertia": inertia})
    if tool is not None:
        tool["inertia"] = box_inertia(tool["mass"], np.array([0.06, 0.06, 0.04]))
    return {"joints": joints, "links": links, "tool": tool, "segments": axes_of_links}


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray) -> str:
    c = " ".join(repr(float(x)) for x in com)
    i = {key: repr(float(inertia[a, b])) for key, a, b in (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2),
                                                           ("iyy", 1, 1), ("iyz", 1, 2), ("izz", 2, 2))}
    return (f'<inertial><origin xyz="{c}" rpy="0 0 0"/><mass value="{float(mass)!r}"/>'
            f'<inertia ixx="{i["ixx"]}" ixy="{i["ixy"]}" ixz="{i["ixz"]}" '
            f'iyy="{i["iyy"]}" iyz="{i["iyz"]}" izz="{i["izz"]}"/></inertial>')


def urdf(name: str, arm: dict, limits: list[tuple[float, float, float, float]]) -> str:
    parts = ['<?xml version="1.0"?>', f'<robot name="{name}">',
             '  <link name="base">' + _inertial(2.0, np.zeros(3), np.eye(3) * 0.01)
             + '<visual><geometry><cylinder radius="0.06" length="0.05"/></geometry></visual></link>']
    for k, ((xyz, axis), link) in enumerate(zip(arm["joints"], arm["links"]), start=1):
        parent = "base" if k == 1 else f"link{k - 1}"
        lo, hi, vel, eff = limits[k - 1]
        parts.append(f'  <joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="link{k}"/>'
                     f'<origin xyz="{" ".join(repr(float(x)) for x in xyz)}" rpy="0 0 0"/>'
                     f'<axis xyz="{" ".join(repr(float(x)) for x in axis)}"/>'
                     f'<limit lower="{lo!r}" upper="{hi!r}" velocity="{vel!r}" effort="{eff!r}"/></joint>')
        seg = arm["segments"][k - 1]
        parts.append(f'  <link name="link{k}">' + _inertial(link["mass"], link["com"], link["inertia"])
                     + f'<visual><origin xyz="{" ".join(repr(float(x / 2)) for x in seg)}"/><geometry>'
                     f'<box size="0.04 0.04 0.04"/></geometry></visual></link>')
    tool = arm["tool"]
    if tool is not None:
        parts.append('  <joint name="flange" type="fixed"><parent link="link3"/><child link="tool"/>'
                     f'<origin xyz="{" ".join(repr(float(x)) for x in tool["origin"])}" rpy="0 0 0"/></joint>')
        parts.append('  <link name="tool">' + _inertial(tool["mass"], np.array(tool["com"]), tool["inertia"])
                     + "</link>")
        tip = "tool"
    else:
        parts.append(f'  <joint name="tip_joint" type="fixed"><parent link="link3"/><child link="tip"/>'
                     f'<origin xyz="{" ".join(repr(float(x)) for x in arm["segments"][2])}" rpy="0 0 0"/></joint>')
        parts.append('  <link name="tip"/>')
        tip = "tip"
    parts.append("</robot>")
    arm["tip"] = tip
    return "\n".join(parts) + "\n"


def robot_toml(name: str, urdf_file: str, tip: str, drives: dict[str, np.ndarray], comment: str) -> str:
    lines = [f"# {comment}", f'name = "{name}"', f'urdf = "{urdf_file}"', 'base_link = "base"',
             f'tip_link = "{tip}"', f"gravity = [0.0, 0.0, {-GRAVITY!r}]", ""]
    for k in range(3):
        lines += ["[[joint]]", f'name = "j{k + 1}"']
        for key, v in drives.items():
            lines.append(f"{key} = {float(v[k])!r}")
        lines.append("")
    lines += ["[sensors]", f"motor_counts_per_rev = {[1_600_000] * 3}", f"link_counts_per_rev = {[65536] * 3}", ""]
    return "\n".join(lines)


def chain_properties(path: Path) -> tuple[float, np.ndarray, np.ndarray]:
    """(A1 bound of the chain [Nm/rad], max |g_i| and max M_ii over seeded random q) of a robot file."""
    model = build_model(load_robot(path))
    f = ca.Function("f", [model.q], [model.g, ca.diag(model.M)])
    qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (3, 2000))
    g, m = (np.array(v) for v in f.map(2000)(qs))
    return model.jg_bound, np.abs(g).max(axis=1), m.max(axis=1)


def prior_arm(arm: dict, rng: np.random.Generator) -> dict:
    """The prior's guess of the inertials: true geometry, masses off, com mid-link on the axis, rod inertia."""
    links = []
    for link, seg in zip(arm["links"], arm["segments"]):
        m = link["mass"] * rng.uniform(0.6, 1.6)
        length = float(np.linalg.norm(seg))
        u = np.abs(seg) / length
        rod = m * length ** 2 / 12
        inertia = np.diag(rod * (1 - u) + 1e-3 * m * length ** 2)   # small about the rod's own axis
        links.append({"mass": float(m), "com": seg / 2, "inertia": inertia})
    tool = None
    if arm["tool"] is not None:
        tool = dict(arm["tool"], mass=arm["tool"]["mass"] * rng.uniform(0.6, 1.6), com=(0.0, 0.0, -0.02))
        tool["inertia"] = box_inertia(tool["mass"], np.array([0.05, 0.05, 0.05]))
    return {"joints": arm["joints"], "links": links, "tool": tool, "segments": arm["segments"]}


def main() -> None:
    for name, kind, seed in ARMS:
        rng = np.random.default_rng(seed)
        arm = draw(kind, rng)
        limits = [(-math.pi, math.pi, 4.0, 1000.0)] * 3
        (HERE / f"{name}.urdf").write_text(urdf(name, arm, limits))
        stiff = {"stiffness": np.full(3, 1e6), "motor_inertia": rng.uniform(0.01, 0.12, 3),
                 "motor_viscous": rng.uniform(0.02, 0.2, 3), "motor_coulomb": rng.uniform(0.02, 0.3, 3),
                 "link_viscous": rng.uniform(0.003, 0.03, 3), "link_coulomb": rng.uniform(0.005, 0.05, 3)}
        probe = HERE / f"{name}.toml"
        probe.write_text(robot_toml(name, f"{name}.urdf", arm["tip"], stiff, "probe"))
        zeta, gmax, mmax = chain_properties(probe)
        true = dict(stiff, stiffness=zeta * rng.uniform(1.5, 4.0, 3))
        effort = np.ceil(2.5 * gmax + 10 * (mmax + true["motor_inertia"]) + 1.0)
        true["torque_limit"] = effort
        limits = [(float(-rng.uniform(2.6, 3.0)), float(rng.uniform(2.6, 3.0)), float(rng.uniform(3.0, 5.0)),
                   float(effort[k])) for k in range(3)]
        (HERE / f"{name}.urdf").write_text(urdf(name, arm, limits))
        note = f"spatial arm of the identification tests (tests/data/identify_urdf/make_arms.py, seed {seed})"
        probe.write_text(robot_toml(name, f"{name}.urdf", arm["tip"], true, note))
        while True:
            prior = prior_arm(arm, rng)
            drives = {k: true[k] * rng.uniform(0.6, 1.6, 3) for k in ("stiffness", *DRIVE_KEYS)}
            drives["torque_limit"] = effort
            (HERE / f"{name}_prior.urdf").write_text(urdf(f"{name}-prior", prior, limits))
            path = HERE / f"{name}_prior.toml"
            path.write_text(robot_toml(f"{name}-prior", f"{name}_prior.urdf", arm["tip"], dict(drives, stiffness=np.full(
                3, 1e6)), "probe"))
            zeta_p = chain_properties(path)[0]
            if drives["stiffness"].min() > 1.2 * zeta_p:
                path.write_text(robot_toml(f"{name}-prior", f"{name}_prior.urdf", arm["tip"], drives,
                                           "its prior: geometry, torque limits and sensors true, the rest guessed"))
                break


if __name__ == "__main__":
    main()
