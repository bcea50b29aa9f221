"""The disturbance of case 2 (issue 10): a push on the last link (J^T F) or a joint torque,
and which of the two reproduces the paper's Table 3 changes of joint 1 better."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fjr_symbolic.cli import main
from fjr_symbolic.gains import GainSet
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim import Case, Scenario, Simulator, disturbance_fidelity, run_comparison, table3_changes

QD = (0.6, 0.5)


def _push_torque_numpy(robot: RobotDescription, q: np.ndarray, force: np.ndarray, point: float) -> np.ndarray:
    """J_p^T F for a 2-link chain written out by hand: p = l1 (sin s1, -cos s1) + r l2 (sin s2, -cos s2)."""
    l1, l2 = robot.vector("link_length")
    s1, s2 = q[0], q[0] + q[1]
    r = point * l2
    d2 = r * (np.cos(s2) * force[0] + np.sin(s2) * force[1])  # dp/ds2 . F
    d1 = l1 * (np.cos(s1) * force[0] + np.sin(s1) * force[1])
    return np.array([d1 + d2, d2])


def test_push_enters_as_jacobian_transpose_force(robot2: RobotDescription, gains2: GainSet) -> None:
    sc = Scenario(qd=QD, duration=0.5, ideal_sensors=True, case=Case.DISTURBANCE, disturbance="force",
                  disturbance_force=(4.0, -2.0), disturbance_point=0.7, substeps=16)
    run = Simulator(robot2, "pbc", sc, backend="interpreted").run(gains2)
    m = build_model(robot2)
    tm, te = ca.SX.sym("tm", 2), ca.SX.sym("te", 2)
    f = ca.Function("f", [m.state, tm, te], [m.rhs(tm, te)])
    for k in (310, 350):   # inside the window [0.3, 0.4) s
        x0 = np.concatenate([run.q[:, k], run.theta[:, k], run.dq[:, k], run.dtheta[:, k]])
        tau_k = run.tau[:, k]

        def rhs(t: float, x: np.ndarray, tau_k: np.ndarray = tau_k) -> np.ndarray:
            return np.array(f(x, tau_k, _push_torque_numpy(robot2, x[:2], np.array([4.0, -2.0]), 0.7))).ravel()

        sol = solve_ivp(rhs, (0, 1e-3), x0, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(sol.y[:4, -1], np.concatenate([run.q[:, k + 1], run.theta[:, k + 1]]),
                                   rtol=0, atol=1e-10)
    # and it acts: link 1 moves differently from the nominal run (a joint-2 torque reaches it through M_12 only)
    nominal = Simulator(robot2, "pbc", sc.with_(case=Case.NOMINAL), backend="interpreted").run(gains2)
    assert np.max(np.abs(run.q[0] - nominal.q[0])) > 1e-3


def test_pil_host_plant_applies_the_push_as_the_simulator_does(robot2: RobotDescription, gains2: GainSet) -> None:
    """The processor-in-the-loop host integrates the simulator's own plant step: a push on the last link
    moves its plant exactly as in the simulation (it used to apply the joint torques only)."""
    from fjr_symbolic.target.pil import _plant_step
    sc = Scenario(qd=QD, duration=0.5, ideal_sensors=True, case=Case.DISTURBANCE, disturbance="force",
                  disturbance_force=(4.0, -2.0), disturbance_point=0.7, substeps=16)
    run = Simulator(robot2, "pbc", sc, backend="interpreted").run(gains2)
    step, quiet = _plant_step(robot2, sc, "pbc"), _plant_step(robot2, sc.with_(case=Case.NOMINAL), "pbc")
    k = 350                # inside the window [0.3, 0.4) s
    x0 = np.concatenate([run.q[:, k], run.theta[:, k], run.dq[:, k], run.dtheta[:, k]])
    x1 = np.concatenate([run.q[:, k + 1], run.theta[:, k + 1], run.dq[:, k + 1], run.dtheta[:, k + 1]])
    pushed = np.array(step(x=x0, tau=run.tau[:, k], t=k * sc.dt)["x_next"]).ravel()
    np.testing.assert_allclose(pushed, x1, rtol=0, atol=1e-12)
    unpushed = np.array(quiet(x=x0, tau=run.tau[:, k], t=k * sc.dt)["x_next"]).ravel()
    assert np.max(np.abs(unpushed - x1)) > 1e-7


@pytest.mark.slow
def test_joint_torque_reproduces_table3_better_than_a_push(robot2: RobotDescription, gains2: GainSet) -> None:
    """The README's statement, from a run: at the defaults (1 Nm on joint 2, a 5 N horizontal push at the
    end of link 2) the joint torque's changes of joint 1's Amp are closer to the paper's and have its
    sign for more laws; measured 0.104 rad, 3 of 4 laws vs 0.362 rad, 2 of 4."""
    fid = {}
    for kind in ("joint", "force"):
        _, metrics = run_comparison(robot2, gains2,
                                    lambda case, kind=kind: Scenario(qd=QD, case=case, disturbance=kind))
        fid[kind] = disturbance_fidelity(table3_changes(metrics))
    assert fid["joint"][0] < fid["force"][0] and fid["joint"][1] > fid["force"][1]
    assert Scenario(qd=QD).disturbance.value == "joint"  # hence the default


def test_cli_force_option(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--law", "pbc", "--case", "disturbance", "--disturbance", "force",
                 "--disturbance-force", "3,0", "--duration", "1"]) == 0
    assert main(["simulate", "--case", "disturbance", "--disturbance-force", "3", "--duration", "1"]) == 2
    assert "--disturbance-force" in capsys.readouterr().err
