"""The disturbance of case 2 (issues 10 and 23): a torque across a joint, an external couple on a link or a
push on the last link (J^T F); what each is (its generalised force), and which reproduces the paper's Table 3
changes of joint 1 best (the docs' table, from runs)."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest
from docs_figures import markdown_table, number, page, printed_tolerance
from repo_paths import TUNING
from scipy.integrate import solve_ivp

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim import (
    Case,
    Scenario,
    Simulator,
    disturbance_fidelity,
    plant_parameters,
    run_comparison,
    table3_changes,
)
from fjr_symbolic.sim.plant import push_torque, simulation_plant
from fjr_symbolic.tune import load_study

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
def test_docs_disturbance_table_is_these_runs(robot2: RobotDescription, gains2: GainSet) -> None:
    """The docs' table of the Table 3 changes, from runs of each kind at the defaults (1 Nm across joint 2, a
    1 Nm couple on link 2, a 5 N horizontal push at the end of link 2), every figure at twice its printed
    precision; the torque across joint 2 is the closest (the default)."""
    rows = markdown_table(page("comparison/simulation.md"), "joint 1 Amp change [rad]")
    kinds = ("joint", "couple", "force")
    fid, changes = {}, {}
    for kind in kinds:
        _, metrics = run_comparison(robot2, gains2,
                                    lambda case, kind=kind: Scenario(qd=QD, case=case, disturbance=kind))
        changes[kind] = table3_changes(metrics)
        fid[kind] = disturbance_fidelity(changes[kind])
    laws = {"EGC": "egc", "PID": "pid", "PBC": "pbc", "PBC-LSE": "pbc_lse"}
    for label, paper, *sims in rows[:4]:
        law = next(k for k in changes["joint"] if k.value == laws[label])
        assert changes["joint"][law][1] == pytest.approx(number(paper), abs=printed_tolerance(paper))
        for kind, cell in zip(kinds, sims):
            assert changes[kind][law][0] == pytest.approx(number(cell), abs=printed_tolerance(cell)), (kind, label)
    for kind, cell in zip(kinds, rows[4][2:]):
        err, signs = cell.replace("**", "").split(" / ")
        assert fid[kind][0] == pytest.approx(number(err), abs=printed_tolerance(err)) and fid[kind][1] == number(signs)
    assert fid["joint"][0] < min(fid["couple"][0], fid["force"][0])
    assert fid["joint"][1] > max(fid["couple"][1], fid["force"][1])
    assert Scenario(qd=QD).disturbance.value == "joint"  # hence the default


def test_cli_force_option(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--law", "pbc", "--case", "disturbance", "--disturbance", "force",
                 "--disturbance-force", "3,0", "--duration", "1"]) == 0
    assert main(["simulate", "--case", "disturbance", "--disturbance-force", "3", "--duration", "1"]) == 2
    assert "--disturbance-force" in capsys.readouterr().err


# --------------------------------------------------------------------------- what each kind is (issue 23)
@pytest.mark.parametrize("robot_name", ["robot2", "robot3"])
def test_couple_on_a_link_equals_a_force_pair_on_it(robot_name: str, request: pytest.FixtureRequest,
                                                    rng: np.random.Generator) -> None:
    """A couple T on the last link is a pair of opposite forces F, -F normal to it at its two ends, |F| l = T.
    Through the simulator's push model (J_p(q)^T F at a point of the last link) the pair gives T on every
    joint (relative angles), which is the couple kind's generalised force; the joint kind (a torque across
    the last joint) is T on the last joint only: a different load."""
    robot = request.getfixturevalue(robot_name)
    n, T = robot.n, 0.7
    plant = simulation_plant(robot)
    f, s = ca.SX.sym("f", 2), ca.SX.sym("s")
    push = ca.Function("push", [plant.q, plant.params, f, s], [push_torque(plant, f, s)])
    p = np.asarray(plant_parameters(robot), dtype=float)
    couple = Scenario(qd=(0.1,) * n, case=Case.DISTURBANCE, disturbance="couple", disturbance_torque=T)
    joint = couple.with_(disturbance="joint")
    for q in rng.uniform(-np.pi, np.pi, (5, n)):
        angle = np.sum(q)                                   # absolute angle of the last link, from hanging down
        normal = np.array([np.cos(angle), np.sin(angle)])   # perpendicular to the link (x right, y up)
        F = T / robot.joints[-1].link_length * normal
        pair = np.array(push(q, p, F, 1.0) - push(q, p, F, 0.0)).ravel()
        np.testing.assert_allclose(pair, couple.disturbance_vector(), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(pair, np.full(n, T), rtol=1e-12, atol=1e-14)
        assert not np.allclose(pair, joint.disturbance_vector())


@pytest.mark.parametrize("kind, k, expected", [("joint", 1, (1.5, 0.0, 0.0)), ("joint", 2, (0.0, 1.5, 0.0)),
                                               ("joint", None, (0.0, 0.0, 1.5)), ("couple", 1, (1.5, 0.0, 0.0)),
                                               ("couple", 2, (1.5, 1.5, 0.0)), ("couple", None, (1.5, 1.5, 1.5))])
def test_generalised_force_by_virtual_work(kind: str, k: int | None, expected: tuple[float, ...]) -> None:
    """With relative angles link k turns at dq_1 + ... + dq_k: a couple on link k does the work T (dq_1 + ... + dq_k);
    a torque across joint k (on link k, its reaction on link k - 1) does T dq_k."""
    sc = Scenario(qd=(0.1, 0.2, 0.3), case=Case.DISTURBANCE, disturbance=kind, disturbance_torque=1.5,
                  disturbance_joint=k)
    np.testing.assert_array_equal(sc.disturbance_vector(), expected)
    assert sc.with_(case=Case.NOMINAL).disturbance_vector().tolist() == [0.0, 0.0, 0.0]


def test_labels_say_what_each_kind_is() -> None:
    sc = Scenario(qd=QD, case=Case.DISTURBANCE)
    assert sc.disturbance_label(2) == "1 Nm across joint 2 (between links 1 and 2)"
    assert sc.with_(disturbance_joint=1).disturbance_label(2) == "1 Nm across joint 1 (between the base and link 1)"
    assert sc.with_(disturbance="couple").disturbance_label(2) == "1 Nm couple on link 2"


def test_couple_run_is_the_joint_torques_it_stands_for(robot2: RobotDescription, gains2: GainSet) -> None:
    """A couple on link 2 in the simulator is the pair of joint torques (T, T); on link 1 it is the torque across
    joint 1; and it is not the default joint kind's (0, T)."""
    base = Scenario(qd=QD, duration=0.6, ideal_sensors=True, case=Case.DISTURBANCE, disturbance_torque=0.8)
    sim = Simulator(robot2, "pbc", base, backend="interpreted")
    couple = base.with_(disturbance="couple")
    run = sim.run(gains2, disturbance=couple.disturbance_input())
    by_hand = np.concatenate([[0.8, 0.8], [base.disturbance_start, base.disturbance_duration], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(run.q, sim.run(gains2, disturbance=by_hand).q)
    link1 = sim.run(gains2, disturbance=couple.with_(disturbance_joint=1).disturbance_input())
    joint1 = sim.run(gains2, disturbance=base.with_(disturbance_joint=1).disturbance_input())
    np.testing.assert_array_equal(link1.q, joint1.q)
    assert np.max(np.abs(run.q[0] - sim.run(gains2, disturbance=base.disturbance_input()).q[0])) > 1e-4


def test_couple_in_a_study_file(tmp_path) -> None:
    text = (TUNING / "paper_2dof.toml").read_text()
    assert "joint = 2" in text and "torque = 1.0" in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace("joint = 2", "link = 2", 1).replace("torque = 1.0", "couple = 1.0", 1))
    sc = load_study(path).scenarios[1]
    assert sc.disturbance.value == "couple" and sc.disturbance_vector().tolist() == [1.0, 1.0]
    path.write_text(text.replace("joint = 2", "link = 2", 1))
    with pytest.raises(FJRInputError, match=r"s\.toml: scenario\[2\]\.(couple|torque): "):
        load_study(path)


def test_cli_couple_option(tmp_path) -> None:
    """``--disturbance couple`` runs the couple (the JSON differs from the default joint kind's run)."""
    docs = {}
    for kind in ("couple", "joint"):
        out = tmp_path / f"{kind}.json"
        assert main(["simulate", "--law", "pbc", "--case", "disturbance", "--disturbance", kind, "--duration", "1",
                     "--json", str(out)]) == 0
        docs[kind] = json.loads(out.read_text())
    assert docs["couple"]["joints"][0]["amp"] != pytest.approx(docs["joint"]["joints"][0]["amp"], rel=1e-3)
