"""The sampled loop of :func:`fjr_symbolic.linear.linearise` against independent computations: a 1-joint
loop written by hand and discretised by scipy's ``cont2discrete``, the zero-order hold against a fine
RK4 run, the static torque gain against the equilibrium a torque bias moves, the dt bisection."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from repo_paths import DATA

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.laws import LAWS, LawOutput, gain_vector
from fjr_symbolic.linear import (
    build_loop,
    continuous_matrix,
    exact_zoh,
    largest_stable_dt,
    linearise,
    robot_loop,
    spectral_radius,
    static_torque_gain,
)
from fjr_symbolic.linear.sampled import _newton_steps, expm
from fjr_symbolic.model import build_model, parameter_vector
from fjr_symbolic.robot import RobotDescription, load_robot

DT = 1e-3


@pytest.fixture(scope="module")
def pendulum() -> RobotDescription:
    return load_robot(DATA / "planar_1dof.toml")


@pytest.mark.parametrize("qd", [0.0, 0.7])
def test_one_joint_pid_loop_written_by_hand(pendulum: RobotDescription, qd: float) -> None:
    """PID (53) on a pendulum: M = m lc^2 + I, g = grav m lc sin q; tau = Kp(theta_d - theta) - Kd theta'
    + g(q_d) + Ki z, z' = q_d - q; plant by scipy's ZOH, the law state by the explicit update."""
    j, d = pendulum.joints[0], pendulum.joints[0].drive
    M, c = j.link_mass * j.link_com ** 2 + j.link_inertia, pendulum.gravity * j.link_mass * j.link_com
    k, Jm, bl, bm = d.stiffness, d.motor_inertia, d.link_viscous, d.motor_viscous
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-(k + c * math.cos(qd)) / M, k / M, -bl / M, 0], [k / Jm, -k / Jm, 0, -bm / Jm]])
    B = np.array([[0], [0], [0], [1 / Jm]])
    Phi, Gam, *_ = scipy.signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), DT, method="zoh")
    g = paper_gains(1).pid
    Kp, Kd, Ki = g.Kp[0], g.Kd[0], g.Ki[0]
    T_x, T_z = np.array([[0, -Kp, 0, -Kd]]), np.array([[Ki]])
    expect = np.block([[Phi + Gam @ T_x, Gam @ T_z], [DT * np.array([[-1, 0, 0, 0]]), np.eye(1)]])
    lin = linearise(robot_loop(pendulum, LawName.PID), [qd], gain_vector("pid", g, 1), parameter_vector(pendulum),
                    DT, pendulum.vector("torque_limit"))
    assert lin.ok[0]
    np.testing.assert_allclose(lin.x_eq[0], [qd, qd + c * math.sin(qd) / k, 0, 0, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(lin.A[0], expect, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(continuous_matrix(lin)[0], np.block([[A + B @ T_x, B @ T_z], [np.array([[-1, 0, 0, 0]]), np.zeros((1, 1))]]),
                               rtol=1e-12, atol=1e-12)


def test_zero_order_hold_against_a_fine_rk4_run(robot2: RobotDescription) -> None:
    """Phi x + Gamma u of :func:`exact_zoh` equals 2000 RK4 steps of x' = A x + B u over dt (and batches)."""
    lin = linearise(robot_loop(robot2, LawName.PBC), [0.6, 0.5], gain_vector("pbc", paper_gains(2).pbc, 2),
                    parameter_vector(robot2), DT, robot2.vector("torque_limit"))
    A, B = lin.plant_A[0], lin.plant_B[0]
    Phi, Gam = exact_zoh(A, B, DT)
    x, u = np.full(A.shape[0], 1e-3), np.ones(B.shape[1])
    y, steps = x.copy(), 2000
    h = DT / steps
    for _ in range(steps):
        k1 = A @ y + B @ u
        k2 = A @ (y + h / 2 * k1) + B @ u
        k3 = A @ (y + h / 2 * k2) + B @ u
        k4 = A @ (y + h * k3) + B @ u
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(Phi @ x + Gam @ u, y, rtol=1e-9, atol=1e-12)
    P2, G2 = exact_zoh(np.stack([A, 2 * A]), np.stack([B, B]), DT)
    np.testing.assert_allclose(P2[0], Phi, rtol=0, atol=1e-15)
    assert np.max(np.abs(P2[1] - Phi)) > 1e-4


@pytest.mark.parametrize("scale", [1e-4, 0.3, 3.0, 40.0])
def test_batched_expm_equals_scipys(scale: float, rng) -> None:
    X = rng.normal(size=(5, 7, 7)) * scale
    expect = np.stack([scipy.linalg.expm(x) for x in X])
    # relative to each matrix's largest entry (the entries of exp(40 X) span many decades)
    err = np.max(np.abs(expm(X) - expect), axis=(1, 2)) / np.max(np.abs(expect), axis=(1, 2))
    assert np.all(err < 1e-13), err


def test_newton_steps_survive_singular_and_nan_columns() -> None:
    D = np.stack([np.eye(2) * 2, np.zeros((2, 2)), np.full((2, 2), np.nan)])
    r = np.array([[1.0, 2.0], [1.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(_newton_steps(D, r), [[-0.5, -1.0], [0.0, 0.0], [0.0, 0.0]], rtol=1e-15)


def test_static_torque_gain_is_the_equilibrium_shift_of_a_torque_bias(model2) -> None:
    """G = d q_static / d tau_err: the equilibrium of PBC-LSE plus a constant motor-torque bias moves by G bias."""
    base = LAWS[LawName.PBC_LSE].expr
    bias = np.array([1e-4, -2e-4])

    def biased(model, s, scheme):
        out = base(model, s, scheme)
        return LawOutput(out.tau + bias, out.z_dot, out.terms)

    g = gain_vector("pbc_lse", paper_gains(2).pbc_lse, 2)
    nominal = linearise(build_loop(model2, model2, LawName.PBC_LSE), [0.6, 0.5], g, None, DT)
    shifted = linearise(build_loop(model2, model2, biased, layout=LawName.PBC_LSE), [0.6, 0.5], g, None, DT)
    assert nominal.ok[0] and shifted.ok[0]
    G = static_torque_gain(nominal)[0]
    moved = shifted.x_eq[0, :2] - nominal.x_eq[0, :2]
    assert np.max(np.abs(moved)) > 1e-6
    np.testing.assert_allclose(moved, G @ bias, rtol=1e-4, atol=1e-12)
    # a law state that integrates nothing: the continuous loop is singular, no static offset bounds the error
    drifting = dataclasses.replace(nominal, Z_x=0 * nominal.Z_x, Z_z=0 * nominal.Z_z)
    assert np.all(np.isinf(static_torque_gain(drifting)))


def test_continuous_loop_is_the_limit_of_the_sampled_one(robot2: RobotDescription) -> None:
    """ln(eig A) / dt -> eig of the continuous loop as dt -> 0 (at dt = 1 us, to dt |lambda|^2)."""
    loop = robot_loop(robot2, LawName.PBC)
    g = gain_vector("pbc", paper_gains(2).pbc, 2)
    lin = linearise(loop, [0.6, 0.5], g, parameter_vector(robot2), 1e-6)
    cont = np.sort_complex(np.linalg.eigvals(continuous_matrix(lin)[0]))
    sampled = np.sort_complex(np.log(np.linalg.eigvals(lin.A[0]).astype(complex)) / 1e-6)
    np.testing.assert_allclose(sampled, cont, rtol=1e-4)


def test_largest_stable_dt_by_bisection(robot2: RobotDescription) -> None:
    assert largest_stable_dt(lambda h: 1.0 + h) == 0.0
    assert largest_stable_dt(lambda h: 0.5) == math.inf
    assert largest_stable_dt(lambda h: h / 0.0123) == pytest.approx(0.0123, rel=1e-11)
    loop = robot_loop(robot2, LawName.PBC_LSE)
    g = gain_vector("pbc_lse", paper_gains(2).pbc_lse, 2)

    def radius(h: float) -> float:
        return float(spectral_radius(linearise(loop, [0.6, 0.5], g, parameter_vector(robot2), h).A[0]))

    dt_max = largest_stable_dt(radius)
    assert 1e-3 < dt_max < 0.1
    assert radius(dt_max * (1 - 1e-9)) < 1 <= radius(dt_max * (1 + 1e-6))


def test_bad_arguments(robot2: RobotDescription) -> None:
    loop = robot_loop(robot2, LawName.PID)
    g = gain_vector("pid", paper_gains(2).pid, 2)
    p = parameter_vector(robot2)
    for dt in (0.0, -1e-3, math.nan):
        with pytest.raises(ValueError, match="dt"):
            linearise(loop, [0.6, 0.5], g, p, dt)
    with pytest.raises(ValueError, match="velocity_filter"):
        linearise(loop, [0.6, 0.5], g, p, DT, velocity_filter=-1.0)
    with pytest.raises(ValueError, match="gains"):
        linearise(loop, [0.6, 0.5], g[:-1], p, DT)
    with pytest.raises(ValueError, match="plant"):
        linearise(loop, [[0.6, 0.5]] * 3, g, np.stack([p, p]), DT)
    with pytest.raises(ValueError, match="joints"):
        build_loop(build_model(robot2), build_model(load_robot(DATA / "planar_1dof.toml")), LawName.PID)
