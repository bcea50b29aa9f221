"""Sensors as built (issue 10): the motor encoders sit before the gear, so their counts per
link-side revolution are 4 x PPR x N; the torque no longer chatters at the encoder quantum."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import RobotDescription, SensorSpec, builtin_robot_path, load_robot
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


def test_transient_chatter_from_the_link_encoder_and_the_velocity_filter(robot2: RobotDescription, gains2) -> None:
    """The link-encoder velocity quantum (0.096 rad/s at 1 kHz) through PBC-LSE's K_H H term makes
    tau_m1 chatter during the transient; the robot file's 2 ms velocity filter cuts it 4x
    (measured 0.33 -> 0.08 Nm per tick) and leaves the indexes (Amp1 within 1 mrad)."""
    assert robot2.sensors is not None and robot2.sensors.velocity_filter == 0.002

    def run(tf: float):  # noqa: ANN202
        res = Simulator(robot2, "pbc_lse", Scenario(qd=QD, duration=1.0, velocity_filter=tf)).run(gains2.pbc_lse)
        w = (res.t > 0.1) & (res.t < 1.0)
        return np.mean(np.abs(np.diff(res.tau[0, w]))), res.q[0]

    (raw, q_raw), (filtered, q_f) = run(0.0), run(0.002)
    assert raw > 0.25 and filtered < 0.1
    assert np.max(np.abs(q_raw - q_f)) < 5e-3


@pytest.mark.parametrize("value", ["-0.001", "2.0", '"fast"'])
def test_bad_velocity_filter(tmp_path, value: str) -> None:
    path = tmp_path / "r.toml"
    path.write_text(builtin_robot_path().read_text().replace("velocity_filter = 0.002", f"velocity_filter = {value}"))
    with pytest.raises(FJRInputError) as err:
        load_robot(path)
    assert err.value.field == "sensors.velocity_filter"


def test_the_robot_files_filter_is_the_default(robot2: RobotDescription) -> None:
    sim = Simulator(robot2, "pbc_lse", Scenario(qd=QD))
    assert sim.velocity_filter == 0.002 and float(sim.default_inputs()["filter_tc"][0]) == 0.002
    assert Simulator(robot2, "pbc_lse", Scenario(qd=QD, velocity_filter=0.0)).velocity_filter == 0.0
    bare = dataclasses.replace(robot2, sensors=None)
    assert Simulator(bare, "pbc_lse", Scenario(qd=QD, ideal_sensors=True)).velocity_filter == 0.0
