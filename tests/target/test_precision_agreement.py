"""One precision criterion (issue 25): verify's single_precision and PIL's match agree, on two arms.

The criterion (fjr_symbolic.conditions): a float build moves the links by less than N = 1 link-encoder count
from the double build.  verify estimates the deviation with its float32 replay on the host, PIL measures it
on the emulated Cortex-M4F against the host simulation; both read the robot file's encoders.  The built-in
arm (fine motor encoders, filtered velocities) passes both; the shipped 3-joint arm (8000-count motor
encoders, raw differences) fails both: a rounding difference flips a count and the loops dither apart."""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.conditions import precision_criterion
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.sim import Scenario
from fjr_symbolic.target import run_pil
from fjr_symbolic.verify import PRECISION_DURATION, verify

pytestmark = pytest.mark.needs_qemu


@pytest.mark.parametrize("path, accepted", [(None, True), (builtin_robot_path("planar_3dof"), False)])
def test_verify_and_pil_give_the_same_verdict(path, accepted: bool) -> None:
    robot = load_robot(path)
    gains = paper_gains(robot.n)
    rec = verify(robot, gains, samples=500, precision="single", only=("single_precision",))["single_precision"]
    qd = tuple(round(0.6 - 0.1 * i, 10) for i in range(robot.n))
    # the same run on both sides: the reference step of verify's replay, as long
    pil = run_pil(robot, gains, "pbc_lse", Scenario(qd=qd, duration=PRECISION_DURATION), precision="single")
    assert rec.passed is accepted, rec.detail
    assert pil.matches() is accepted, pil.counts
    # both judge by the same statement: N link counts of this arm's link encoders
    crit = precision_criterion(robot)
    assert pil.criterion == crit and f"< {crit.n_counts:g}" in rec.figure
    np.testing.assert_allclose(pil.tolerance, 2 * np.pi / np.array(robot.sensors.link_counts_per_rev), rtol=1e-12)
    if accepted:   # both within the criterion's one count
        assert pil.counts.max() < 1 and rec.max_residual < 1
    else:          # both reject: beyond the criterion's one count
        assert pil.counts.max() > 1 and rec.max_residual > 1
