"""fjr verify: the rest of the proof ((35), (43)-(51)), A3 (44), PBC (28), and the discrete-time
controller (proxy update, Newton cap, exact-ZOH sampled-data loop, float32), on 2, 3 and 4 joints.

Expected values come from hand derivations or from independent computations (a direct Euler run of the
proxy, finite differences of the plant's right-hand side, a numpy Newton, numpy float32 arithmetic)."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from repo_paths import DATA

from fjr_symbolic.defaults import CONTROL_PERIOD, NEWTON_TOL
from fjr_symbolic.gains import LawName, load_gains, paper_gains
from fjr_symbolic.laws.common import ProxyScheme
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.verify import DISCRETE_CHECKS, Method, obligation_names, verify
from fjr_symbolic.verify.context import Context, VerifyOptions, load_gainset
from fjr_symbolic.verify.discrete import guaranteed_speed, needed_cap, newton_bounds
from fjr_symbolic.verify.precision import run_float32
from fjr_symbolic.verify.sampled import loop_at, verified_loop

NEW = ("lyapunov_positive", "bounded_signals", "invariant_set_rest", "rest_balance", "sat_zero", "proxy_rest",
       "lasalle_equilibrium", "proxy_discretisation", "newton_cap", "sampled_data_stable", "single_precision")
ONLY_DISCRETE = tuple(c.obligation for c in DISCRETE_CHECKS)


def context(robot, gains=None, **kw) -> Context:
    """A verify context for direct calls of the building blocks."""
    options = VerifyOptions(samples=1000, **kw)
    gains = gains if gains is not None else paper_gains(robot.n)
    return Context(name=robot.name, numeric=build_model(robot), symbolic=build_model(robot, symbolic=True),
                   gains=load_gainset(gains, robot.n, options.law_name), options=options)


@pytest.fixture(scope="module")
def robot3():
    return load_robot(builtin_robot_path("planar_3dof"))


@pytest.fixture(scope="module")
def gains3():
    """The paper's gains continued to 3 joints with S_min = 0.1 s."""
    return load_gains(DATA / "gains_3dof_smin.toml")


# ---- part 1: the rest of the proof --------------------------------------------------------------
@pytest.mark.parametrize("path", [None, builtin_robot_path("planar_3dof"), DATA / "planar_4dof.toml"])
def test_new_obligations_hold_on_2_3_4_joints(path) -> None:
    robot = load_robot(path)
    rep = verify(robot, samples=1000, only=tuple(n for n in obligation_names() if n != "single_precision"))
    failed = {o.name for o in rep.failed}
    if robot.n == 4:  # findings on the 4-joint test robot with the paper's gains continued: see below
        assert failed == {"sampled_data_stable"}, rep.failure_message()
    else:
        assert not failed, rep.failure_message()
    for name in NEW[:-2]:
        assert rep[name].method in (Method.PROOF, Method.EXACT), name
    assert rep["sampled_data_stable"].method is Method.LOCAL


def test_a3_is_a_reported_finding_with_the_paper_gains() -> None:
    """Hand computation: V(0) = ||Gamma q_d||_1 = 16 * 0.6 + 14 * 0.5 = 16.6 J at rest at q = 0 with e_p = 0,
    eps_sigma = V(0) / 14, eps_p = sqrt(2 V(0) / 16), lhs_1 = 4.3 / 0.31 eps_sigma + 55 eps_p."""
    rep = verify(load_robot(None), samples=1000, only=("a3_assumption",))
    rec = rep["a3_assumption"]
    v0 = 16 * 0.6 + 14 * 0.5
    lhs = np.array([4.3 / 0.31, 0.5 / 0.13]) * v0 / 14 + np.array([55.0, 16.0]) * math.sqrt(2 * v0 / 16)
    margin = float((np.array([16.0, 14.0]) - lhs).min())
    assert not rec.passed and not rec.required
    assert rec.max_residual == pytest.approx(-margin, rel=1e-9)
    assert rep.passed and rep.findings == (rec,) and rep.failed == ()
    assert "a3_assumption" in rep.to_dict()["findings"] and "NOT MET" in rep.findings_message()
    assert "not met" in rep.table()


def test_a3_holds_for_gains_that_satisfy_it() -> None:
    """Kp = 1, Kd = 0.1, S = 1, Gamma = 50: V(0) = 50 (0.6 + 0.5) = 55, lhs = 0.1 * 1.1 + sqrt(110) < 50."""
    g = replace(paper_gains(2).pbc_lse, Kp=(1.0, 1.0), Kd=(0.1, 0.1), S=(1.0, 1.0), Gamma=(50.0, 50.0))
    rec = verify(load_robot(None), g, samples=500, only=("a3_assumption",))["a3_assumption"]
    assert rec.passed
    assert rec.max_residual == 0.0 and f"{50 - 0.1 * 1.1 - math.sqrt(110):.4g}" in rec.detail


PBC_NOT_APPLICABLE = {"energy_rate_term_dissipative", "lyapunov_rate", "lyapunov_nonincreasing", "lyapunov_positive",
                      "single_precision"}
"""For PBC (28): PBC-LSE's K_H rows (and, for the default double build, the float32 check) are n/a."""


def test_pbc_requires_its_own_chain_and_shows_the_kh_rows_as_not_applicable() -> None:
    rep = verify(load_robot(None), samples=1000, law_name=LawName.PBC)
    assert rep.passed, rep.failure_message()
    na = {o.name for o in rep.not_applicable}
    assert na == PBC_NOT_APPLICABLE
    for name in na - {"single_precision"}:
        o = rep[name]
        assert o.method is Method.NOT_APPLICABLE and not o.required and not o.passed and "PBC (28)" in o.detail
    assert rep["lyapunov_rate_pbc"].method is Method.EXACT and rep["lyapunov_rate_pbc"].passed
    assert rep["lyapunov_nonincreasing_pbc"].required and rep["lyapunov_positive_pbc"].required
    assert rep["lasalle_equilibrium"].passed and "lyapunov_nonincreasing_pbc" in rep["lasalle_equilibrium"].detail
    assert "n/a" in rep.table() and rep.to_dict()["not_applicable"] == [o.name for o in rep.not_applicable]


def test_assert_verified_passes_for_pbc() -> None:
    from fjr_symbolic.verify import assert_verified
    report = assert_verified(load_robot(None), law_name="pbc", samples=1000)
    assert report.passed and report.not_applicable


def test_pbc_with_pbc_lse_v_fails_where_the_energy_terms_are_needed() -> None:
    """Why the K_H rows do not apply to PBC: run (36)-(40) with the V of (35) on PBC (28), directly."""
    from fjr_symbolic.verify.law_checks import lyapunov_rate
    rec = lyapunov_rate(context(load_robot(None), law_name=LawName.PBC), {})
    assert not rec.passed
    assert "K_H H H'" in rec.detail and "(29)" in rec.detail


# ---- part 2: proxy discretisation -------------------------------------------------------------
def test_proxy_dt_on_3_joints_with_s_min_01(robot3, gains3) -> None:
    assert min(gains3.pbc_lse.S) == 0.1
    bad = verify(robot3, gains3, samples=500, dt=0.5, only=("proxy_discretisation",))["proxy_discretisation"]
    good = verify(robot3, gains3, samples=500, dt=0.001, only=("proxy_discretisation",))["proxy_discretisation"]
    assert not bad.passed and good.passed
    assert good.equation == "discrete" and good.method is Method.PROOF
    limit = 2 * min(0.1, 0.5 / 16)  # 2 min(S_i, Kd_i / Kp_i) by hand
    assert f"{limit:.6g} s" in good.detail


def _euler_proxy_converges(ctx: Context, dt: float, saturated: bool) -> bool:
    """Run the law's own e_p' with e_p <- e_p + dt e_p' (frozen q_bar, theta' = 0): does it settle?"""
    m = ctx.numeric
    s = ctx.signals(m)
    zdot = ctx.bind_gains(ctx.law(m, s, ProxyScheme.EXPLICIT).z_dot, s)
    f = ca.Function("euler_probe", [s.z, s.qbar, s.qd, m.dtheta], [zdot])
    n = m.n
    qd = np.full(n, 50.0 if saturated else 0.0)
    z = np.full(n, 1e-3)
    with np.errstate(all="ignore"):
        for _ in range(3000):
            step = dt * np.array(f(z, np.zeros(n), qd, np.zeros(n))).ravel()
            z = z + step
    return bool(np.all(np.abs(step) < 1e-9))


@pytest.mark.parametrize("saturated", [False, True])
def test_proxy_limit_matches_a_direct_euler_run(saturated: bool) -> None:
    robot = load_robot(None)
    g = paper_gains(2).pbc_lse
    limit = 2 * min(min(g.S), min(kd / kp for kd, kp in zip(g.Kd, g.Kp)))
    ctx = context(robot)
    # unsaturated the rate is -1/S (limit 2 S_min = 0.26 s); saturated -Kp/Kd (limit 0.0625 s)
    region_limit = 2 * min(g.S) if not saturated else limit
    assert not _euler_proxy_converges(ctx, 1.05 * region_limit, saturated)
    assert _euler_proxy_converges(ctx, 0.95 * region_limit, saturated)
    rep = verify(robot, samples=500, dt=1.05 * limit, only=("proxy_discretisation",))
    assert not rep.passed


def test_implicit_proxy_is_unconditionally_stable() -> None:
    rec = verify(load_robot(None), samples=500, dt=0.5, scheme=ProxyScheme.IMPLICIT,
                 only=("proxy_discretisation",))["proxy_discretisation"]
    assert rec.passed and "unconditionally stable" in rec.detail and "exact" in rec.detail


# ---- part 2: Newton cap ------------------------------------------------------------------------
def test_newton_cap_one_with_a_fast_motor_fails_and_reports_the_cap_needed() -> None:
    robot = load_robot(None)
    ok = verify(robot, samples=500, only=("newton_cap",))["newton_cap"]
    bad = verify(robot, samples=500, newton_max_iter=1, dtheta_max=1000.0, only=("newton_cap",))["newton_cap"]
    assert ok.passed and ok.method is Method.PROOF
    assert not bad.passed and "cap needed for 1000 rad/s" in bad.detail


def test_newton_guarantee_holds_for_an_independent_newton(robot3) -> None:
    """A numpy Newton (11) at the guaranteed speed, from the worst warm start the certificate allows."""
    ctx = context(robot3, newton_max_iter=2)
    b = newton_bounds(ctx)["constants"]
    tol, dt, n = NEWTON_TOL, CONTROL_PERIOD, robot3.n
    speed = guaranteed_speed(b, tol, 2, dt, n)
    c, kappa = b.c, b.kappa

    def holds(v: float, cap: int) -> bool:
        """The certificate's defining property, by iterating its recurrence (not its closed form): from
        e_0 = tol + kappa sqrt(n) |theta'| dt, cap steps of e <- c e^2 end within tol, and the stopping
        rule's condition c e_0 <= 1 - sqrt(c tol) holds."""
        e = e0 = tol + kappa * math.sqrt(n) * float(v) * dt
        for _ in range(cap):
            e = c * e * e
        return e <= tol * (1 + 1e-9) and c * e0 <= 1 - math.sqrt(c * tol) + 1e-12

    assert speed > 0 and holds(speed, 2) and not holds(1.01 * speed, 2)   # the largest speed with cap 2
    caps = []
    for v in np.geomspace(0.01 * speed, 100 * speed, 9):                 # the smallest cap covering a speed
        cap = needed_cap(b, tol, v, dt, n)
        caps.append(cap)
        if math.isfinite(cap):
            assert holds(v, int(cap)) and (cap == 1 or not holds(v, int(cap) - 1)), v
        else:                                  # the stopping rule's bound on e_0 binds whatever the cap
            assert not holds(v, 63)
    assert caps == sorted(caps) and 1 in caps and any(math.isfinite(k) and k > 2 for k in caps)
    m = ctx.numeric
    qs = ca.SX.sym("q", n)
    r = ca.Function("r", [qs, m.theta], [ca.substitute(m.g, m.q, qs) - m.K * (m.theta - qs)])
    jt = ca.Function("jt", [qs], [ca.substitute(m.J_t(m.q), m.q, qs)])

    def newton(theta, q, iters, stop):
        for _ in range(iters):
            step = -np.linalg.solve(np.array(jt(q)), np.array(r(q, theta)).ravel())
            q = q + step
            if stop and np.linalg.norm(step) < tol:
                break
        return q
    rng = np.random.default_rng(16)
    for _ in range(200):
        th = rng.uniform(-np.pi, np.pi, n)
        prev = th - rng.choice([-1.0, 1.0], n) * speed * dt
        q_star, q_prev = newton(th, th, 40, False), newton(prev, prev, 40, False)
        d = rng.normal(size=n)
        q_end = newton(th, q_prev + tol * d / np.linalg.norm(d), 2, True)
        assert np.linalg.norm(q_end - q_star) <= tol


# ---- part 2: sampled-data loop ------------------------------------------------------------------
def test_linearised_plant_against_finite_differences() -> None:
    """The verified loop's plant matrix against finite differences of the model's own right-hand side
    (Coulomb friction set to 0 in the robot, so both use viscous friction only); the zero-order hold
    itself is tested in ``tests/linear/``."""
    robot = load_robot(None)
    joints = tuple(replace(j, drive=replace(j.drive, motor_coulomb=0.0, link_coulomb=0.0)) for j in robot.joints)
    robot = replace(robot, joints=joints)
    ctx = context(robot)
    qd = ctx.qd
    lin = loop_at(ctx, verified_loop(ctx), 1e-3)
    A = lin.plant_A[0]
    m = ctx.numeric
    tau = ca.SX.sym("tau", m.n)
    rhs = ca.Function("rhs", [m.state, tau], [m.rhs(tau)])
    x0 = np.concatenate([qd, qd + np.array(ca.evalf(ca.substitute(m.g, m.q, ca.DM(qd)))).ravel()
                         / np.array(ca.evalf(m.K)).ravel(), np.zeros(2 * m.n)])
    np.testing.assert_allclose(lin.x_eq[0, :4 * m.n], x0, rtol=0, atol=1e-12)
    # model.state order may differ from (q, theta, q', theta'): map through names
    names = [m.state[i].name() for i in range(m.state.numel())]
    order = [names.index(x.name()) for x in (*[m.q[i] for i in range(m.n)], *[m.theta[i] for i in range(m.n)],
                                              *[m.dq[i] for i in range(m.n)], *[m.dtheta[i] for i in range(m.n)])]
    xs = np.zeros(len(names))
    xs[order] = x0
    tau0 = lin.tau_eq[0]
    h = 1e-6
    A_fd = np.zeros_like(A)
    B_fd = np.zeros_like(lin.plant_B[0])
    for k in range(len(names)):
        e = np.zeros(len(names))
        e[order[k]] = h
        A_fd[:, k] = ((np.array(rhs(xs + e, tau0)) - np.array(rhs(xs - e, tau0))).ravel() / (2 * h))[order]
    for k in range(m.n):
        e = np.zeros(m.n)
        e[k] = h
        B_fd[:, k] = ((np.array(rhs(xs, tau0 + e)) - np.array(rhs(xs, tau0 - e))).ravel() / (2 * h))[order]
    np.testing.assert_allclose(A, A_fd, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(lin.plant_B[0], B_fd, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("path, dt, passes", [
    (None, 1e-3, True), (None, 0.01, False),
    (builtin_robot_path("planar_3dof"), 1e-3, True), (builtin_robot_path("planar_3dof"), 0.01, False),
    # finding: the 4-joint test robot with the paper's gains continued is not Schur stable at 1 ms
    (DATA / "planar_4dof.toml", 1e-3, False), (DATA / "planar_4dof.toml", 2.5e-4, True),
])
def test_sampled_data_loop_on_2_3_4_joints(path, dt: float, passes: bool) -> None:
    rec = verify(load_robot(path), samples=500, dt=dt, only=("sampled_data_stable",))["sampled_data_stable"]
    assert rec.passed is passes, rec.detail
    assert "viscous only" in rec.detail and "Coulomb omitted" in rec.detail and "spectral radius" in rec.detail


# ---- part 2: single precision ------------------------------------------------------------------
def test_float32_replay_is_numpy_float32() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    fn = ca.Function("f", [x, y], [ca.sin(x) * y + x / y - ca.fmin(1, ca.fmax(-1, x)) + ca.sqrt(ca.fabs(y))])
    rng = np.random.default_rng(1)
    xs, ys = rng.uniform(-3, 3, 1000).astype(np.float32), rng.uniform(0.5, 3, 1000).astype(np.float32)
    out = run_float32(fn, [xs[None], ys[None]])[0][0]
    want = np.sin(xs) * ys + xs / ys - np.clip(xs, np.float32(-1), np.float32(1)) + np.sqrt(np.abs(ys))
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, want.astype(np.float32))
    assert np.abs(out.astype(float) - np.array(fn(xs.astype(float), ys.astype(float))).ravel()).max() > 0


@pytest.mark.parametrize("path, sensors, passes", [
    (None, None, True), (builtin_robot_path("planar_3dof"), "exact", True), (DATA / "planar_4dof.toml", None, True),
    # the shipped 3-joint arm's coarse motor encoders (8000 counts/rev) with raw differences: a rounding difference
    # flips a count, and the float loop then dithers apart from the double one by several link counts
    (builtin_robot_path("planar_3dof"), None, False)])
def test_single_precision_on_2_3_4_joints(path, sensors, passes: bool) -> None:
    rec = verify(load_robot(path), samples=500, precision="single", sensors=sensors,
                 only=("single_precision",))["single_precision"]
    assert rec.passed is passes, rec.detail
    assert rec.equation == "discrete" and "2001 ticks" in rec.detail and rec.label == "sampled (2001)"
    assert "link counts" in rec.figure and (rec.fix == "") is passes


def test_single_precision_does_not_apply_to_a_double_build() -> None:
    rec = verify(load_robot(None), samples=500, only=("single_precision",))["single_precision"]
    assert rec.method is Method.NOT_APPLICABLE and not rec.required and "--precision single" in rec.detail
