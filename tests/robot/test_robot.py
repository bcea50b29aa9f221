"""Robot description: the built-in platform, the A1 certificate and every bad-input case."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import builtin_robot_path, gravity_hessian_bound, load_robot

BUILTIN = builtin_robot_path().read_text()


def test_builtin_gravity_matches_paper_to_3_digits(robot2):
    # the paper, section 7: g(q) = [6.17 sin q1 + 0.53 sin(q1+q2); 0.53 sin(q1+q2)].
    c = robot2.gravity_coefficients()
    assert float(f"{c[0]:.3g}") == 6.17
    assert float(f"{c[1]:.3g}") == 0.53
    assert robot2.vector("stiffness").tolist() == [21.02, 17.75]


def test_a1_bound_is_the_maximum_over_q(robot2, rng):
    """The vertex certificate is attained and never exceeded by sampled ||J_g(q)||."""
    c = robot2.gravity_coefficients()
    bound = robot2.gravity_hessian_bound()

    def jg(q):
        s1, s2 = q[0], q[0] + q[1]
        return np.array([[c[0] * np.cos(s1) + c[1] * np.cos(s2), c[1] * np.cos(s2)],
                         [c[1] * np.cos(s2), c[1] * np.cos(s2)]])

    sampled = max(np.max(np.abs(np.linalg.eigvalsh(jg(q)))) for q in rng.uniform(-np.pi, np.pi, (20000, 2)))
    assert sampled <= bound * (1 + 1e-12)
    assert sampled >= 0.99 * bound
    # attained at q = 0 (both cosines +1)
    assert np.max(np.abs(np.linalg.eigvalsh(jg(np.zeros(2))))) == pytest.approx(bound, rel=1e-12)


def test_gravity_hessian_bound_single_joint():
    assert gravity_hessian_bound(np.array([3.0])) == pytest.approx(3.0, rel=1e-15)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def _replace_first(text: str, pattern: str, repl: str) -> str:
    new, count = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert count == 1, pattern
    return new


BAD_CASES = {
    "missing field": (lambda t: _replace_first(t, r"^link_inertia = 0.03\n", ""), "joint[1].link_inertia", "missing"),
    "unknown field": (lambda t: t.replace('gravity = 9.81', 'gravity = 9.81\ncolour = "red"'), "colour", "unknown"),
    "unknown joint field": (lambda t: _replace_first(t, r"^link_mass = 2.4$", "link_mass = 2.4\nlink_msas = 1.0"),
                            "joint[1].link_msas", "unknown"),
    "wrong type": (lambda t: _replace_first(t, r"^link_mass = 0.36$", 'link_mass = "heavy"'), "joint[2].link_mass",
                   "must be a number"),
    "negative mass": (lambda t: _replace_first(t, r"^link_mass = 2.4$", "link_mass = -2.4"), "joint[1].link_mass",
                      "> 0"),
    "zero inertia": (lambda t: _replace_first(t, r"^link_inertia = 0.0027$", "link_inertia = 0.0"),
                     "joint[2].link_inertia", "> 0"),
    "zero stiffness": (lambda t: _replace_first(t, r"^stiffness = 17.75$", "stiffness = 0"), "joint[2].stiffness",
                       "> 0"),
    "negative motor inertia": (lambda t: _replace_first(t, r"^motor_inertia = 0.1$", "motor_inertia = -0.1"),
                               "joint[1].motor_inertia", "> 0"),
    "com outside link": (lambda t: _replace_first(t, r"^link_com = 0.15$", "link_com = 0.31"), "joint[2].link_com",
                         "[0, link_length"),
    "negative com": (lambda t: _replace_first(t, r"^link_com = 0.217$", "link_com = -0.01"), "joint[1].link_com",
                     ">= 0"),
    "nan": (lambda t: _replace_first(t, r"^link_mass = 2.4$", "link_mass = nan"), "joint[1].link_mass",
            "must be a number"),
    "inf stiffness": (lambda t: _replace_first(t, r"^stiffness = 21.02$", "stiffness = inf"), "joint[1].stiffness",
                      "finite"),
    "negative friction": (lambda t: _replace_first(t, r"^motor_viscous = 0.1$", "motor_viscous = -0.1"),
                          "joint[1].motor_viscous", ">= 0"),
    "zero torque limit": (lambda t: _replace_first(t, r"^torque_limit = 8.0$", "torque_limit = 0.0"),
                          "joint[2].torque_limit", "> 0"),
    "sensor length": (lambda t: t.replace("[1600000, 800000]", "[1600000]"), "sensors.motor_counts_per_rev",
                      "one entry per joint"),
    "sensor type": (lambda t: t.replace("[1600000, 800000]", "[1600000.5, 800000]"), "sensors.motor_counts_per_rev",
                    "positive integers"),
    "sensor missing": (lambda t: t.replace("link_counts_per_rev = [65536, 65536]\n", ""),
                       "sensors.link_counts_per_rev", "missing"),
    "no joints": (lambda t: t.split("[[joint]]")[0], "joint", "missing"),
    "negative gravity": (lambda t: t.replace("gravity = 9.81", "gravity = -9.81"), "gravity", ">= 0"),
    "empty name": (lambda t: t.replace('name = "nankai-2dof"', 'name = ""'), "name", "non-empty"),
    "A1 violated": (lambda t: _replace_first(t, r"^stiffness = 17.75$", "stiffness = 6.0"), "joint[2].stiffness",
                    "assumption A1"),
    "overflowing mass": (lambda t: _replace_first(t, r"^link_mass = 2.4$", "link_mass = 1e308"),
                         "joint[*].link_mass", "overflow"),
    "too many joints": (lambda t: t.split("[sensors]")[0] + ("\n[[joint]]" + t.split("[[joint]]")[2].split("[sensors]")[0]) * 11,
                        "joint", "at most 12"),
    "invalid toml": (lambda t: t.replace("gravity = 9.81", "gravity = = 9.81"), "<file>", "not valid TOML"),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_robot_file_is_refused_with_file_field_reason(tmp_path, case):
    mutate, field, reason = BAD_CASES[case]
    path = _write(tmp_path, mutate(BUILTIN))
    with pytest.raises(FJRInputError) as info:
        load_robot(path)
    message = str(info.value)
    assert message.startswith(str(path) + ": ")
    assert field in message
    assert reason in message


def test_non_utf8_file(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_bytes(b"name = \"\xff\xfe\"\n")
    with pytest.raises(FJRInputError, match="is not UTF-8 text"):
        load_robot(path)


def test_missing_file(tmp_path):
    with pytest.raises(FJRInputError, match="cannot be read"):
        load_robot(tmp_path / "nope.toml")


def test_optional_fields_default(tmp_path):
    text = "\n".join(line for line in BUILTIN.splitlines()
                     if not re.match(r"(motor_|link_)(viscous|coulomb)|torque_limit|\[sensors\]|\w+_counts|"
                                     r"coulomb_width|velocity_filter", line))
    robot = load_robot(_write(tmp_path, text))
    assert robot.sensors is None
    assert robot.friction.coulomb_width == 0.01 and robot.friction.model.value == "coulomb"
    assert robot.vector("motor_viscous").tolist() == [0.0, 0.0]
    assert all(math.isinf(x) for x in robot.vector("torque_limit"))


def test_description_is_frozen(robot2):
    with pytest.raises(AttributeError):
        robot2.gravity = 1.0  # type: ignore[misc]
