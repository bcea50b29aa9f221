"""The closed loop linearised at its equilibrium: equilibrium, Jacobian, and what it shows."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim.closed_loop import gain_names, gain_vector, plant_parameters
from fjr_symbolic.sim.linear import LinearStep, without_coulomb
from fjr_symbolic.sim.modes import modes
from fjr_symbolic.tune.certificate import certify

DT = 1e-3
QD = np.array([0.6, 0.5])


@pytest.fixture(scope="module")
def steps(robot2: RobotDescription) -> dict[LawName, LinearStep]:
    return {law: LinearStep(robot2, law) for law in LawName}


def _stiffer(robot: RobotDescription, factor: float) -> RobotDescription:
    joints = tuple(dataclasses.replace(j, drive=dataclasses.replace(j.drive, stiffness=j.drive.stiffness * factor))
                   for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def _lin(step: LinearStep, law: LawName, plant: np.ndarray, gains: np.ndarray | None = None,
         limit: np.ndarray | None = None):
    g = gain_vector(law, paper_gains(2).for_law(law), 2) if gains is None else gains
    lim = np.array([15.0, 8.0]) if limit is None else limit
    return step.linearise(QD[None], g[None], plant[None], DT, lim)


@pytest.mark.parametrize("law", list(LawName))
def test_nominal_equilibrium_is_the_set_point(steps: dict, robot2: RobotDescription, law: LawName) -> None:
    lin = _lin(steps[law], law, plant_parameters(robot2))
    assert lin.ok[0]
    x = lin.x_eq[0]
    np.testing.assert_allclose(x[:2], QD, atol=1e-9)
    np.testing.assert_allclose(x[4:8], 0.0, atol=1e-9)   # at rest
    groups = lin.groups
    assert sorted(i for idx in groups.values() for i in idx) == list(range(steps[law].m))


@pytest.mark.parametrize("law", list(LawName))
def test_jacobian_matches_finite_differences(steps: dict, robot2: RobotDescription, law: LawName) -> None:
    step = steps[law]
    lin = _lin(step, law, plant_parameters(robot2))
    x0, A = lin.x_eq[0], lin.A[0]
    g = gain_vector(law, paper_gains(2).for_law(law), 2)
    # A is the Jacobian of the plant without its Coulomb terms (sim/linear.py)
    args = {"qd": QD, "gains": g, "plant": without_coulomb(plant_parameters(robot2), robot2), "dt": DT,
            "tau_limit": np.array([15.0, 8.0])}
    h = 1e-6
    fd = np.zeros_like(A)
    for k in range(step.m):
        e = np.zeros(step.m)
        e[k] = h
        plus = np.array(step.fn(x=x0 + e, **args)["x_next"]).ravel()
        minus = np.array(step.fn(x=x0 - e, **args)["x_next"]).ravel()
        fd[:, k] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(A, fd, rtol=1e-5, atol=1e-7)


def test_fixed_point_of_a_perturbed_plant(steps: dict, robot2: RobotDescription) -> None:
    plant = plant_parameters(_stiffer(robot2, 1.1))
    pid = _lin(steps[LawName.PID], LawName.PID, plant)
    np.testing.assert_allclose(pid.x_eq[0][:2], QD, atol=1e-9)  # the integral removes the static error
    lse = _lin(steps[LawName.PBC_LSE], LawName.PBC_LSE, plant)
    assert lse.ok[0]
    assert np.max(np.abs(lse.x_eq[0][:2] - QD)) > 1e-6  # a model-based law keeps one on a wrong stiffness
    args = {"qd": QD, "gains": gain_vector("pbc_lse", paper_gains(2).pbc_lse, 2), "plant": plant, "dt": DT,
            "tau_limit": np.array([15.0, 8.0])}
    xn = np.array(steps[LawName.PBC_LSE].fn(x=lse.x_eq[0], **args)["x_next"]).ravel()
    np.testing.assert_allclose(xn, lse.x_eq[0], atol=1e-10)


def test_saturated_equilibrium_is_flagged(steps: dict, robot2: RobotDescription) -> None:
    lin = _lin(steps[LawName.PBC_LSE], LawName.PBC_LSE, plant_parameters(robot2), limit=np.array([1.0, 1.0]))
    assert not lin.ok[0]


def test_energy_terms_are_third_order_at_equilibrium(steps: dict, robot2: RobotDescription) -> None:
    """K_H and rho of (29) do not enter the linearisation (the finding of the issue), Kp does."""
    names = gain_names("pbc_lse")
    base = gain_vector("pbc_lse", paper_gains(2).pbc_lse, 2)
    idx = {k: i for i, k in enumerate([f"{k}{j}" for k in names[:6] for j in (1, 2)] + list(names[6:]))}
    step, plant = steps[LawName.PBC_LSE], plant_parameters(robot2)
    A0 = _lin(step, LawName.PBC_LSE, plant, base).A[0]
    changed = base.copy()
    changed[idx["KH"]] *= 50
    changed[[idx["rho1"], idx["rho2"]]] *= 20
    np.testing.assert_allclose(_lin(step, LawName.PBC_LSE, plant, changed).A[0], A0, rtol=0, atol=1e-12)
    kp = base.copy()
    kp[idx["Kp1"]] *= 2
    assert np.max(np.abs(_lin(step, LawName.PBC_LSE, plant, kp).A[0] - A0)) > 1e-6


def test_paper_gains_modes_and_certificate(steps: dict, robot2: RobotDescription) -> None:
    lin = _lin(steps[LawName.PBC_LSE], LawName.PBC_LSE, plant_parameters(robot2))
    ms = modes(lin.A[0], DT, lin.groups)
    oscillatory = [m for m in ms if m.frequency > 0.5 and m.decay_rate < 1e3]
    assert oscillatory and all(m.dominant in {"link", "motor", "proxy", "newton"} for m in ms)
    cert = certify([lin.A[0]], DT)
    assert cert.certified and 0 < cert.decay_rate <= cert.spectral_decay_rate * (1 + 1e-9)


def test_newton_steps_survive_singular_and_nan_columns() -> None:
    from fjr_symbolic.sim.linear import _newton_steps
    D = np.stack([np.eye(2) * 2, np.zeros((2, 2)), np.full((2, 2), np.nan)])
    r = np.array([[1.0, 2.0], [1.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(_newton_steps(D, r), [[-0.5, -1.0], [0.0, 0.0], [0.0, 0.0]], rtol=1e-15)
