"""verify's single_precision replays the closed loop the simulator (and PIL) run: its double run is the
simulator's run, tick by tick, with the exact state and with the robot file's encoders.

A replay that integrates another time step (it once integrated 2 dt per tick), quantises other encoder
steps (it once ignored the gear ratio) or filters the velocities otherwise judges another loop than the
one the firmware runs; the precision criterion is then about nothing PIL can confirm."""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.gains import paper_gains
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.sim import Scenario, simulate
from fjr_symbolic.verify.context import Context, VerifyOptions, load_gainset
from fjr_symbolic.verify.precision import reference_runs

TICKS = 601
"""0.6 s at 1 kHz: the step's fast part, where a wrong time step or encoder step shows at once."""


@pytest.mark.parametrize("path", [None, builtin_robot_path("planar_3dof")], ids=["builtin", "planar_3dof"])
@pytest.mark.parametrize("sensors", ["exact", "encoders"])
def test_the_double_replay_is_the_simulators_run(path, sensors: str) -> None:
    robot = load_robot(path)
    qd = tuple(round(0.6 - 0.1 * i, 10) for i in range(robot.n))
    gains = paper_gains(robot.n)
    opt = VerifyOptions(samples=100, precision="single", sensors=sensors, qd=qd)
    ctx = Context(name=robot.name, numeric=build_model(robot), symbolic=build_model(robot),
                  gains=load_gainset(gains, robot.n, opt.law_name), options=opt)
    q64, _, _ = reference_runs(ctx, TICKS)
    sim = simulate(robot, "pbc_lse", gains, Scenario(qd=qd, duration=(TICKS - 1) * 1e-3,
                                                      ideal_sensors=sensors == "exact"))
    q = np.asarray(sim.q)[:, :TICKS]
    # the same tick and plant; only the RK4 substep count may differ (the simulator's is the law's)
    np.testing.assert_allclose(q64, q, rtol=0, atol=1e-6)
