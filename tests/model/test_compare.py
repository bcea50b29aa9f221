"""``fjr model --against``: robot A against robot B, checked against a hand-written planar formula."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.model import compare_robots, sample_configurations
from fjr_symbolic.robot import RobotDescription, builtin_robot_path


def planar_m_g(robot: RobotDescription, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) and g(q) of a planar chain hanging at q = 0, from the link Jacobians (independent of the model).

    Link k's centre of mass is at ``sum_{j<k} l_j (sin s_j, -cos s_j) + c_k (sin s_k, -cos s_k)``,
    ``s_k = q_1 + ... + q_k``; ``M = sum_k m_k Jv_k^T Jv_k + I_k Jw_k^T Jw_k``, ``g = dU/dq`` with
    ``U = sum_k m_k g0 y_k``.
    """
    n = robot.n
    s = np.cumsum(q)
    m = [j.link_mass for j in robot.joints]
    ll = [j.link_length for j in robot.joints]
    lc = [j.link_com for j in robot.joints]
    inertia = [j.link_inertia for j in robot.joints]
    M = np.zeros((n, n))
    g = np.zeros(n)
    for k in range(n):
        jv = np.zeros((2, n))
        for i in range(k + 1):  # d(position of com k)/d q_i: every segment j >= i up to k
            for j in range(i, k + 1):
                r = lc[k] if j == k else ll[j]
                jv[:, i] += r * np.array([np.cos(s[j]), np.sin(s[j])])
        jw = np.array([1.0 if i <= k else 0.0 for i in range(n)])
        M += m[k] * jv.T @ jv + inertia[k] * np.outer(jw, jw)
        g += m[k] * robot.gravity * jv[1]
    return M, g


@pytest.fixture(scope="module")
def pair(robot3: RobotDescription) -> tuple[RobotDescription, RobotDescription]:
    """The shipped 3-joint robot (B) and a copy with other links and drives (A)."""
    joints = []
    for k, j in enumerate(robot3.joints):
        drive = dataclasses.replace(j.drive, stiffness=j.drive.stiffness * (1.1 + 0.1 * k),
                                    motor_inertia=j.drive.motor_inertia * 0.9, link_coulomb=0.0 if k == 1 else
                                    j.drive.link_coulomb)
        joints.append(dataclasses.replace(j, link_mass=j.link_mass * (1.2 - 0.1 * k), link_com=j.link_com * 0.95,
                                          link_inertia=j.link_inertia * 1.3, drive=drive))
    return dataclasses.replace(robot3, name="other", joints=tuple(joints)), robot3


def test_against_agrees_with_hand_formula(pair):
    a, b = pair
    res = compare_robots(a, b, count=40, seed=7)
    qs = sample_configurations(b, 40, 7)
    assert qs.shape == (40, 3) and np.all(np.abs(qs) <= np.pi)
    em, dg, gmax = 0.0, 0.0, 0.0
    for q in qs:
        Ma, ga = planar_m_g(a, q)
        Mb, gb = planar_m_g(b, q)
        em = max(em, np.linalg.norm(Ma - Mb) / np.linalg.norm(Mb))
        dg, gmax = max(dg, np.linalg.norm(ga - gb)), max(gmax, np.linalg.norm(gb))
    assert em > 0.05 and dg / gmax > 0.05  # the pair differs: the errors are not trivially 0
    np.testing.assert_allclose(res.mass_matrix, em, rtol=1e-12, atol=0)
    np.testing.assert_allclose(res.gravity, dg / gmax, rtol=1e-12, atol=0)
    assert (res.samples, res.seed) == (40, 7)
    by = {f.name: f for f in res.fields}
    np.testing.assert_allclose(by["stiffness"].relative, [0.1, 0.2, 0.3], rtol=1e-12, atol=0)
    np.testing.assert_allclose(by["motor_inertia"].relative, [0.1] * 3, rtol=1e-12, atol=0)
    assert by["link_coulomb"].relative[1] == pytest.approx(1.0, rel=1e-12)
    assert by["motor_viscous"].relative == (0.0, 0.0, 0.0)
    assert set(by) >= {"motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb", "torque_limit",
                       "gear_ratio"}


def test_against_itself_is_zero(pair):
    _, b = pair
    res = compare_robots(b, b, count=8, seed=1)
    assert res.mass_matrix == 0.0 and res.gravity == 0.0


def test_other_seed_other_samples(pair):
    _, b = pair
    assert not np.allclose(sample_configurations(b, 5, 1), sample_configurations(b, 5, 2))


def test_joint_count_mismatch_is_refused(pair, robot2):
    with pytest.raises(FJRInputError, match="has 2 joints, the robot has 3"):
        compare_robots(pair[1], robot2)


def test_cli_against_json(tmp_path, capsys, robot3):
    out = tmp_path / "cmp.json"
    assert main(["model", "--robot", str(robot3.source), "--against", str(robot3.source), "--samples", "12",
                 "--seed", "3", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "12 configurations" in text and "seed 3" in text and "joint 3:" in text
    data = json.loads(out.read_text())
    assert data["samples"] == 12 and data["seed"] == 3
    assert data["max_rel_error"] == {"M": 0.0, "g": 0.0}
    assert len(data["joints"]["stiffness"]["a"]) == 3


def test_cli_against_other_n_exits_2(capsys, robot3):
    other = str(builtin_robot_path())
    assert main(["model", "--robot", str(robot3.source), "--against", other]) == 2
    err = capsys.readouterr().err
    assert f"{other}: --against: has 2 joints, the robot has 3" in err and "Traceback" not in err
