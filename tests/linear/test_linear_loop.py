"""The package's one linearisation against the simulator's tick: the same matrix to RK4 accuracy.

The reference is independent of :mod:`fjr_symbolic.linear`: CasADi's Jacobian of the simulator's
one-tick map (:func:`fjr_symbolic.sim.build_tick`: RK4 substeps of the plant, Newton (11) from the
warm start, the encoders without the quantiser) at the equilibrium, with the plant's Coulomb levels
set to zero.  The tick also carries the Newton warm start; its columns must be zero (the claim that
lets the linearisation drop those states)."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from fjr_symbolic.gains import LawName, default_gains
from fjr_symbolic.laws import LAWS, gain_vector
from fjr_symbolic.linear import build_loop, law_parameters, linearise, robot_loop
from fjr_symbolic.model import build_model, parameter_names, parameter_vector
from fjr_symbolic.robot import FrictionModel, RobotDescription
from fjr_symbolic.sim import Scenario, StateLayout, build_tick

DT = 1e-3


def _qd(robot: RobotDescription) -> np.ndarray:
    return np.array([0.6, 0.5, 0.4, 0.3][:robot.n])


def _without_coulomb(robot: RobotDescription) -> np.ndarray:
    p = parameter_vector(robot).copy()
    p[[i for i, k in enumerate(parameter_names(robot)) if "_coulomb_" in k]] = 0.0
    return p


def tick_jacobian(robot: RobotDescription, law: LawName, lin, filter_tc: float | None) -> tuple[np.ndarray, ...]:
    """(the tick's Jacobian on the states of ``lin.A``, its warm-start columns there, |tick(x) - x|)."""
    n, qd = robot.n, _qd(robot)
    layout = StateLayout(n)
    tick = build_tick(robot, law, Scenario(qd=tuple(qd), ideal_sensors=filter_tc is None), quantised=False)
    x = lin.x_eq[0]
    xc = np.zeros(layout.size)
    blocks = ["q", "theta", "dq", "dtheta"] + (["z"] if robot_loop(robot, law).law_state else [])
    blocks += ["q_meas", "theta_meas", "dq_meas", "dtheta_meas"] if filter_tc is not None else []
    for k, b in enumerate(blocks):
        xc[layout.block(b)] = x[k * n:(k + 1) * n]
    xc[layout.block("qbar")] = lin.qbar_eq[0] if LAWS[law].uses_qbar else x[:n]
    X = ca.SX.sym("x", layout.size)
    gains = law_parameters(law, build_model(robot), gain_vector(law, default_gains(n).for_law(law, n), n), qd, DT)
    out = tick(xc=X, t=0, qd=qd, gains=gains,
               plant=_without_coulomb(robot), disturbance=np.zeros(n + 5), dt=DT,
               tau_limit=robot.vector("torque_limit"), resolution=np.ones(2 * n), filter_tc=filter_tc or 0.0)
    xn, J = (np.array(v) for v in ca.Function("j", [X], [out["xc_next"], ca.jacobian(out["xc_next"], X)])(xc))
    idx = np.concatenate([np.arange(layout.size)[layout.block(b)] for b in blocks])
    warm = J[np.ix_(idx, np.arange(layout.size)[layout.block("qbar")])]
    return J[np.ix_(idx, idx)], warm, np.abs(xn.ravel() - xc)[idx]


def _lin(robot: RobotDescription, law: LawName, filter_tc: float | None = None, plant: np.ndarray | None = None):
    n = robot.n
    return linearise(robot_loop(robot, law), _qd(robot)[None], gain_vector(law, default_gains(n).for_law(law, n), n)[None],
                     (parameter_vector(robot) if plant is None else plant)[None], DT, robot.vector("torque_limit"),
                     velocity_filter=filter_tc)


@pytest.mark.parametrize("law", list(LawName))
def test_tick_map_equals_the_simulators_tick(any_robot: RobotDescription, law: LawName) -> None:
    lin = _lin(any_robot, law)
    assert lin.ok[0]
    J, warm, fixed = tick_jacobian(any_robot, law, lin, None)
    np.testing.assert_allclose(fixed, 0.0, atol=1e-12)                  # the equilibrium is the tick's fixed point
    np.testing.assert_allclose(warm, 0.0, atol=1e-12)                   # Newton's warm start does not feed back
    np.testing.assert_allclose(lin.A[0], J, rtol=1e-6, atol=1e-7)       # exact ZOH vs RK4: RK4's error
    rho, rho_tick = (np.abs(np.linalg.eigvals(a)).max() for a in (lin.A[0], J))
    assert abs(rho - rho_tick) < 1e-11


@pytest.mark.parametrize("law", [LawName.PBC_LSE, LawName.PBC, LawName.PID])
def test_tick_map_with_the_encoders_equals_the_simulators_tick(robot2: RobotDescription, law: LawName) -> None:
    tf = robot2.sensors.velocity_filter
    assert tf > 0
    lin = _lin(robot2, law, tf)
    assert lin.A.shape[1] == 4 * 2 + 2 + 8 and sorted(lin.groups) == ["link", "motor", "proxy", "sensor"]
    J, warm, fixed = tick_jacobian(robot2, law, lin, tf)
    np.testing.assert_allclose(fixed, 0.0, atol=1e-12)
    np.testing.assert_allclose(warm, 0.0, atol=1e-12)
    np.testing.assert_allclose(lin.A[0], J, rtol=0, atol=1e-6)          # entries up to a / dt = 333 1/s


def test_the_encoders_move_the_slowest_mode_of_pbc(robot2: RobotDescription) -> None:
    """Issue 23: the backward differences and the filter move PBC's slowest mode from 0.916 to 0.881 1/s."""
    rates = [-np.log(np.abs(np.linalg.eigvals(_lin(robot2, LawName.PBC, tf).A[0])).max()) / DT
             for tf in (None, robot2.sensors.velocity_filter)]
    assert rates[0] == pytest.approx(0.916, abs=5e-4) and rates[1] == pytest.approx(0.881, abs=5e-4)


def _stiffer(robot: RobotDescription, factor: float) -> RobotDescription:
    joints = tuple(dataclasses.replace(j, drive=dataclasses.replace(j.drive, stiffness=j.drive.stiffness * factor))
                   for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def test_perturbed_plant_under_the_nominal_controller(robot2: RobotDescription) -> None:
    """The equilibrium of a stiffer plant under the nominal controller: the tick's fixed point; PID's integral
    removes the static error, PBC-LSE's model-based q_bar keeps one."""
    plant = parameter_vector(_stiffer(robot2, 1.1))
    pid = _lin(robot2, LawName.PID, plant=plant)
    np.testing.assert_allclose(pid.x_eq[0, :2], _qd(robot2), atol=1e-12)
    lse = _lin(robot2, LawName.PBC_LSE, plant=plant)
    assert lse.ok[0] and np.max(np.abs(lse.x_eq[0, :2] - _qd(robot2))) > 1e-6
    p = plant.copy()
    p[[i for i, k in enumerate(parameter_names(robot2)) if "_coulomb_" in k]] = 0.0
    layout = StateLayout(2)
    tick = build_tick(robot2, LawName.PBC_LSE, Scenario(qd=(0.6, 0.5), ideal_sensors=True))
    xc = np.zeros(layout.size)
    xc[:10] = lse.x_eq[0]
    xc[layout.block("qbar")] = lse.qbar_eq[0]
    out = tick(xc=xc, t=0, qd=_qd(robot2), gains=gain_vector("pbc_lse", default_gains(2).pbc_lse, 2), plant=p,
               disturbance=np.zeros(7), dt=DT, tau_limit=robot2.vector("torque_limit"), resolution=np.ones(4),
               filter_tc=0.0)
    np.testing.assert_allclose(np.array(out["xc_next"]).ravel()[:12], xc[:12], rtol=0, atol=1e-12)


def test_columns_are_independent(robot2: RobotDescription, rng) -> None:
    """A batch of columns (different plants, gains and set points) equals the columns one by one."""
    law, n = LawName.PBC_LSE, 2
    loop = robot_loop(robot2, law)
    g0 = gain_vector(law, default_gains(2).pbc_lse, n)
    qd = np.array([[0.6, 0.5], [0.2, -0.3], [-0.4, 0.1]])
    G = np.stack([g0, g0 * rng.uniform(0.8, 1.2, g0.size), g0])
    P = np.stack([parameter_vector(robot2) * rng.uniform(0.9, 1.1, parameter_vector(robot2).size) for _ in range(3)])
    both = linearise(loop, qd, G, P, DT, robot2.vector("torque_limit"))
    assert np.all(both.ok)
    for i in range(3):
        one = linearise(loop, qd[i], G[i], P[i], DT, robot2.vector("torque_limit"))
        np.testing.assert_allclose(both.A[i], one.A[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(both.x_eq[i], one.x_eq[0], rtol=0, atol=1e-13)
    assert np.max(np.abs(both.A[0] - both.A[1])) > 1e-6


def test_saturated_and_unsolvable_equilibria_are_flagged(robot2: RobotDescription) -> None:
    law = LawName.PBC_LSE
    g = gain_vector(law, default_gains(2).pbc_lse, 2)
    loop = robot_loop(robot2, law)
    lin = linearise(loop, [0.6, 0.5], g, parameter_vector(robot2), DT, [1.0, 1.0])
    assert lin.converged[0] and not lin.ok[0]                            # |tau| = g(q_d) > 1 Nm
    lin = linearise(loop, [0.6, 0.5], g, parameter_vector(robot2), DT, [1.0, 1.0], iterations=0, tol=-1.0)
    assert not lin.converged[0] and not lin.ok[0]


def test_viscous_coefficients_are_the_robot_files(robot2: RobotDescription) -> None:
    """The friction the linearisation counts is the viscous term only, for Coulomb and Stribeck alike."""
    expect = np.concatenate([robot2.vector("link_viscous"), robot2.vector("motor_viscous")])
    stribeck = dataclasses.replace(robot2, friction=dataclasses.replace(robot2.friction, model=FrictionModel.STRIBECK,
                                                                         breakaway_ratio=3.0, stribeck_velocity=0.5))
    for robot in (robot2, stribeck):
        lin = _lin(robot, LawName.PID)
        np.testing.assert_allclose(lin.viscous[0], expect, rtol=1e-14)


def test_a_law_expression_builder_needs_its_gain_layout(model2) -> None:
    law = LAWS[LawName.PBC].expr
    with pytest.raises(ValueError, match="layout"):
        build_loop(model2, model2, law)
    loop = build_loop(model2, model2, law, layout=LawName.PBC)
    assert loop.uses_qbar and loop.law_state and loop.plant_size == 0
    egc = build_loop(model2, model2, LawName.EGC)
    assert not egc.uses_qbar and not egc.law_state and egc.unknowns == 4
