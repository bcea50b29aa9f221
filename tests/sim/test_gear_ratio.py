"""``gear_ratio`` (issue 21.5): motor encoder counts per MOTOR revolution, every other drive field link-side.

A file with ``gear_ratio = 100`` and counts per motor revolution is the same robot as the file
without gears whose counts are per link-side revolution (x 100): the same simulation to 1e-12 rad.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import RobotDescription, builtin_robot_path, load_robot
from fjr_symbolic.robot_gains import derived_gains
from fjr_symbolic.sim import Scenario, Simulator

GEARED = builtin_robot_path("planar_3dof")


@pytest.fixture(scope="module")
def link_side(tmp_path_factory: pytest.TempPathFactory) -> RobotDescription:
    """The shipped 3-joint robot written without gear ratios, its counts multiplied by 100 by hand."""
    text = GEARED.read_text()
    assert text.count("gear_ratio = 100") == 3
    text = text.replace("gear_ratio = 100\n", "")
    text = text.replace("motor_counts_per_rev = [16000, 8000, 8000]", "motor_counts_per_rev = [1600000, 800000, 800000]")
    path = tmp_path_factory.mktemp("gear") / "link_side.toml"
    path.write_text(text)
    return load_robot(path)


def test_the_shipped_three_joint_file_states_its_gear(robot3: RobotDescription) -> None:
    assert re.search(r"gear ratio 100", GEARED.read_text())
    np.testing.assert_array_equal(robot3.vector("gear_ratio"), [100.0, 100.0, 100.0])
    assert robot3.sensors is not None and robot3.sensors.motor_counts_per_rev == (16000, 8000, 8000)
    motor, link = robot3.sensors.resolution(robot3.vector("gear_ratio"))
    np.testing.assert_allclose(motor, 2 * np.pi / np.array([1.6e6, 8e5, 8e5]), rtol=1e-15, atol=0)
    np.testing.assert_allclose(link, 2 * np.pi / 65536, rtol=1e-15, atol=0)


def test_geared_file_simulates_like_the_link_side_file(robot3: RobotDescription, link_side: RobotDescription) -> None:
    np.testing.assert_array_equal(link_side.vector("gear_ratio"), [1.0, 1.0, 1.0])
    gains = derived_gains(robot3).pbc_lse
    scenario = Scenario(qd=(0.4, 0.3, 0.2), duration=0.6)
    a = Simulator(robot3, "pbc_lse", scenario).run(gains)
    b = Simulator(link_side, "pbc_lse", scenario).run(gains)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.theta, b.theta, rtol=0, atol=1e-12)


def test_counts_read_per_link_revolution_would_differ(robot3: RobotDescription, tmp_path) -> None:
    """Without the gear the same counts quantise theta 100x coarser: the runs differ (so the test above can fail)."""
    path = tmp_path / "nogear.toml"
    path.write_text(GEARED.read_text().replace("gear_ratio = 100\n", ""))
    nogear = load_robot(path)
    gains = derived_gains(robot3).pbc_lse
    scenario = Scenario(qd=(0.4, 0.3, 0.2), duration=0.6)
    a = Simulator(robot3, "pbc_lse", scenario).run(gains)
    b = Simulator(nogear, "pbc_lse", scenario).run(gains)
    assert np.max(np.abs(a.theta - b.theta)) > 1e-6


@pytest.mark.parametrize("value", ["0", "-2", '"x"'])
def test_bad_gear_ratio(tmp_path, value: str) -> None:
    path = tmp_path / "r.toml"
    path.write_text(GEARED.read_text().replace("gear_ratio = 100", f"gear_ratio = {value}", 1))
    with pytest.raises(FJRInputError) as err:
        load_robot(path)
    assert "gear_ratio" in err.value.field
