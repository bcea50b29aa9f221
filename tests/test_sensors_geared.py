"""Sensors as built (issue 10): the motor encoders sit before the gear, so their counts per
link-side revolution are 4 x PPR x N; the torque no longer chatters at the encoder quantum."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from fjr_symbolic.robot import RobotDescription, SensorSpec, builtin_robot_path
from fjr_symbolic.sim import Scenario, Simulator

QD = (0.6, 0.5)
PPR = (4000, 2000)      # the paper's motor encoders
GEAR_RATIO = 100        # stated in the robot file


def test_counts_follow_from_ppr_and_the_stated_gear_ratio(robot2: RobotDescription) -> None:
    text = builtin_robot_path().read_text()
    assert re.search(r"gear ratio N = 100", text)
    assert robot2.sensors is not None
    assert robot2.sensors.motor_counts_per_rev == tuple(4 * p * GEAR_RATIO for p in PPR)
    assert robot2.sensors.link_counts_per_rev == (65536, 65536)
    # J = N^2 J_rotor with the rotor inertias of the file's comment (1e-5, 3e-6 kg m^2)
    np.testing.assert_allclose(robot2.vector("motor_inertia"), np.array([1e-5, 3e-6]) * GEAR_RATIO ** 2, rtol=1e-12)


def _chatter(robot: RobotDescription, law: str, gains) -> np.ndarray:
    """Mean |tau_m(t_k) - tau_m(t_{k-1})| per tick over the last second of a 3 s step [Nm], per joint."""
    res = Simulator(robot, law, Scenario(qd=QD, duration=3.0)).run(gains.for_law(law))
    tau = res.tau[:, res.t >= 2.0]
    return np.mean(np.abs(np.diff(tau, axis=1)), axis=1)


@pytest.mark.parametrize("law", ["pbc_lse", "pbc"])
def test_steady_state_torque_chatter_before_and_after(robot2: RobotDescription, gains2, law: str) -> None:
    """Counted per link-side revolution (16000 / 8000, the old file) the motor-velocity quantum
    (2 pi / 16000 / 1 ms = 0.39 rad/s) times Kd makes tau_m jump by tenths of a Nm every tick."""
    old = dataclasses.replace(robot2, sensors=SensorSpec((16000, 8000), (65536, 65536)))
    before, after = _chatter(old, law, gains2), _chatter(robot2, law, gains2)
    assert np.max(before) > 0.25          # measured: pbc_lse 0.41 / 0.003, pbc 0.30 / 1.02 Nm per tick
    assert np.max(after) < 0.03           # measured: pbc_lse 0.014 / 0.002, pbc 0.011 / 0.009 Nm per tick
    assert np.max(after) < 0.05 * np.max(before)
