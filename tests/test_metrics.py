"""The paper's indexes on analytic signals whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.metrics import (
    MetricConfig,
    control_effort,
    index_arrays,
    overshoot_pct,
    peak_torque,
    residual_amplitude,
    run_metrics,
    settling_time,
    steady_state_error,
)

DT = 1e-4


def second_order(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), 0 < zeta < 1."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    return 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))


def exact_settling(zeta: float, wn: float, band: float) -> float:
    """Last crossing of |y - 1| = band, by root finding on the analytic response."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.arange(0, 40 / (zeta * wn), 1e-3 / wn)
    e = np.abs(second_order(t, zeta, wn) - 1) - band
    i = np.nonzero(e > 0)[0][-1]
    f = lambda s: abs(second_order(np.array([s]), zeta, wn)[0] - 1) - band  # noqa: E731
    return brentq(f, t[i], t[i + 1], xtol=1e-12) if wd > 0 else math.nan


@pytest.mark.parametrize("zeta", [0.2, 0.4, 0.6])
@pytest.mark.parametrize("y0, yd", [(0.0, 0.6), (0.5, -0.1)])
def test_second_order_step(zeta: float, y0: float, yd: float) -> None:
    wn = 20.0
    t = np.arange(0, 8.0, DT)
    A = yd - y0
    y = y0 + A * second_order(t, zeta, wn)
    mp = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    # overshoot: the first crest 1 + Mp at t = pi / wd
    assert overshoot_pct(y, y0, yd) == pytest.approx(100 * mp, rel=1e-6)
    # Amp: crest 1 + Mp, first trough 1 - Mp^2 at 2 pi / wd
    assert residual_amplitude(y, y0, yd) == pytest.approx(abs(A) * (mp + mp ** 2) / 2, rel=1e-6)
    # settling: the last exit from the 2 % band, to within the sampling (linear interpolation)
    assert settling_time(t, y, y0, yd) == pytest.approx(exact_settling(zeta, wn, 0.02), abs=DT / 10)
    # a different band is a different settling time (the band is really used)
    ts5 = settling_time(t, y, y0, yd, band=0.05)
    assert ts5 == pytest.approx(exact_settling(zeta, wn, 0.05), abs=DT / 10)
    assert ts5 < settling_time(t, y, y0, yd) - 0.01
    # steady state: the envelope is below 1e-11 in the last 10 % of 8 s
    assert steady_state_error(y, yd) == pytest.approx(0.0, abs=1e-10)
    # an offset of the final value is exactly the steady-state error
    assert steady_state_error(y + 0.002, yd) == pytest.approx(0.002, abs=1e-10)


def test_monotone_response() -> None:
    tau, A, offset = 0.2, 0.6, 0.003
    t = np.arange(0, 10.0, DT)
    y = A * (1 - np.exp(-t / tau)) + offset
    assert overshoot_pct(y, 0.0, A) == pytest.approx(100 * offset / A, rel=1e-9)
    clean = A * (1 - np.exp(-t / tau))
    assert overshoot_pct(clean, 0.0, A) == 0.0
    assert residual_amplitude(clean, 0.0, A) == 0.0
    assert settling_time(t, clean, 0.0, A) == pytest.approx(-tau * math.log(0.02), abs=DT / 10)
    assert steady_state_error(y, A) == pytest.approx(offset, rel=1e-9)


def test_signal_that_never_settles() -> None:
    A, r, w = 0.5, 0.1, 2 * np.pi * 2.0
    t = np.arange(0, 5.0, DT)           # the last 10 % (0.5 s) is one period of 2 Hz
    y = A * (1 + r * np.sin(w * t))
    assert math.isinf(settling_time(t, y, 0.0, A))
    # ...while a record that is inside the band for its whole final window has settled
    late = np.where(t < 4.0, y, A)
    # (its last exit: |r sin(w t)| = 0.02, i.e. sin(w t) = -0.2 in the last period before 4 s)
    last_exit = 4.0 - 0.5 + (2 * np.pi - np.arcsin(0.2)) / w
    assert settling_time(t, late, 0.0, A) == pytest.approx(last_exit, abs=DT / 10)
    assert overshoot_pct(y, 0.0, A) == pytest.approx(100 * r, rel=1e-6)
    assert residual_amplitude(y, 0.0, A) == pytest.approx(A * r, rel=1e-6)
    assert steady_state_error(y, A) == pytest.approx(A * r * 2 / np.pi, rel=1e-3)


def test_ripple_below_tolerance_is_not_a_crest() -> None:
    t = np.arange(0, 3.0, DT)
    clean = 0.6 * (1 - np.exp(-t / 0.1))
    ripple = clean + 1e-4 * np.sin(2 * np.pi * 50 * t)          # 1e-4 < tol = 0.1 % of 0.6
    assert residual_amplitude(ripple, 0.0, 0.6) == 0.0
    assert residual_amplitude(ripple, 0.0, 0.6, tol=1e-4) > 0    # a tolerance below the ripple sees it


def test_wiggle_during_the_rise_is_not_residual_vibration() -> None:
    t = np.arange(0, 3.0, DT)
    rise = 0.6 * (1 - np.exp(-t / 0.1))
    y = rise + 0.05 * np.exp(-t / 0.02) * np.sin(2 * np.pi * 30 * t)   # dies out before arrival
    assert residual_amplitude(y, 0.0, 0.6) == pytest.approx(0.0, abs=1e-12)


def test_zero_step() -> None:
    t = np.arange(0, 1.0, DT)
    y = np.zeros_like(t)
    assert overshoot_pct(y, 0.0, 0.0) == 0.0
    assert settling_time(t, y, 0.0, 0.0) == 0.0


def test_torque_indexes_and_batch_shapes() -> None:
    n, T, dt = 2, 1001, 1e-3
    t = np.arange(T) * dt
    tau = np.vstack([np.full(T, 2.0), np.full(T, -1.0)])
    tau[:, -1] = 100.0    # the last sample's torque acts after the record: excluded
    assert control_effort(tau[:, :-1], dt) == pytest.approx((4 + 1) * (T - 1) * dt, rel=1e-12)
    assert peak_torque(tau[:, :-1]).tolist() == [2.0, 1.0]
    q = np.vstack([0.6 * (1 - np.exp(-t / 0.1)), 0.5 * (1 - np.exp(-t / 0.05))])
    sat = np.zeros((n, T))
    sat[0, :100] = 1
    m = run_metrics(t, q, np.zeros(n), np.array([0.6, 0.5]), tau, sat)
    assert m.effort == pytest.approx(5.0, rel=1e-12)
    assert m.saturated_fraction == pytest.approx(0.1)
    assert [j.peak_torque for j in m.joints] == [2.0, 1.0]
    batch = index_arrays(t, np.stack([q, q, q]), np.zeros((3, n)), np.tile([0.6, 0.5], (3, 1)),
                         np.stack([tau] * 3), np.stack([sat] * 3))
    assert batch["amp"].shape == (3, n) and batch["effort"].shape == (3,)
    assert np.allclose(batch["t_s"][1], [m.joints[0].t_s, m.joints[1].t_s], rtol=0, atol=1e-12)
    d = m.to_dict()
    assert set(d["joints"][0]) == {"amp", "e_ss", "t_s", "overshoot_pct", "peak_torque"}


def test_never_settled_is_null_in_json() -> None:
    t = np.arange(0, 1.0, 1e-3)
    q = np.vstack([0.6 * (1 + 0.1 * np.sin(20 * t))])
    m = run_metrics(t, q, np.zeros(1), np.array([0.6]), np.zeros((1, t.size)), np.zeros((1, t.size)))
    assert m.to_dict()["joints"][0]["t_s"] is None


@pytest.mark.parametrize("field, value", [("band", 0.0), ("band", -0.1), ("ss_window", 2.0),
                                          ("extremum_tol", math.nan)])
def test_bad_config(field: str, value: float) -> None:
    with pytest.raises(FJRInputError, match=field):
        MetricConfig(**{field: value})
