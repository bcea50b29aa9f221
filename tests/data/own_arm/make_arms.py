"""Generate the two "own arms" of the end-to-end test (run once, then never adjusted).

    python tests/data/own_arm/make_arms.py

A 3-joint and a 4-joint planar arm as a new user has them: link lengths, gear ratios, encoder
resolutions (counts per MOTOR revolution, the encoder on the motor shaft before the gear), the
velocity filter of the firmware and the torque limits are known; masses, inertias, stiffnesses
and frictions are not.  Each arm is a seeded random draw (seeds 2101 and 2102), different from
every robot the code was developed on; the report pipeline was developed on the shipped robots
and ``tests/data/identify`` only, and never tuned on these files.

For each arm ``NAME`` this writes

* ``NAME_true.toml`` -- the arm itself (what the logs were simulated with);
* ``NAME_prior.toml`` -- what the user knows: gravity, link lengths, gear ratios, torque limits,
  friction law and ``[sensors]`` true; every other value a rough guess (masses and drive values
  off by factors of 0.6-1.6, centres of mass at mid-link, uniform-rod inertias);
* ``NAME_A.csv.gz`` (fit, 30 s) and ``NAME_B.csv.gz`` (validation, 10 s: one period) -- logs at
  1 kHz of two excitations designed on the prior (``fjr excitation``'s method, 30 SLSQP
  iterations, seeds s and s + 1), rehearsed on the true arm with the motor-side PD on the
  encoders and 0.5 % torque noise (``fjr simulate --reference --torque-noise 0.005``); positions
  written to 1e-8 rad (below 0.1 % of the finest count), the torque to 6 significant digits (a
  logger's resolution), gzip compressed.

The simulator of the commit this was generated with had no ``gear_ratio``: the logs were
simulated with the link-side equivalent of each arm (motor counts per link-side revolution =
gear ratio x counts per motor revolution), which is how a ``gear_ratio`` file simulates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fjr_symbolic.identify import base_parameters, build_regressor, design_excitation, reference
from fjr_symbolic.robot import DriveSpec, FrictionSpec, JointSpec, RobotDescription, SensorSpec, gravity_hessian_bound
from fjr_symbolic.sim.excitation import rehearse

HERE = Path(__file__).parent
GRAVITY = 9.81
FIT_DURATION, VALIDATION_DURATION, DT, TORQUE_NOISE = 30.0, 10.0, 0.001, 0.005
ARMS = (
    # name, joints, seed, gear ratios, motor counts per motor revolution, link counts per revolution, filter [s]
    ("arm3", 3, 2101, (100, 100, 100), (4096, 4096, 4096), (65536, 65536, 65536), 0.002),
    ("arm4", 4, 2102, (120, 100, 100, 50), (8192, 8192, 4096, 4096), (131072, 131072, 65536, 65536), 0.001),
)
LINK_KEYS = ("link_mass", "link_length", "link_com", "link_inertia")
DRIVE_KEYS = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb",
              "torque_limit")


def gravity_coefficients(m: np.ndarray, lc: np.ndarray, ll: np.ndarray) -> np.ndarray:
    outboard = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])
    return GRAVITY * (m * lc + ll * outboard)


def draw(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    ll = rng.uniform(0.15, 0.40, n)
    m = np.sort(rng.uniform(0.3, 3.0, n))[::-1]
    lc = rng.uniform(0.3, 0.7, n) * ll
    inertia = m * ll ** 2 * rng.uniform(0.03, 0.12, n)
    c = gravity_coefficients(m, lc, ll)
    stiffness = gravity_hessian_bound(c) * rng.uniform(1.5, 4.0, n)
    limit = np.ceil(2.5 * np.cumsum(c[::-1])[::-1] + 3.0)
    return {"link_mass": m, "link_length": ll, "link_com": lc, "link_inertia": inertia, "stiffness": stiffness,
            "motor_inertia": rng.uniform(0.01, 0.15, n), "motor_viscous": rng.uniform(0.02, 0.2, n),
            "motor_coulomb": rng.uniform(0.02, 0.3, n), "link_viscous": rng.uniform(0.003, 0.03, n),
            "link_coulomb": rng.uniform(0.005, 0.05, n), "torque_limit": limit}


def prior_of(true: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, np.ndarray]:
    n = true["link_mass"].size
    while True:
        p = dict(true)
        p["link_mass"] = true["link_mass"] * rng.uniform(0.6, 1.6, n)
        p["link_com"] = true["link_length"] / 2
        p["link_inertia"] = p["link_mass"] * true["link_length"] ** 2 / 12
        for key in ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb"):
            p[key] = true[key] * rng.uniform(0.6, 1.6, n)
        zeta = gravity_hessian_bound(gravity_coefficients(p["link_mass"], p["link_com"], p["link_length"]))
        if p["stiffness"].min() > 1.2 * zeta:
            return p


def link_side(name: str, values: dict[str, np.ndarray], gears: tuple[int, ...], motor_counts: tuple[int, ...],
              link_counts: tuple[int, ...], tf: float) -> RobotDescription:
    """The arm as the simulator of this commit reads it: motor counts per link-side revolution."""
    joints = tuple(JointSpec(**{k: float(values[k][i]) for k in LINK_KEYS},
                             drive=DriveSpec(**{k: float(values[k][i]) for k in DRIVE_KEYS}))
                   for i in range(values["link_mass"].size))
    sensors = SensorSpec(tuple(c * g for c, g in zip(motor_counts, gears)), link_counts, tf)
    return RobotDescription(name, GRAVITY, joints, sensors, FrictionSpec())


def toml(name: str, comment: str, values: dict[str, np.ndarray], gears: tuple[int, ...],
         motor_counts: tuple[int, ...], link_counts: tuple[int, ...], tf: float) -> str:
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f'name = "{name}"', f"gravity = {GRAVITY}", 'friction_model = "coulomb"', ""]
    for i in range(values["link_mass"].size):
        lines.append("[[joint]]")
        lines += [f"{key} = {float(values[key][i])!r}" for key in (*LINK_KEYS, *DRIVE_KEYS)]
        lines += [f"gear_ratio = {gears[i]}", ""]
    lines += ["[sensors]", f"motor_counts_per_rev = {list(motor_counts)}   # per motor revolution (before the gear)",
              f"link_counts_per_rev = {list(link_counts)}", f"velocity_filter = {tf}", ""]
    return "\n".join(lines)


def write_log(prior: RobotDescription, true: RobotDescription, path: Path, seed: int, duration: float) -> None:
    reg = build_regressor(prior)
    design = design_excitation(prior, reg, base_parameters(reg), max_iter=30, seed=seed)
    t, ref = reference(design.series, reg, prior, duration, DT)
    run = rehearse(true, t, ref, torque_noise=TORQUE_NOISE, seed=seed + 100)
    header, table = run.log_table()
    n = prior.n
    fmt = ["%.10g"] + ["%.8f"] * (2 * n) + ["%.6g"] * n   # q, theta to 5e-9 rad (< 0.1 % of a count), tau 6 digits
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt=fmt)  # .gz: numpy compresses
    print(f"{path.name}: condition {design.condition:.3g}, {t.size} rows")


def main() -> None:
    for name, n, seed, gears, motor_counts, link_counts, tf in ARMS:
        rng = np.random.default_rng(seed)
        true = draw(n, rng)
        prior = prior_of(true, rng)
        sensors = (gears, motor_counts, link_counts, tf)
        note = f"own arm of the end-to-end test (tests/data/own_arm/make_arms.py, seed {seed})"
        (HERE / f"{name}_true.toml").write_text(toml(name, note, true, *sensors))
        (HERE / f"{name}_prior.toml").write_text(toml(f"{name}-prior", note + "\nits prior: gravity, link lengths, "
                                                      "gears, torque limits, friction law and sensors true, the rest "
                                                      "guessed", prior, *sensors))
        true_robot, prior_robot = link_side(name, true, *sensors), link_side(f"{name}-prior", prior, *sensors)
        for tag, s, duration in (("A", seed, FIT_DURATION), ("B", seed + 1, VALIDATION_DURATION)):
            write_log(prior_robot, true_robot, HERE / f"{name}_{tag}.csv.gz", s, duration)


if __name__ == "__main__":
    main()
