"""Edge cases of the simulator and the indexes: diverged runs, a foreign dt, the disturbance's first tick."""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.metrics import index_arrays, settling_time
from fjr_symbolic.sim import Case, Scenario, Simulator


def test_nan_samples_are_outside_the_band_and_make_every_index_nan():
    t = np.linspace(0, 1, 101)
    y = 1 - np.exp(-10 * t)
    y_bad = y.copy()
    y_bad[60:] = np.nan
    assert np.isinf(settling_time(t, y_bad, np.array(0.0), np.array(1.0)))
    q = np.stack([y, y_bad])[None]                     # (1 run, 2 joints, T)
    ind = index_arrays(t, q, np.zeros((1, 2)), np.ones((1, 2)), np.zeros((1, 2, 101)), np.zeros((1, 2, 101)))
    for key, value in ind.items():
        assert np.all(np.isnan(value)), key
    good = index_arrays(t, q[:, :1], np.zeros((1, 1)), np.ones((1, 1)), np.zeros((1, 1, 101)), np.zeros((1, 1, 101)))
    assert np.all(np.isfinite(good["amp"])) and np.isfinite(good["effort"]).all()


def test_a_diverging_loop_is_not_reported_as_a_number(robot2, gains2):
    sc = Scenario(qd=(0.6, 0.5), duration=1.0, dt=0.03, ideal_sensors=True)
    r = Simulator(robot2, "pbc_lse", sc).run(gains2.pbc_lse, tau_limit=np.full(2, 1e300))
    assert not np.all(np.isfinite(r.q))
    m = r.metrics()
    assert all(np.isnan(j.amp) and np.isnan(j.overshoot_pct) for j in m.joints)


def test_another_dt_is_refused(robot2, gains2):
    sim = Simulator(robot2, "pid", Scenario(qd=(0.6, 0.5), duration=0.2))
    with pytest.raises(FJRInputError, match="built for dt"):
        sim.run(gains2.pid, dt=np.array([2e-3]))
    with pytest.raises(FJRInputError, match="not an input"):
        sim.run(gains2.pid, d_t=np.array([2e-3]))


def test_disturbance_starts_at_the_first_tick_at_or_after_its_start(robot2, gains2):
    base = Scenario(qd=(0.6, 0.5), duration=0.5, ideal_sensors=True)
    nominal = Simulator(robot2, "pid", base).run(gains2.pid)
    dist = Simulator(robot2, "pid", base.with_(case=Case.DISTURBANCE, disturbance_start=0.3004,
                                              disturbance_duration=0.05)).run(gains2.pid)
    changed = np.flatnonzero(np.any(np.abs(dist.q - nominal.q) > 0, axis=0))
    # torque first applied over [0.301, 0.302): the state differs from tick 302 on
    assert dist.t[changed[0]] == pytest.approx(0.302, abs=1e-12)
