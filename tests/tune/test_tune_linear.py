"""What the tuner's linear analysis shows: the energy terms of (29) are invisible to it, and the paper's
gains give modes and a certificate (the linearisation itself is tested in ``tests/linear/``)."""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.laws import gain_names, gain_vector
from fjr_symbolic.linear import LinearLoop, linearise, robot_loop
from fjr_symbolic.model import parameter_vector
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim.modes import modes
from fjr_symbolic.tune.certificate import certify

DT = 1e-3
QD = np.array([0.6, 0.5])


@pytest.fixture(scope="module")
def loop(robot2: RobotDescription) -> LinearLoop:
    return robot_loop(robot2, LawName.PBC_LSE)


def _A(loop: LinearLoop, robot: RobotDescription, gains: np.ndarray) -> np.ndarray:
    lin = linearise(loop, QD, gains, parameter_vector(robot), DT, robot.vector("torque_limit"))
    assert lin.ok[0]
    return lin.A[0]


def test_energy_terms_are_third_order_at_equilibrium(loop: LinearLoop, robot2: RobotDescription) -> None:
    """K_H and rho of (29) do not enter the linearisation (the finding of the issue), Kp does."""
    names = gain_names("pbc_lse")
    base = gain_vector("pbc_lse", paper_gains(2).pbc_lse, 2)
    idx = {k: i for i, k in enumerate([f"{k}{j}" for k in names[:6] for j in (1, 2)] + list(names[6:]))}
    A0 = _A(loop, robot2, base)
    changed = base.copy()
    changed[idx["KH"]] *= 50
    changed[[idx["rho1"], idx["rho2"]]] *= 20
    np.testing.assert_allclose(_A(loop, robot2, changed), A0, rtol=0, atol=1e-12)
    kp = base.copy()
    kp[idx["Kp1"]] *= 2
    assert np.max(np.abs(_A(loop, robot2, kp) - A0)) > 1e-6


def test_paper_gains_modes_and_certificate(loop: LinearLoop, robot2: RobotDescription) -> None:
    lin = linearise(loop, QD, gain_vector("pbc_lse", paper_gains(2).pbc_lse, 2), parameter_vector(robot2), DT,
                    robot2.vector("torque_limit"))
    ms = modes(lin.A[0], DT, lin.groups)
    oscillatory = [m for m in ms if m.frequency > 0.5 and m.decay_rate < 1e3]
    assert oscillatory and all(m.dominant in {"link", "motor", "proxy"} for m in ms)
    cert = certify([lin.A[0]], DT)
    assert cert.certified and 0 < cert.decay_rate <= cert.spectral_decay_rate * (1 + 1e-9)
