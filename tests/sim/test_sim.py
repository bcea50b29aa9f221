"""The firmware-rate closed loop: ZOH timing, sensors, saturation, disturbance, schemes, batch, cache."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fjr_symbolic.energy import energy_functions
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import PAPER_LAWS, GainSet, LawName, default_gains, paper_gains
from fjr_symbolic.laws import ProxyScheme, build_law_function
from fjr_symbolic.linear import linearise, robot_loop
from fjr_symbolic.model import build_model, parameter_names
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim import compiled
from fjr_symbolic.sim.closed_loop import (
    StateLayout,
    equilibrium_state,
    plant_parameters,
    resolution_vector,
)
from fjr_symbolic.sim.plant import plant_identity_residual, simulation_plant
from fjr_symbolic.sim.scenario import Case, Scenario
from fjr_symbolic.sim.sensors import encoder, quantise
from fjr_symbolic.sim.simulator import Simulator

QD = (0.6, 0.5)


pytestmark = pytest.mark.usefixtures("fresh_cache")   # compiles once per structure, in a fresh cache


@pytest.fixture(scope="module")
def short() -> Scenario:
    """1 s runs, the paper's set point."""
    return Scenario(qd=QD, duration=1.0)


@pytest.fixture(scope="module")
def sims(robot2: RobotDescription, short: Scenario) -> dict[tuple[str, bool], Simulator]:
    """Compiled simulators of the paper's four laws, with encoders and with ideal sensors; the
    practitioners' laws with ideal sensors, interpreted (their ticks are what the tests read)."""
    out = {}
    for law in LawName:
        for ideal in (False, True):
            if law in PAPER_LAWS:
                out[law.value, ideal] = Simulator(robot2, law, short.with_(ideal_sensors=ideal))
            elif ideal:
                out[law.value, ideal] = Simulator(robot2, law, short.with_(ideal_sensors=ideal), backend="interpreted")
    return out


# ------------------------------------------------------------------ scenario
@pytest.mark.parametrize("changes, field", [
    ({"dt": 0.0}, "dt"), ({"dt": -1e-3}, "dt"), ({"duration": 0.0}, "duration"),
    ({"duration": float("nan")}, "duration"), ({"dt": 2.0, "duration": 1.0}, "dt"),
    ({"q0": (0.1,)}, "q0"), ({"qd": ()}, "qd"), ({"qd": (0.6, float("inf"))}, "qd"),
    ({"case": "sideways"}, "case"), ({"scheme": "trapezoid"}, "scheme"),
    ({"disturbance_duration": -0.1}, "disturbance_duration"), ({"velocity_filter": -1.0}, "velocity_filter"),
    ({"substeps": 0}, "substeps"), ({"newton_cap": 1.5}, "newton_cap"), ({"disturbance_joint": 3}, "disturbance_joint"),
    ({"disturbance": "wind"}, "disturbance"), ({"disturbance_force": (1.0,)}, "disturbance_force"),
    ({"disturbance_point": 1.5}, "disturbance_point"), ({"disturbance_force": (1.0, float("nan"))}, "disturbance_force"),
])
def test_scenario_rejects_bad_input(changes: dict, field: str) -> None:
    with pytest.raises(FJRInputError, match=field):
        Scenario(**{"qd": QD, **changes})


def test_scenario_defaults() -> None:
    s = Scenario(qd=QD, case="disturbance")
    assert s.case is Case.DISTURBANCE and s.ticks == 4001 and s.disturbance.value == "joint"
    assert s.disturbance_input().tolist() == [0.0, 1.0, 0.3, 0.1, 0.0, 0.0, 1.0]
    assert s.with_(disturbance="force").disturbance_input().tolist() == [0.0, 0.0, 0.3, 0.1, 5.0, 0.0, 1.0]
    assert Scenario(qd=QD).disturbance_input().tolist() == [0.0, 0.0, 0.3, 0.1, 0.0, 0.0, 1.0]
    assert s.substeps_for("pbc_lse") == 2 and s.substeps_for("egc") == 8
    assert s.with_(dt=2e-3).substeps_for("pbc_lse") == 4


def test_wrong_joint_count(robot2: RobotDescription) -> None:
    with pytest.raises(FJRInputError, match="qd"):
        Simulator(robot2, "pbc", Scenario(qd=(0.1, 0.2, 0.3)))


# ------------------------------------------------------------------ plant
def test_fast_plant_is_the_model(robot2: RobotDescription, robot3: RobotDescription) -> None:
    for robot in (robot2, robot3):
        ref = build_model(robot, symbolic=True)
        assert plant_identity_residual(ref, simulation_plant(robot)) < 1e-9   # rhs up to ~1e3: round-off
        assert parameter_names(robot) == ref.param_names
        np.testing.assert_array_equal(plant_parameters(robot), ref.param_values)


def test_fast_plant_identity_detects_a_wrong_inertia(robot2: RobotDescription) -> None:
    ref = build_model(robot2, symbolic=True)
    fast = simulation_plant(robot2)
    broken = dataclasses.replace(fast, M=1.01 * fast.M)
    assert plant_identity_residual(ref, broken) > 1e-4


# ------------------------------------------------------------------ ZOH timing
def _plant_fn(robot: RobotDescription) -> ca.Function:
    m = build_model(robot)
    tm, te = ca.SX.sym("tm", robot.n), ca.SX.sym("te", robot.n)
    return ca.Function("f", [m.state, tm, te], [m.rhs(tm, te)])


def test_zoh_torque_from_the_state_at_the_tick(robot2: RobotDescription, gains2: GainSet,
                                                sims: dict) -> None:
    """EGC with exact state: tau_k = sat(law(x(t_k))) at every tick (no z, no q_bar memory)."""
    r = sims["egc", True].run(gains2)
    fn = build_law_function(build_model(robot2), "egc")
    g = gains2.egc.arrays()
    lim = robot2.vector("torque_limit")
    out = fn(q=r.q, theta=r.theta, dq=r.dq, dtheta=r.dtheta, z=0, qbar0=r.q, qd=np.array(QD), dt=1e-3, **g)
    expected = np.clip(np.array(out["tau"]), -lim[:, None], lim[:, None])
    np.testing.assert_allclose(r.tau, expected, rtol=0, atol=1e-10)
    # the torque of the *next* tick's state is not what was applied
    assert np.max(np.abs(r.tau[:, :-1] - expected[:, 1:])) > 1e-2


def test_zoh_plant_held_over_each_period(robot2: RobotDescription, gains2: GainSet, sims: dict) -> None:
    """x(t_{k+1}) is the plant integrated from x(t_k) with tau_k and no disturbance held constant."""
    r = sims["pbc_lse", False].run(gains2)
    f = _plant_fn(robot2)
    zero = np.zeros(2)
    for k in (0, 1, 57, 400, 999):
        x0 = np.concatenate([r.q[:, k], r.theta[:, k], r.dq[:, k], r.dtheta[:, k]])
        sol = solve_ivp(lambda t, x, k=k: np.array(f(x, r.tau[:, k], zero)).ravel(), (0, 1e-3), x0,
                        rtol=1e-12, atol=1e-14)
        x1 = np.concatenate([r.q[:, k + 1], r.theta[:, k + 1], r.dq[:, k + 1], r.dtheta[:, k + 1]])
        # to the RK4 error of the sharpest tick (k = 0: Coulomb friction switches on within 0.2 ms)
        np.testing.assert_allclose(sol.y[:4, -1], x1[:4], rtol=0, atol=2e-8)
        np.testing.assert_allclose(sol.y[4:, -1], x1[4:], rtol=0, atol=2e-5)
        # holding the next tick's torque instead gives a different motor velocity
        if np.max(np.abs(r.tau[:, k + 1] - r.tau[:, k])) > 0.05:
            alt = solve_ivp(lambda t, x, k=k: np.array(f(x, r.tau[:, k + 1], zero)).ravel(), (0, 1e-3), x0,
                            rtol=1e-12, atol=1e-14)
            assert np.max(np.abs(alt.y[6:, -1] - x1[6:])) > 2e-4


def test_law_state_update_pid_integral(robot2: RobotDescription, gains2: GainSet, sims: dict) -> None:
    """z <- z + dt (q_d - q_meas): after N ticks z = dt sum_k (q_d - q_k) (exact state)."""
    sim = sims["pid", True]
    inputs = {**sim.default_inputs(), "gains": sim.gains_vector(gains2)}
    out = sim.horizon.call({k: ca.DM(v) for k, v in inputs.items()})
    r = sim.run(gains2)
    z = np.array(out["xc_final"]).ravel()[StateLayout(2).block("z")]
    np.testing.assert_allclose(z, 1e-3 * np.sum(np.array(QD)[:, None] - r.q, axis=1), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ sensors
def test_quantiser_and_differences() -> None:
    x, res, prev_p, prev_v = (ca.SX.sym(s) for s in ("x", "res", "pp", "pv"))
    dt, tf = ca.SX.sym("dt"), ca.SX.sym("tf")
    m = encoder(x, res, prev_p, prev_v, dt, tf)
    f = ca.Function("enc", [x, res, prev_p, prev_v, dt, tf], [m.position, m.velocity])
    r = 2 * np.pi / 16000
    assert float(ca.Function("q", [x, res], [quantise(x, res)])(0.4 * r, r)) == 0.0
    assert float(ca.Function("q", [x, res], [quantise(x, res)])(0.6 * r, r)) == pytest.approx(r)
    assert float(ca.Function("q", [x, res], [quantise(x, res)])(-2.6 * r, r)) == pytest.approx(-3 * r)
    pos, vel = (float(v) for v in f(10.2 * r, r, 7 * r, 0.0, 1e-3, 0.0))
    assert pos == pytest.approx(10 * r) and vel == pytest.approx(3 * r / 1e-3)
    # first-order low-pass, T_f = 4 dt: a = 1/5 of the step per tick
    pos, vel = (float(v) for v in f(10.2 * r, r, 7 * r, 0.0, 1e-3, 4e-3))
    assert vel == pytest.approx(0.2 * 3 * r / 1e-3)


def test_encoders_in_the_loop(robot2: RobotDescription, gains2: GainSet) -> None:
    """PID reads quantised theta and backward-difference velocities: tau_0, tau_1 by hand."""
    q0 = (0.1234567, 0.2345678)
    sc = Scenario(qd=QD, q0=q0, duration=0.01, velocity_filter=0.0)  # raw differences, as written out below
    sim = Simulator(robot2, "pid", sc)
    r = sim.run(gains2)
    motor_res, link_res = robot2.sensors.resolution()
    Q = lambda x, res: res * np.floor(x / res + 0.5)  # noqa: E731
    model = build_model(robot2)
    e = energy_functions(model)
    qd = np.array(QD)
    th_d = np.array(e["theta_d"](qd=qd)["theta_d"]).ravel()
    g_qd = np.array(ca.Function("g", [model.q], [model.g])(qd)).ravel()
    Kp, Ki, Kd = (np.array(gains2.pid.arrays()[k]) for k in ("Kp", "Ki", "Kd"))
    th0, th1 = Q(r.theta[:, 0], motor_res), Q(r.theta[:, 1], motor_res)
    lim = robot2.vector("torque_limit")
    tau0 = np.clip(Kp * (th_d - th0) + g_qd, -lim, lim)
    np.testing.assert_allclose(r.tau[:, 0], tau0, rtol=0, atol=1e-10)
    exact = np.clip(Kp * (th_d - r.theta[:, 0]) + g_qd, -lim, lim)
    assert np.max(np.abs(exact - r.tau[:, 0])) > 1e-6  # not the exact theta (quantum 2 pi / 800000 rad)
    z1 = 1e-3 * (qd - Q(r.q[:, 0], link_res))
    tau1 = np.clip(Kp * (th_d - th1) - Kd * (th1 - th0) / 1e-3 + g_qd + Ki * z1, -lim, lim)
    np.testing.assert_allclose(r.tau[:, 1], tau1, rtol=0, atol=1e-9)


def test_ideal_flag_and_sensorless_robot(robot2: RobotDescription, gains2: GainSet, sims: dict) -> None:
    enc = sims["pbc", False].run(gains2)
    ideal = sims["pbc", True].run(gains2)
    assert np.max(np.abs(enc.tau - ideal.tau)) > 1e-2
    bare = dataclasses.replace(robot2, sensors=None)
    r = Simulator(bare, "pbc", Scenario(qd=QD, duration=1.0)).run(gains2)
    np.testing.assert_allclose(r.q, ideal.q, rtol=0, atol=1e-12)
    assert np.all(resolution_vector(bare) == 1.0)


# ------------------------------------------------------------------ saturation
def test_saturation(robot2: RobotDescription, gains2: GainSet, sims: dict) -> None:
    sim = sims["pbc_lse", False]
    free = sim.run(gains2)
    assert free.metrics().saturated_fraction == 0.0
    limit = np.array([2.0, 1.0])
    r = sim.run(gains2, tau_limit=limit)
    assert np.all(np.abs(r.tau) <= limit[:, None] + 1e-12)
    assert np.all(np.isclose(np.abs(r.tau[r.saturated[:, :]]), np.broadcast_to(limit[:, None], r.tau.shape)[r.saturated]))
    frac = r.metrics().saturated_fraction
    assert 0 < frac < 1
    assert frac == pytest.approx(np.mean(np.any(r.saturated[:, :-1], axis=0)))
    assert np.max(np.abs(r.q - free.q)) > 1e-2


# ------------------------------------------------------------------ disturbance
def test_disturbance_window(robot2: RobotDescription, gains2: GainSet, short: Scenario) -> None:
    nominal = Simulator(robot2, "pbc", short).run(gains2)
    sc = short.with_(case=Case.DISTURBANCE, disturbance="joint", disturbance_start=0.3, disturbance_duration=0.1,
                     disturbance_torque=1.5)
    sim = Simulator(robot2, "pbc", sc)
    assert sim.load_info.cache_hit  # the case is an input, not a new compile
    dist = sim.run(gains2)
    k_on = 300
    np.testing.assert_array_equal(dist.q[:, :k_on + 1], nominal.q[:, :k_on + 1])
    assert np.max(np.abs(dist.dq[1, k_on + 1] - nominal.dq[1, k_on + 1])) > 1e-4
    # the torque pushes link 2 forward: its velocity rises relative to the nominal run
    assert dist.dq[1, k_on + 20] > nominal.dq[1, k_on + 20]
    # zero magnitude is the nominal run
    zero = Simulator(robot2, "pbc", sc.with_(disturbance_torque=0.0)).run(gains2)
    np.testing.assert_array_equal(zero.q, nominal.q)
    # the window ends: from the end on, the plant has no external torque (ZOH check over one period)
    f = _plant_fn(robot2)
    k = 400
    x0 = np.concatenate([dist.q[:, k], dist.theta[:, k], dist.dq[:, k], dist.dtheta[:, k]])
    sol = solve_ivp(lambda t, x: np.array(f(x, dist.tau[:, k], np.zeros(2))).ravel(), (0, 1e-3), x0,
                    rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sol.y[:2, -1], dist.q[:, k + 1], rtol=0, atol=1e-9)
    x0 = np.concatenate([dist.q[:, k - 1], dist.theta[:, k - 1], dist.dq[:, k - 1], dist.dtheta[:, k - 1]])
    sol = solve_ivp(lambda t, x: np.array(f(x, dist.tau[:, k - 1], np.array([0.0, 1.5]))).ravel(), (0, 1e-3), x0,
                    rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sol.y[:2, -1], dist.q[:, k], rtol=0, atol=1e-9)


# ------------------------------------------------------------------ proxy schemes
@pytest.mark.parametrize("law", ["pbc_lse", "pbc"])
def test_both_proxy_schemes(robot2: RobotDescription, gains2: GainSet, law: str, sims: dict) -> None:
    explicit = sims[law, False].run(gains2)
    sc = sims[law, False].scenario.with_(scheme=ProxyScheme.IMPLICIT)
    implicit = Simulator(robot2, law, sc).run(gains2)
    assert np.max(np.abs(implicit.tau - explicit.tau)) > 1e-3       # the scheme is really switched
    assert np.max(np.abs(implicit.q - explicit.q)) < 0.05           # ...and both give the same picture
    for r in (explicit, implicit):
        assert np.max(np.abs(r.q[:, -1] - np.array(QD))) < 0.1


def test_implicit_and_explicit_coincide_as_dt_shrinks(robot2: RobotDescription, gains2: GainSet) -> None:
    diffs = []
    for dt in (1e-3, 1e-4):
        sc = Scenario(qd=QD, duration=0.2, dt=dt, ideal_sensors=True)
        a = Simulator(robot2, "pbc", sc).run(gains2)
        b = Simulator(robot2, "pbc", sc.with_(scheme="implicit")).run(gains2)
        diffs.append(np.max(np.abs(a.q - b.q)))
    assert diffs[1] < 0.3 * diffs[0]


# ------------------------------------------------------------------ Newton cap
@pytest.mark.parametrize("law", ["pbc_lse", "pbc"])
def test_newton_cap_3_equals_5(robot2: RobotDescription, gains2: GainSet, law: str, sims: dict) -> None:
    base = sims[law, False]
    r3 = base.run(gains2)
    r5 = Simulator(robot2, law, base.scenario.with_(newton_cap=5)).run(gains2)
    np.testing.assert_allclose(r3.q, r5.q, rtol=0, atol=1e-12)
    r1 = Simulator(robot2, law, base.scenario.with_(newton_cap=1)).run(gains2)
    assert np.max(np.abs(r1.tau - r3.tau)) > 0  # the cap is really applied


# ------------------------------------------------------------------ equilibrium and linearisation
@pytest.mark.parametrize("law", [law.value for law in LawName])
def test_equilibrium_is_a_fixed_point(robot2: RobotDescription, law: str, sims: dict) -> None:
    gains2 = default_gains(2)  # the paper's gains, the practitioners' laws' starting gains
    sim = sims[law, True]
    model = build_model(robot2)
    th = np.array(energy_functions(model)["theta_d"](qd=np.array(QD))["theta_d"]).ravel()
    xc = equilibrium_state(np.array(QD), th)
    out = sim.tick_function()(xc=xc, **sim.tick_inputs(gains2))
    np.testing.assert_allclose(np.array(out["xc_next"]).ravel(), xc, rtol=0, atol=1e-12)
    shifted = xc.copy()
    shifted[0] += 1e-3
    out = sim.tick_function()(xc=shifted, **sim.tick_inputs(gains2))
    assert np.max(np.abs(np.array(out["xc_next"]).ravel() - shifted)) > 1e-9
    lin = linearise(robot_loop(robot2, LawName(law)), np.array(QD), sim.gains_vector(gains2),  # the one linearisation
                    plant_parameters(robot2), sim.scenario.dt, robot2.vector("torque_limit"))
    assert lin.ok[0] and lin.A[0].shape == (8 + robot_loop(robot2, LawName(law)).law_state * 2,) * 2
    np.testing.assert_allclose(lin.x_eq[0][:2], QD, rtol=0, atol=1e-9)
    assert np.max(np.abs(np.linalg.eigvals(lin.A[0]))) < 1.0  # the paper's gains: a stable sampled loop


# ------------------------------------------------------------------ batch
def test_batch_equals_single_runs(robot2: RobotDescription, gains2: GainSet, sims: dict, rng) -> None:
    sim = sims["pbc_lse", False]
    plants = [plant_parameters(robot2) * rng.uniform(0.8, 1.2, 21) for _ in range(3)]
    batch = sim.run_batch([gains2.pbc_lse], plants)
    assert len(batch) == 3 and batch.q.shape == (3, 2, sim.scenario.ticks)
    for b, p in enumerate(plants):
        single = sim.run(gains2, plant=p)
        np.testing.assert_allclose(batch.q[b], single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.tau[b], single.tau, rtol=0, atol=1e-12)
    assert np.max(np.abs(batch.q[0] - batch.q[1])) > 1e-3
    ix = batch.indexes()
    m1 = batch.result(1).metrics()
    assert ix["amp"][1, 0] == pytest.approx(m1.joints[0].amp, abs=1e-15)
    # gains as raw vectors and per-column set points
    g = sim.gains_vector(gains2)
    qd = np.array([[0.6, 0.3], [0.5, 0.2]])
    two = sim.run_batch([g, g * 1.1], qd=qd)
    assert np.allclose(two.qd, qd.T)
    assert abs(two.q[1, 0, -1] - 0.3) < 0.05
    with pytest.raises(FJRInputError, match="gains"):
        sim.run_batch([g[:3]])
    with pytest.raises(FJRInputError, match="expected 1 or 3"):
        sim.run_batch([g, g], [plants[0]] * 3)


# ------------------------------------------------------------------ compiled, cache, fallback
def test_cache_and_fallback(robot2: RobotDescription, gains2: GainSet, short: Scenario, sims: dict,
                            fresh_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = sims["pbc", False]
    assert first.load_info.backend is compiled.Backend.COMPILED
    assert first.load_info.path is not None and first.load_info.path.parent == fresh_cache
    start = time.perf_counter()
    again = Simulator(robot2, "pbc", short)
    assert again.load_info.cache_hit and time.perf_counter() - start < 1.0
    other = Simulator(robot2, "pbc", short.with_(substeps=3))
    assert other.load_info.path != first.load_info.path
    interp = Simulator(robot2, "pbc", short, backend="interpreted")
    assert interp.load_info.backend is compiled.Backend.INTERPRETED
    np.testing.assert_allclose(interp.run(gains2).q, first.run(gains2).q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(interp.run_batch([gains2.pbc] * 2).q[1], first.run(gains2).q, rtol=0, atol=1e-9)
    monkeypatch.setattr(compiled, "find_compiler", lambda: None)
    fallback = Simulator(robot2, "pbc", short.with_(duration=0.05))
    assert fallback.load_info.backend is compiled.Backend.INTERPRETED and "compiler" in fallback.load_info.note
    with pytest.raises(FJRInputError, match="no C compiler found"):
        Simulator(robot2, "pbc", short.with_(duration=0.05), backend="compiled")


def test_corrupt_cache_entry_is_rebuilt(fresh_cache: Path) -> None:
    x = ca.SX.sym("x", 2)
    build = lambda: ca.Function("fjr_probe", [x], [3 * x], ["x"], ["y"])  # noqa: E731
    description = {"probe": "corrupt-entry test"}
    target = fresh_cache / f"fjr_probe_{compiled.cache_key(description, compiled.find_compiler())}.so"
    target.write_bytes(b"not a shared object")
    fn, info = compiled.obtain("fjr_probe", description, build)
    assert not info.cache_hit and info.backend is compiled.Backend.COMPILED
    assert float(fn(x=[1, 2])["y"][1]) == 6.0
    _, info = compiled.obtain("fjr_probe", description, build)
    assert info.cache_hit


def test_three_joint_robot(robot3: RobotDescription) -> None:
    r = Simulator(robot3, "pbc_lse", Scenario(qd=(0.4, 0.3, 0.2), duration=1.0)).run(paper_gains(3))
    assert r.q.shape == (3, 1001) and np.all(np.isfinite(r.q))
