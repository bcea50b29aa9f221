"""The compiled C controller in the loop reproduces the Python simulation's trajectory (issues 4 and 5).

Both sides start at rest at 0 with exact measurement: the simulator (``fjr_symbolic.sim``,
compiled mapaccum horizon) and the generated ``fjr_step`` driving the same plant (1) with the
same RK4 substeps (``fjr_symbolic.target.host_measure.closed_loop``).
"""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.model import build_model
from fjr_symbolic.sim import Scenario, Simulator
from fjr_symbolic.target.host import ControllerLib, compile_shared
from fjr_symbolic.target.host_measure import closed_loop

pytestmark = pytest.mark.needs_cc

QD = (0.6, 0.5)
TICKS = 2001


@pytest.fixture(scope="module")
def c_lib(tmp_path_factory, robot2, gains2):
    d = tmp_path_factory.mktemp("c_in_loop")
    write_files(generate(robot2, gains2, CodegenOptions(qd=QD)), d)
    return ControllerLib(compile_shared(d, d / "libfjr.so"), robot2.n, "pbc_lse")


@pytest.fixture(scope="module")
def python_run(robot2, gains2):
    scenario = Scenario(qd=QD, ideal_sensors=True, duration=(TICKS - 1) * 1e-3)
    return Simulator(robot2, "pbc_lse", scenario).run(gains2.pbc_lse)


def test_c_controller_in_the_loop_reproduces_the_simulation(robot2, c_lib, python_run):
    xs, taus, _ = closed_loop(c_lib, build_model(robot2), np.zeros(4 * robot2.n), TICKS)
    assert python_run.q.shape == (2, TICKS)
    np.testing.assert_allclose(xs[:, :2].T, python_run.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(xs[:, 2:4].T, python_run.theta, rtol=0, atol=1e-10)
    np.testing.assert_allclose(taus.T, python_run.tau, rtol=0, atol=1e-8)
    assert np.max(np.abs(python_run.q[:, -1] - np.array(QD))) < 0.05  # it did move to the set point


def test_a_different_gain_in_c_is_seen(robot2, gains2, c_lib, python_run):
    p = c_lib.default_params()
    c_lib.set_params(p, {"Kd": 1.02 * np.array(gains2.pbc_lse.Kd)})
    xs, _, _ = closed_loop(c_lib, build_model(robot2), np.zeros(4 * robot2.n), TICKS, params=p)
    assert np.max(np.abs(xs[:, :2].T - python_run.q)) > 1e-4
