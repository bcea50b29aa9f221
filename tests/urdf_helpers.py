"""Helpers of the URDF tests: a planar chain written as a URDF, the Panda of example-robot-data."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np

from fjr_symbolic.robot import RobotDescription

PANDA_URDF = "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
SO100_URDF = "cmeel.prefix/share/example-robot-data/robots/so_arm_description/urdf/so100.urdf"
DRIVE_KEYS = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb",
              "torque_limit", "gear_ratio")


def package_urdf(relative: str) -> Path:
    """A URDF shipped by the example-robot-data wheel (its files live under cmeel.prefix)."""
    return Path(str(importlib.metadata.distribution("example-robot-data").locate_file(relative)))


def planar_urdf(robot: RobotDescription) -> str:
    """The planar chain as a URDF: revolute joints about y, links along -z, gravity along -z.

    Written by hand from the planar schema (link k: mass m_k, centre of mass at (0, 0, -lc_k),
    inertia I_k about y; joint k+1 at (0, 0, -l_k)), independent of fjr_symbolic.model.
    """
    parts = ['<robot name="planar">', '<link name="base"/>']
    for k, j in enumerate(robot.joints, start=1):
        inertia = j.link_inertia
        parts.append(f'<link name="link{k}"><inertial><origin xyz="0 0 {-j.link_com!r}" rpy="0 0 0"/>'
                     f'<mass value="{j.link_mass!r}"/><inertia ixx="{inertia!r}" ixy="0" ixz="0" iyy="{inertia!r}" '
                     f'iyz="0" izz="{0.5 * inertia!r}"/></inertial></link>')
        parent = "base" if k == 1 else f"link{k - 1}"
        z = 0.0 if k == 1 else -robot.joints[k - 2].link_length
        parts.append(f'<joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="link{k}"/>'
                     f'<origin xyz="0 0 {z!r}" rpy="0 0 0"/><axis xyz="0 1 0"/>'
                     f'<limit effort="100" lower="-3.2" upper="3.2" velocity="10"/></joint>')
    parts.append(f'<link name="tip"/><joint name="tip_joint" type="fixed"><parent link="link{robot.n}"/>'
                 f'<child link="tip"/><origin xyz="0 0 {-robot.joints[-1].link_length!r}"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def drive_lines(drive: object) -> list[str]:
    """TOML lines of a DriveSpec (inf torque limit left out)."""
    out = []
    for key in DRIVE_KEYS:
        value = float(getattr(drive, key))
        if np.isfinite(value):
            out.append(f"{key} = {value!r}")
    return out


def sensors_lines(robot: object) -> list[str]:
    """The [sensors] table of a robot, if any."""
    sensors = getattr(robot, "sensors", None)
    if sensors is None:
        return []
    lines = ["[sensors]", f"motor_counts_per_rev = {list(sensors.motor_counts_per_rev)}",
             f"link_counts_per_rev = {list(sensors.link_counts_per_rev)}"]
    if sensors.velocity_filter:
        lines.append(f"velocity_filter = {sensors.velocity_filter!r}")
    return lines


def write_planar_urdf_robot(robot: RobotDescription, folder: Path) -> Path:
    """``folder/planar.urdf`` and ``folder/planar_urdf.toml`` equivalent to the planar ``robot``."""
    (folder / "planar.urdf").write_text(planar_urdf(robot))
    lines = [f'name = "{robot.name}"', 'urdf = "planar.urdf"', 'base_link = "base"', 'tip_link = "tip"',
             f"gravity = [0.0, 0.0, {-robot.gravity!r}]", ""]
    for k, j in enumerate(robot.joints, start=1):
        lines += ["[[joint]]", f'name = "j{k}"', *drive_lines(j.drive), ""]
    lines += sensors_lines(robot)
    path = folder / "planar_urdf.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_panda_robot(folder: Path, stiffness: tuple[float, ...] = (3000.0,) * 4 + (400.0,) * 3,
                      motor_inertia: tuple[float, ...] = (0.3,) * 4 + (0.05,) * 3, extra: str = "") -> Path:
    """A series-elastic Panda (7 revolute joints, fingers locked) from example-robot-data's URDF."""
    lines = ['name = "panda-sea"', f'urdf = "{package_urdf(PANDA_URDF)}"', 'base_link = "panda_link0"',
             'tip_link = "panda_hand"', extra, ""]
    limits = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
    for k in range(1, 8):
        lines += ["[[joint]]", f'name = "panda_joint{k}"', f"stiffness = {stiffness[k - 1]!r}",
                  f"motor_inertia = {motor_inertia[k - 1]!r}",
                  "motor_viscous = 0.5", "motor_coulomb = 0.2", "link_viscous = 0.05", "link_coulomb = 0.05",
                  f"torque_limit = {limits[k - 1]!r}", ""]
    lines += ["[sensors]", f"motor_counts_per_rev = {[2 ** 20] * 7}", f"link_counts_per_rev = {[2 ** 19] * 7}"]
    path = folder / "panda_sea.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


SO100_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")


def write_so100_robot(folder: Path, stiffness: float = 20.0, motor_inertia: float = 0.01, joints: int = 5,
                      sensors: bool = False, urdf: Path | None = None, name: str | None = None,
                      drive_factors: tuple[float, ...] = (1.0,) * 6) -> Path:
    """A series-elastic SO-100 from example-robot-data: 5 revolute joints base .. gripper (the jaw
    locked), or the first ``joints`` of them (the links beyond locked at 0).

    ``sensors`` adds the identification issue's encoders (1.6e6 motor / 65,536 link counts per
    revolution); ``urdf`` another URDF of the same arm (a prior's); ``drive_factors`` scale the six
    drive values (stiffness, motor inertia, motor viscous and Coulomb, link viscous and Coulomb)."""
    tip = ("shoulder", "upper_arm", "lower_arm", "wrist", "gripper")[joints - 1]
    name = name or f"so100-sea-{joints}"
    lines = [f'name = "{name}"', f'urdf = "{urdf or package_urdf(SO100_URDF)}"', 'base_link = "base"',
             f'tip_link = "{tip}"', ""]
    k, j, bm, fm, bl, fl = (f * v for f, v in zip(drive_factors, (stiffness, motor_inertia, 0.02, 0.01, 0.002, 0.002)))
    for joint in SO100_JOINTS[:joints]:
        lines += ["[[joint]]", f'name = "{joint}"', f"stiffness = {k!r}", f"motor_inertia = {j!r}",
                  f"motor_viscous = {bm!r}", f"motor_coulomb = {fm!r}", f"link_viscous = {bl!r}",
                  f"link_coulomb = {fl!r}", "torque_limit = 3.0", ""]
    if sensors:
        lines += ["[sensors]", f"motor_counts_per_rev = {[1_600_000] * joints}",
                  f"link_counts_per_rev = {[65536] * joints}", ""]
    path = folder / f"{name.replace('-', '_')}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_so100_prior(folder: Path, joints: int = 3) -> Path:
    """A prior of the SO-100 for identification: its URDF with every link's mass and inertia scaled by
    a fixed factor between 0.7 and 1.4 (centres of mass kept), drives guessed 0.7-1.4 times off, the
    issue's encoders."""
    import xml.etree.ElementTree as ET

    root = ET.parse(package_urdf(SO100_URDF)).getroot()
    factors = (1.3, 0.75, 1.4, 0.7, 1.2, 0.8, 1.1)
    for link, f in zip(root.findall("link"), factors * 4):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        mass.set("value", repr(f * float(mass.get("value"))))  # type: ignore[union-attr]
        inertia = inertial.find("inertia")
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            inertia.set(key, repr(f * float(inertia.get(key, "0"))))  # type: ignore[union-attr]
    (folder / "so100_prior.urdf").write_text(ET.tostring(root, encoding="unicode"))
    return write_so100_robot(folder, joints=joints, sensors=True, urdf=folder / "so100_prior.urdf",
                             name="so100-prior", drive_factors=(1.3, 0.75, 1.4, 0.7, 1.3, 0.8))
