"""Each law against an independent numpy transcription of its equation (tests/reference_2dof.py)."""

from __future__ import annotations

import numpy as np
import pytest
import reference_2dof as ref

from fjr_symbolic.energy import energy_functions
from fjr_symbolic.gains import LawName, default_gains
from fjr_symbolic.laws import LAWS, ProxyScheme, build_law_function
from fjr_symbolic.linear import lqr_gain

N_POINTS = 300


def _inputs(gains, q, theta, dq, dtheta, z, qd, dt=1e-3, qbar0=None):
    args = dict(q=q, theta=theta, dq=dq, dtheta=dtheta, z=z, qd=qd, dt=dt,
                qbar0=theta if qbar0 is None else qbar0, **gains.arrays())
    if hasattr(gains, "newton_tol"):
        args.update(newton_tol=1e-15, newton_max_iter=8)  # run Newton to convergence
    return args


def _states(rng, n=2):
    for _ in range(N_POINTS):
        q = rng.uniform(-1.5, 1.5, n)
        theta = q + rng.uniform(-0.3, 0.3, n)
        yield q, theta, rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-0.2, 0.2, n), rng.uniform(-1, 1, n)


@pytest.mark.parametrize("scheme", list(ProxyScheme))
@pytest.mark.parametrize("law", [LawName.PBC_LSE, LawName.PBC])
def test_proxy_laws_match_numpy(robot2, model2, gains2, rng, law, scheme):
    f = build_law_function(model2, law, scheme)
    g = gains2.for_law(law)
    dt = 2e-3
    for q, th, dq, dth, ep, qd in _states(rng):
        out = f(**_inputs(g, q, th, dq, dth, ep, qd, dt))
        use_dt = dt if scheme is ProxyScheme.IMPLICIT else None
        if law is LawName.PBC_LSE:
            tau, ep_dot, xbar, H = ref.pbc_lse(robot2, g, q, th, dq, dth, ep, qd, use_dt)
            assert float(out["H"]) == pytest.approx(H, rel=1e-9, abs=1e-11)
        else:
            tau, ep_dot, xbar = ref.pbc(robot2, g, q, th, dq, dth, ep, qd, use_dt)
        np.testing.assert_allclose(np.array(out["qbar"]).ravel(), xbar, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(np.array(out["tau"]).ravel(), tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(np.array(out["z_dot"]).ravel(), ep_dot, rtol=1e-9, atol=1e-9)
        assert float(out["converged"]) == 1.0


def test_egc_matches_numpy(robot2, model2, gains2, rng):
    f = build_law_function(model2, LawName.EGC)
    g = gains2.egc
    for q, th, dq, dth, z, qd in _states(rng):
        out = f(**_inputs(g, q, th, dq, dth, z, qd))
        np.testing.assert_allclose(np.array(out["tau"]).ravel(), ref.egc(robot2, g, q, th, dq, dth, qd),
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(np.array(out["z_dot"]).ravel(), 0.0)


def test_pid_matches_numpy(robot2, model2, gains2, rng):
    f = build_law_function(model2, LawName.PID)
    g = gains2.pid
    for q, th, dq, dth, z, qd in _states(rng):
        out = f(**_inputs(g, q, th, dq, dth, z, qd))
        tau, zdot = ref.pid(robot2, g, q, th, dq, dth, z, qd)
        np.testing.assert_allclose(np.array(out["tau"]).ravel(), tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.array(out["z_dot"]).ravel(), zdot, rtol=1e-12, atol=1e-15)


def test_implicit_proxy_solves_backward_euler_of_24(robot2, model2, gains2, rng):
    """e_p+ = e_p + dt v satisfies Kp e_p+ + Kd v in Gamma sgn(psi(e_p+) - S v), sgn set-valued at 0.

    psi (19)-(21) contains -e_p, so psi(e_p+) = psi(e_p) - dt v: the whole of (24) is implicit."""
    g = gains2.pbc_lse
    f = build_law_function(model2, LawName.PBC_LSE, ProxyScheme.IMPLICIT)
    Kp, Kd, S, Gam = (np.array(getattr(g, k)) for k in ("Kp", "Kd", "S", "Gamma"))
    dt = 5e-3
    hit_interior = hit_boundary = 0
    for q, th, dq, dth, ep, qd in _states(rng):
        out = f(**_inputs(g, q, th, dq, dth, ep, qd, dt))
        v = np.array(out["z_dot"]).ravel()
        xbar = np.array(out["qbar"]).ravel()
        _, psi, _, _ = ref.proxy_terms(robot2, g, th, dth, ep, qd, xbar)
        y = (Kp * (ep + dt * v) + Kd * v) / Gam
        arg = (psi - dt * v) - S * v
        for yi, ai in zip(y, arg):
            if abs(yi) < 1 - 1e-9:
                assert abs(ai) < 1e-9
                hit_interior += 1
            else:
                assert abs(yi) == pytest.approx(1.0, abs=1e-9) and np.sign(ai) == np.sign(yi)
                hit_boundary += 1
    assert hit_interior > 0 and hit_boundary > 0


def test_newton_stopping_rule_and_cap(robot2, model2, rng):
    F = energy_functions(model2)["qbar"]
    for _ in range(100):
        theta = rng.uniform(-2, 2, 2)
        exact = ref.qbar(robot2, theta)
        cold = F(theta=theta, qbar0=theta, newton_tol=1e-14, newton_max_iter=8)
        np.testing.assert_allclose(np.array(cold["qbar"]).ravel(), exact, rtol=0, atol=1e-13)
        one = F(theta=theta, qbar0=theta, newton_tol=1e-14, newton_max_iter=1)
        assert float(one["iterations"]) == 1.0 and float(one["converged"]) == 0.0
        warm = F(theta=theta, qbar0=exact + 1e-4, newton_tol=1e-3, newton_max_iter=5)
        assert float(warm["iterations"]) == 1.0 and float(warm["converged"]) == 1.0


def test_energy_V_and_theta_d(robot2, model2, gains2, rng):
    F = energy_functions(model2)
    g = gains2.pbc_lse
    K, J = robot2.vector("stiffness"), robot2.vector("motor_inertia")
    for _ in range(100):
        q, th, dq, dth, ep, qd = (rng.uniform(-1, 1, 2) for _ in range(6))
        xbar = ref.qbar(robot2, th)
        H = ref.energy_H(robot2, q, dq, th, xbar)
        e_sigma = qd - xbar - ep
        V = 0.5 * g.KH * H**2 + 0.5 * dth @ (J * dth) + 0.5 * ep @ (np.array(g.Kp) * ep) + np.sum(
            np.abs(np.array(g.Gamma) * e_sigma))
        out = F["V"](q=q, dq=dq, theta=th, dtheta=dth, qbar=xbar, ep=ep, qd=qd, Kp=g.Kp, Gamma=g.Gamma, KH=g.KH)
        assert float(out["V"]) == pytest.approx(V, rel=1e-12)
        _, _, gd, _, _, _ = ref.mass_coriolis_gravity(robot2, qd, dq)
        np.testing.assert_allclose(np.array(F["theta_d"](qd=qd)["theta_d"]).ravel(), qd + gd / K, rtol=1e-13)


@pytest.mark.parametrize("law", list(LawName))
def test_three_joint_laws_build_and_are_finite(robot3, model3, law, rng):
    f = build_law_function(model3, law)
    g = default_gains(3).for_law(law, 3)
    for q, th, dq, dth, z, qd in list(_states(rng, 3))[:50]:
        args = _inputs(g, q, th, dq, dth, z, qd)
        if law is LawName.LQR:  # its Function takes the designed feedback L, not the weights
            del args["Q"], args["R"]
            args["L"] = lqr_gain(model3, qd, 1e-3, g.Q, g.R)
        out = f(**args)
        assert np.all(np.isfinite(np.array(out["tau"])))
    assert LAWS[law].name == law.value


def test_newton_runs_when_newton_max_iter_is_left_out(robot2, model2, gains2):
    """gains.arrays() has no newton_max_iter: the Function must not default it to 0 iterations."""
    f = build_law_function(model2, LawName.PBC_LSE)
    theta = np.array([0.8, 0.5])
    out = f(q=[0.6, 0.5], theta=theta, dq=[0, 0], dtheta=[0, 0], z=[0, 0], qbar0=theta, qd=[0.6, 0.5],
            **gains2.pbc_lse.arrays())
    np.testing.assert_allclose(np.array(out["qbar"]).ravel(), ref.qbar(robot2, theta), atol=1e-6)
    assert float(out["converged"]) == 1.0
