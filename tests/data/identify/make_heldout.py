"""Generate the held-out robots of the identification accuracy test (run once, then never adjusted).

    python tests/data/identify/make_heldout.py

Each robot (2 and 3 joints, Coulomb friction on both sides, the issue's encoders) is a
seeded random draw, different from the shipped robots; the identification code was
developed on the shipped robots only and was not tuned on these files.  Each comes with a
prior file: the measured fields (gravity, link lengths, torque limits, sensors) are the
true ones, every other value a rough guess (masses and drive values off by factors of
0.6-1.6, centres of mass at mid-link, uniform-rod inertias).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fjr_symbolic.robot import gravity_hessian_bound

HERE = Path(__file__).parent
ROBOTS = (("heldout_2dof", 2, 1701), ("heldout_3dof_a", 3, 1702), ("heldout_3dof_b", 3, 1703))
GRAVITY = 9.81


def gravity_coefficients(m: np.ndarray, lc: np.ndarray, ll: np.ndarray) -> np.ndarray:
    outboard = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])
    return GRAVITY * (m * lc + ll * outboard)


def draw(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    ll = rng.uniform(0.15, 0.45, n)
    m = np.sort(rng.uniform(0.3, 3.0, n))[::-1]
    lc = rng.uniform(0.3, 0.7, n) * ll
    inertia = m * ll ** 2 * rng.uniform(0.03, 0.12, n)
    c = gravity_coefficients(m, lc, ll)
    zeta = gravity_hessian_bound(c)
    stiffness = zeta * rng.uniform(1.5, 4.0, n)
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


def toml(name: str, comment: str, values: dict[str, np.ndarray]) -> str:
    n = values["link_mass"].size
    lines = [f"# {comment}", f'name = "{name}"', f"gravity = {GRAVITY}", ""]
    for i in range(n):
        lines.append("[[joint]]")
        for key, v in values.items():
            lines.append(f"{key} = {float(v[i])!r}")
        lines.append("")
    lines += ["[sensors]", f"motor_counts_per_rev = {[1_600_000] * n}", f"link_counts_per_rev = {[65536] * n}", ""]
    return "\n".join(lines)


def main() -> None:
    for name, n, seed in ROBOTS:
        rng = np.random.default_rng(seed)
        true = draw(n, rng)
        prior = prior_of(true, rng)
        note = f"held-out robot of the identification test (tests/data/identify/make_heldout.py, seed {seed})"
        (HERE / f"{name}.toml").write_text(toml(name, note, true))
        (HERE / f"{name}_prior.toml").write_text(toml(f"{name}-prior", "its prior: measured fields true, the rest "
                                                      "guessed", prior))


if __name__ == "__main__":
    main()
