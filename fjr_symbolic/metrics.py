"""The paper's performance indexes (section 5, Tables 1-3) on sampled step responses.

All functions are vectorised: a response ``y`` has time on the last axis, shape
``(..., T)``, and the initial value ``y0`` and the set point ``yd`` broadcast against
``y[..., 0]``; results have shape ``(...)``.  Write ``A = |yd - y0|`` for the step size and
``u = sign(yd - y0) (y - y0)`` for the response measured in the direction of the step
(``u`` goes from 0 towards ``A``).

Definitions (the paper names the indexes but not their windows; these are the workbench's):

* ``overshoot_pct`` (mu): ``100 max(0, max_t u - A) / A``  (0 for a zero step).
* ``t_s`` (settling time): the first time after which ``|y - yd| <= band A`` holds up to the
  end of the record, ``band = 0.02`` (2 % of the step) unless configured; linear
  interpolation between the samples around the last exit from the band; ``inf`` if the
  response is outside the band anywhere in the final ``ss_window`` of the record (it has
  not settled within the record); 0 if never outside.  For a joint with a zero step
  (``A = 0``) the band is empty: ``t_s`` is 0 only if the joint never moves, else ``inf``,
  and ``amp`` uses an absolute ``tol`` of ``extremum_tol`` rad.  A run with a non-finite
  sample (a diverged loop) has every index NaN (:func:`index_arrays`).
* ``e_ss`` (e_q, steady-state error): the mean of ``|y - yd|`` over the last
  ``ss_window = 10 %`` of the record (at least one sample).
* ``amp`` (Amp, residual vibration): half the difference between the first crest and
  the first trough after it.  The residual vibration starts when the response first
  arrives, ``u >= (1 - band) A`` (the whole record if it never does), so wiggles of the
  elastic transmission during the rise are not counted.  From there the first crest is
  the first running maximum of ``u`` that the response then falls below by more than
  ``tol = extremum_tol A`` (default 0.1 % of the step, a hysteresis that ignores
  encoder-level ripple); the trough is the running minimum after it, up to the first rise
  of more than ``tol`` (or the end).  No crest, e.g. a monotone response: ``amp = 0``.
* ``peak_torque``: ``max_k |tau_k|`` over the control ticks of the run.
* ``effort``: ``int tau^T tau dt``, exact for the zero-order hold: ``sum_k |tau_k|^2 dt``
  over the periods ``k = 0 .. N-1`` (the torque of the last sample acts after the record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fjr_symbolic.errors import FJRInputError


@dataclass(frozen=True)
class MetricConfig:
    """Windows and tolerances of the indexes (see the module docstring)."""

    band: float = 0.02
    """Settling band as a fraction of the step size [-] (2 %)."""
    ss_window: float = 0.1
    """Final fraction of the record over which e_ss is averaged [-]."""
    extremum_tol: float = 1e-3
    """Hysteresis of the crest/trough detection as a fraction of the step size [-]."""

    def __post_init__(self) -> None:
        for name in ("band", "ss_window", "extremum_tol"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 < v <= 1:
                raise FJRInputError("<api>", f"metrics.{name}", f"must be in (0, 1], got {v!r}")


def _direction(y: np.ndarray, y0: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(y, dtype=float)
    step = np.asarray(yd, dtype=float) - np.asarray(y0, dtype=float)
    sign = np.where(step < 0, -1.0, 1.0)
    u = sign[..., None] * (y - np.asarray(y0, dtype=float)[..., None])
    return u, np.abs(step) * np.ones(y.shape[:-1])


def overshoot_pct(y: np.ndarray, y0: np.ndarray, yd: np.ndarray) -> np.ndarray:
    """Overshoot mu [%] (module docstring)."""
    u, A = _direction(y, y0, yd)
    peak = np.max(u, axis=-1) - A
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(A > 0, 100.0 * np.maximum(peak, 0.0) / np.where(A > 0, A, 1.0), 0.0)


def settling_time(t: np.ndarray, y: np.ndarray, y0: np.ndarray, yd: np.ndarray,
                  band: float = 0.02, window: float = 0.1) -> np.ndarray:
    """Settling time t_s [s] into ``|y - yd| <= band |yd - y0|`` (module docstring); ``inf`` if never."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    e = y - np.asarray(yd, dtype=float)[..., None]
    _, A = _direction(y, y0, yd)
    b = (band * A)[..., None]
    outside = ~(np.abs(e) <= b)  # a NaN sample is outside the band
    T = y.shape[-1]
    any_out = outside.any(axis=-1)
    last = T - 1 - np.argmax(outside[..., ::-1], axis=-1)
    nxt = np.minimum(last + 1, T - 1)
    ea = np.take_along_axis(e, last[..., None], -1)[..., 0]
    eb = np.take_along_axis(e, nxt[..., None], -1)[..., 0]
    target = np.sign(ea) * b[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip(np.where(ea != eb, (ea - target) / (ea - eb), 1.0), 0.0, 1.0)
    ts = t[last] + frac * (t[nxt] - t[last])
    final = T - max(1, int(math.ceil(window * T)))
    ts = np.where(last >= final, np.inf, ts)
    return np.where(any_out, ts, t[0])


def steady_state_error(y: np.ndarray, yd: np.ndarray, window: float = 0.1) -> np.ndarray:
    """e_ss [rad]: mean |y - yd| over the final ``window`` fraction of the record."""
    y = np.asarray(y, dtype=float)
    k = max(1, int(math.ceil(window * y.shape[-1])))
    return np.mean(np.abs(y[..., -k:] - np.asarray(yd, dtype=float)[..., None]), axis=-1)


def residual_amplitude(y: np.ndarray, y0: np.ndarray, yd: np.ndarray, tol: float = 1e-3,
                       band: float = 0.02) -> np.ndarray:
    """Amp [rad]: half of first crest minus first trough (module docstring); 0 if no crest."""
    u, A = _direction(y, y0, yd)
    T = u.shape[-1]
    tol_abs = (tol * np.where(A > 0, A, 1.0))[..., None]
    idx = np.arange(T)
    arrived = u >= ((1 - band) * A)[..., None]
    start = np.where(arrived.any(axis=-1), np.argmax(arrived, axis=-1), 0)
    u = np.where(idx >= start[..., None], u, -1e300)  # before arrival: below everything, finite
    run_max = np.maximum.accumulate(u, axis=-1)
    fell = (run_max - u) > tol_abs
    has_crest = fell.any(axis=-1)
    j = np.argmax(fell, axis=-1)
    crest = np.take_along_axis(run_max, j[..., None], -1)[..., 0]
    after = idx >= j[..., None]
    run_min = np.minimum.accumulate(np.where(after, u, np.inf), axis=-1)
    rose = after & ((u - run_min) > tol_abs)
    has_rise = rose.any(axis=-1)
    k = np.argmax(rose, axis=-1)
    trough = np.where(has_rise, np.take_along_axis(run_min, k[..., None], -1)[..., 0], run_min[..., -1])
    return np.where(has_crest, 0.5 * (crest - trough), 0.0)


def peak_torque(tau: np.ndarray) -> np.ndarray:
    """max_k |tau_k| [Nm] over the last axis."""
    return np.max(np.abs(np.asarray(tau, dtype=float)), axis=-1)


def control_effort(tau: np.ndarray, dt: float) -> np.ndarray:
    """``int tau^T tau dt`` [Nm^2 s] of a ZOH torque; ``tau`` shape (..., n, N) over the N periods."""
    tau = np.asarray(tau, dtype=float)
    return np.sum(tau * tau, axis=(-2, -1)) * dt


@dataclass(frozen=True)
class JointMetrics:
    """The indexes of one joint."""

    amp: float
    """Residual vibration Amp [rad]."""
    e_ss: float
    """Steady-state error e_q [rad]."""
    t_s: float
    """Settling time [s] (``inf`` = not settled within the record)."""
    overshoot_pct: float
    """Overshoot mu [%]."""
    peak_torque: float
    """Peak |tau_m| [Nm]."""

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready (``inf`` becomes ``None``)."""
        return {k: (None if not math.isfinite(v) else float(v)) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class RunMetrics:
    """The indexes of one run: per joint, and the run's effort and saturation."""

    joints: tuple[JointMetrics, ...]
    """Per-joint indexes."""
    effort: float
    """Control effort int tau^T tau dt [Nm^2 s]."""
    saturated_fraction: float
    """Fraction of the control periods in which some joint's torque was clipped [-]."""

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form: ``{"joints": [...], "effort": ..., "saturated_fraction": ...}``."""
        return {"joints": [j.to_dict() for j in self.joints], "effort": float(self.effort),
                "saturated_fraction": float(self.saturated_fraction)}


def index_arrays(t: np.ndarray, q: np.ndarray, q0: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                 saturated: np.ndarray, config: MetricConfig = MetricConfig()) -> dict[str, np.ndarray]:
    """Every index for a batch of runs at once.

    Parameters
    ----------
    t : (T,) sample times [s] (uniform; T = N + 1 samples of N periods)
    q : (..., n, T) link positions [rad];  q0, qd : (..., n) initial position and set point [rad]
    tau : (..., n, T) applied torque [Nm];  saturated : (..., n, T) clipping flags

    Returns
    -------
    dict
        ``amp, e_ss, t_s, overshoot_pct, peak_torque`` of shape (..., n); ``effort``,
        ``saturated_fraction`` of shape (...).
    """
    t = np.asarray(t, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    periods = slice(0, max(1, t.size - 1))
    out = {
        "amp": residual_amplitude(q, q0, qd, config.extremum_tol, config.band),
        "e_ss": steady_state_error(q, qd, config.ss_window),
        "t_s": settling_time(t, q, q0, qd, config.band, config.ss_window),
        "overshoot_pct": overshoot_pct(q, q0, qd),
        "peak_torque": peak_torque(np.asarray(tau)[..., periods]),
        "effort": control_effort(np.asarray(tau)[..., periods], dt),
        "saturated_fraction": np.mean(np.any(np.asarray(saturated)[..., periods] > 0.5, axis=-2), axis=-1),
    }
    # a run with a non-finite sample (a diverged loop) has no meaningful index: NaN, never a number
    bad = ~(np.all(np.isfinite(q), axis=(-2, -1)) & np.all(np.isfinite(np.asarray(tau)), axis=(-2, -1)))
    if np.any(bad):
        for key, value in out.items():
            mask = bad if value.ndim == bad.ndim else bad[..., None]
            out[key] = np.where(mask, np.nan, value)
    return out


def run_metrics(t: np.ndarray, q: np.ndarray, q0: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                saturated: np.ndarray, config: MetricConfig = MetricConfig()) -> RunMetrics:
    """The indexes of one run; ``q``, ``tau``, ``saturated`` of shape (n, T)."""
    a = index_arrays(t, q, q0, qd, tau, saturated, config)
    joints = tuple(JointMetrics(*(float(a[k][i]) for k in ("amp", "e_ss", "t_s", "overshoot_pct", "peak_torque")))
                   for i in range(np.asarray(q).shape[0]))
    return RunMetrics(joints, float(a["effort"]), float(a["saturated_fraction"]))
