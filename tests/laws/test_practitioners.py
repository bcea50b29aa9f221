"""The five practitioners' laws against independent numpy transcriptions of their formulas (issue 24).

Each law's formula is written here from its source (the law modules' docstrings), on the 2-link
arm of ``tests/reference_2dof.py``; the LQR's feedback against a numpy linearisation, scipy's expm
and DARE; and Tomei's law over a 3 s run of a 3-joint arm against a closed loop whose law is
computed in numpy from the formula (the plant step is the simulator's own).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import reference_2dof as ref
import scipy.linalg

from fjr_symbolic.gains import LawName, default_gains
from fjr_symbolic.laws import LAWS, PRACTITIONER_LAWS, build_law_function, law_spec
from fjr_symbolic.linear import lqr_gain
from fjr_symbolic.sim import Scenario, Simulator, plant_step, simulation_plant
from fjr_symbolic.sim.closed_loop import plant_parameters

N_POINTS = 300


def _states(rng, n=2):
    for _ in range(N_POINTS):
        q = rng.uniform(-1.5, 1.5, n)
        yield q, q + rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-1, 1, n)


def _call(f, g, q, th, dq, dth, qd, **extra):
    args = dict(q=q, theta=th, dq=dq, dtheta=dth, z=np.zeros(q.size), qd=qd, qbar0=th, **extra)
    if law_spec(f.name()[4:]).uses_qbar:
        args.update(newton_tol=1e-15, newton_max_iter=8)  # Newton to convergence
    return np.array(f(**args)["tau"]).ravel()


def _gravity(robot, q):
    return ref.mass_coriolis_gravity(robot, q, np.zeros(2))[2]


def test_the_five_are_registered_with_their_sources():
    assert [law.value for law in PRACTITIONER_LAWS] == ["pd_cgc", "pd_ogc", "pd_qbar", "torque_fb", "lqr"]
    for law in PRACTITIONER_LAWS:
        spec = LAWS[law]
        doc = __import__(f"fjr_symbolic.laws.{law.value}", fromlist=["x"]).__doc__
        assert "Source" in doc or "tries first" in doc, law
        assert spec.gains_class is not None and spec.title
    assert LAWS[LawName.PD_QBAR].uses_qbar and LAWS[LawName.TORQUE_FB].uses_qbar
    assert not LAWS[LawName.PD_CGC].uses_qbar and not LAWS[LawName.LQR].uses_qbar


@pytest.mark.parametrize("law", ["pd_cgc", "pd_ogc", "pd_qbar", "torque_fb"])
def test_pd_laws_match_numpy(robot2, model2, rng, law):
    g = default_gains(2).for_law(law, 2)
    Kp, Kd = np.array(g.Kp), np.array(g.Kd)
    K, J = robot2.vector("stiffness"), robot2.vector("motor_inertia")
    f = build_law_function(model2, law)
    extra = g.arrays()
    for q, th, dq, dth, qd in _states(rng):
        gd = _gravity(robot2, qd)
        thd = qd + gd / K
        pd = Kp * (thd - th) - Kd * dth
        if law == "pd_cgc":
            want = pd + gd
        elif law == "pd_ogc":
            want = pd + _gravity(robot2, th - gd / K)
        else:
            u = pd + _gravity(robot2, ref.qbar(robot2, th))
            if law == "pd_qbar":
                want = u
            else:
                B, D = np.array(g.B), np.array(g.D)
                want = J / B * u + (1 - J / B) * (K * (th - q) + D * (dth - dq))
        got = _call(f, g, q, th, dq, dth, qd, **{k: v for k, v in extra.items() if k != "newton_tol"})
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def _numpy_lqr(robot, qd, dt, Q, R):
    """L from a numpy linearisation of the 2-link arm at (q_d, theta_d), viscous friction only."""
    K, J = robot.vector("stiffness"), robot.vector("motor_inertia")
    bl, bm = robot.vector("link_viscous"), robot.vector("motor_viscous")
    M, _, gd, _, Jg, _ = ref.mass_coriolis_gravity(robot, qd, np.zeros(2))
    Mi = np.linalg.inv(M)
    Ac = np.zeros((8, 8))
    Ac[0:2, 4:6] = Ac[2:4, 6:8] = np.eye(2)
    Ac[4:6, 0:2] = Mi @ (-np.diag(K) - Jg)
    Ac[4:6, 2:4] = Mi @ np.diag(K)
    Ac[4:6, 4:6] = -Mi @ np.diag(bl)
    Ac[6:8, 0:2] = np.diag(K / J)
    Ac[6:8, 2:4] = -np.diag(K / J)
    Ac[6:8, 6:8] = -np.diag(bm / J)
    Bc = np.zeros((8, 2))
    Bc[6:8] = np.diag(1 / J)
    aug = np.zeros((10, 10))
    aug[:8, :8], aug[:8, 8:] = Ac, Bc
    e = scipy.linalg.expm(aug * dt)
    Phi, Gam = e[:8, :8], e[:8, 8:]
    P = scipy.linalg.solve_discrete_are(Phi, Gam, np.diag(Q), np.diag(R))
    return np.linalg.solve(np.diag(R) + Gam.T @ P @ Gam, Gam.T @ P @ Phi), Phi, Gam


@pytest.mark.parametrize("qd, dt", [((0.6, 0.5), 1e-3), ((-0.3, 0.9), 4e-3)])
def test_lqr_design_matches_numpy_and_stabilises_the_linear_plant(robot2, model2, qd, dt):
    g = default_gains(2).lqr
    L = lqr_gain(model2, np.array(qd), dt, g.Q, g.R)
    want, Phi, Gam = _numpy_lqr(robot2, np.array(qd), dt, np.array(g.Q), np.array(g.R))
    np.testing.assert_allclose(L, want, rtol=1e-7, atol=1e-9)
    assert np.max(np.abs(np.linalg.eigvals(Phi - Gam @ L))) < 1


def test_lqr_law_matches_numpy(robot2, model2, rng):
    f = build_law_function(model2, "lqr")
    K = robot2.vector("stiffness")
    for q, th, dq, dth, qd in _states(rng):
        L = rng.normal(size=(2, 8))
        gd = _gravity(robot2, qd)
        want = gd - L @ (np.concatenate([q, th, dq, dth]) - np.concatenate([qd, qd + gd / K, np.zeros(4)]))
        np.testing.assert_allclose(_call(f, None, q, th, dq, dth, qd, L=L), want, rtol=1e-11, atol=1e-11)


def _planar_gravity(robot, q):
    """g(q) of a planar chain from its robot file: U = -sum_k c_k cos(q_1 + ... + q_k), g = dU/dq."""
    m, lc, ln = robot.vector("link_mass"), robot.vector("link_com"), robot.vector("link_length")
    n = q.size
    c = np.array([robot.gravity * (m[k] * lc[k] + ln[k] * m[k + 1:].sum()) for k in range(n)])
    s = np.cumsum(q)
    return np.array([sum(c[k] * np.sin(s[k]) for k in range(i, n)) for i in range(n)])


def test_tomei_on_a_3_joint_arm_equals_a_numpy_transcription_over_3_s(robot3):
    """Done when of issue 24: pd_cgc with exact state equals Tomei's law written here, to 1e-9 rad over 3 s."""
    qd = np.array([0.6, 0.5, 0.4])
    g = default_gains(3).pd_cgc
    scenario = Scenario(qd=tuple(qd), duration=3.0, ideal_sensors=True)
    sim = Simulator(robot3, "pd_cgc", scenario).run(g)
    # the law from the formula, tau = Kp (theta_d - theta) - Kd theta' + g(q_d), theta_d = q_d + K^-1 g(q_d)
    Kp, Kd, K = np.array(g.Kp), np.array(g.Kd), robot3.vector("stiffness")
    gd = _planar_gravity(robot3, qd)
    thd = qd + gd / K
    limit = robot3.vector("torque_limit")
    n = 3
    x_s, tau_s, t_s = ca.SX.sym("x", 4 * n), ca.SX.sym("tau", n), ca.SX.sym("t")
    step = ca.Function("step", [x_s, tau_s, t_s], [plant_step(
        robot3, simulation_plant(robot3), "pd_cgc", scenario, x_s, tau_s, t_s, ca.DM(scenario.disturbance_input()),
        scenario.dt, ca.DM(plant_parameters(robot3)))])
    x = np.zeros(4 * n)
    q = np.zeros((n, scenario.ticks))
    for k in range(scenario.ticks):
        q[:, k] = x[:n]
        tau = np.clip(Kp * (thd - x[n:2 * n]) - Kd * x[3 * n:] + gd, -limit, limit)
        x = np.array(step(x, tau, k * scenario.dt)).ravel()
    assert np.all(np.abs(q).max(axis=1) > 0.3)           # it moved towards q_d (not two runs at rest)
    np.testing.assert_allclose(sim.q, q, rtol=0, atol=1e-9)

