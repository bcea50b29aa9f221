"""Experiment logs: reading and checking the CSV, and estimating derivatives from encoder positions.

Layout (the one of ``fjr simulate --csv``; the file may be gzip-compressed): a header line, then one
row per control tick::

    t, q_1..q_n, theta_1..theta_n, [dq_1..dq_n, dtheta_1..dtheta_n,] tau_1..tau_n

``t`` [s] evenly spaced and increasing, positions [rad] (link side, as the encoders read
them), velocities [rad/s] optional (all n of a kind or none), ``tau`` the motor torque
[Nm]; joints count from 1, columns may come in any order, other columns are refused.

Derivatives (:func:`estimate_derivatives`).  Every position channel (and the torque, so that
both sides of (1) see the same filter, below) is low-passed by a zero-phase filter: a 4th-order
Butterworth run forward and backward (``scipy.signal.filtfilt``, no phase lag), then
differentiated by central differences (velocities, when logged, are filtered and
differentiated once).  The logged torque of tick k is the one held over ``[t_k, t_k + dt)``
(zero-order hold, as the firmware and the simulator apply it), so the torque acting around
``t_k`` is ``(tau_{k-1} + tau_k) / 2``: that half-sample shift is applied before filtering.
The cut-off is chosen from the log unless given: for each position
channel the Welch periodogram of the detrended signal is compared with its own noise floor
(the median over the upper half of the band, where quantisation noise is white); the
channel's cut-off is the highest frequency at which the periodogram is still
``snr_db`` (default 60 dB) above that floor, and the filter uses the largest channel
cut-off, clipped to [0.5 Hz, fs / 10].  The first and last ``2 fs / f_c`` samples (the filter's
edge transients) are dropped, and the rest is decimated to about 20 samples per cut-off
period (the signals carry nothing above f_c).

Regressor columns (parallel filtering).  Equation (1) is nonlinear in the motion
(``M(q) q''``, ``C(q, q') q'``, ``F_c tanh(v / w)``), so the low-passed torque equals the
low-passed *regressor columns* times pi, not the regressor of the low-passed motion.  The
columns are therefore computed from positions, velocities and accelerations filtered at a
wider band (``REGRESSOR_BANDWIDTH`` = 4 times the cut-off, at most fs / 4: the products of the
motion and the fast switching of ``tanh(v / w)`` at a reversal are kept) and then go through the
same zero-phase filter as the torque before the regression.  Measured: on the shipped planar
robots (planar_3dof and nankai_2dof with the issue's encoders), with ``tanh`` of the filtered
velocity the motor inertias came out 1.5-2.5 % high, with the Coulomb columns filtered this way
0.0-0.2 %; on the spatial development arm (tests/data/identify_urdf/dev_yse, exact positions, a
log with joint oscillations up to about 10 Hz) the regressor of the motion filtered at the
10 Hz cut-off put the smallest products of inertia 45-335 % off, the filtered columns 2 %.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.signal

from fjr_symbolic.checks import read_csv
from fjr_symbolic.errors import FJRInputError

_COLUMN = re.compile(r"^(q|theta|dq|dtheta|tau)_([1-9][0-9]*)$")
_REQUIRED = ("q", "theta", "tau")
_OPTIONAL = ("dq", "dtheta")


@dataclass(frozen=True, eq=False)
class ExperimentLog:
    """One logged experiment, checked: evenly spaced time, finite values, one column per joint."""

    source: str
    """File the log came from (for messages)."""
    t: np.ndarray
    """Sample times (N,) [s]."""
    q: np.ndarray
    """Link positions (n, N) [rad]."""
    theta: np.ndarray
    """Motor positions, link side (n, N) [rad]."""
    tau: np.ndarray
    """Motor torques (n, N) [Nm]."""
    dq: np.ndarray | None = None
    """Logged link velocities (n, N) [rad/s], if any."""
    dtheta: np.ndarray | None = None
    """Logged motor velocities (n, N) [rad/s], if any."""
    sha256: str = ""
    """SHA-256 of the file's bytes (hex; empty for a log not read from a file), for provenance."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[0]

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return float(self.t[1] - self.t[0])

    def __len__(self) -> int:
        return self.t.size


def read_log(path: str | Path, n: int | None = None) -> ExperimentLog:
    """Read and check a log file (module docstring); ``n`` the prior's joint count.

    The file may be gzip-compressed (recognised by its first bytes, whatever its name); its
    SHA-256 is that of the bytes on disk.

    Raises
    ------
    FJRInputError
        Naming the file and the column (or line) for an unreadable or non-UTF-8 file, a
        missing, misnamed or repeated column, a joint count other than ``n``, a line with more
        or fewer values than the header, a non-number, NaN or inf, non-increasing or unevenly
        spaced time (:func:`~fjr_symbolic.checks.read_csv` reads the numbers).
    """
    src = str(path)
    names, rows = read_csv(path, "t, q_i, theta_i, tau_i")
    log = parse_log(names, rows, src, n)
    return dataclasses.replace(log, sha256=hashlib.sha256(Path(path).read_bytes()).hexdigest())


def parse_log(names: list[str], rows: list[list[float]], src: str, n: int | None = None) -> ExperimentLog:
    """Check a header and the rows of numbers read from it (see :func:`read_log`)."""
    index: dict[str, dict[int, int]] = {k: {} for k in _REQUIRED + _OPTIONAL}
    for col, name in enumerate(names):
        if name == "t":
            continue
        m = _COLUMN.match(name)
        if m is None:
            raise FJRInputError(src, name or f"<column {col + 1}>",
                                "unknown column (expected t, q_i, theta_i, [dq_i, dtheta_i,] tau_i, i = 1..n)")
        index[m.group(1)][int(m.group(2))] = col
    if "t" not in names:
        raise FJRInputError(src, "t", "missing column (the header must have t, q_i, theta_i, [dq_i, dtheta_i,] tau_i)")
    joints = max(index["q"]) if index["q"] else 0
    if joints == 0:
        raise FJRInputError(src, "q_1", "missing column")
    if n is not None and joints != n:
        raise FJRInputError(src, f"q_{joints}", f"the log has {joints} joints, the prior robot {n}")
    n = joints
    for kind in _REQUIRED + _OPTIONAL:
        have = index[kind]
        if kind in _OPTIONAL and not have:
            continue
        for i in range(1, n + 1):
            if i not in have:
                raise FJRInputError(src, f"{kind}_{i}", "missing column")
        extra = sorted(set(have) - set(range(1, n + 1)))
        if extra:
            raise FJRInputError(src, f"{kind}_{extra[0]}", f"joint {extra[0]} does not exist (the log has {n} joints)")
    if not rows:
        raise FJRInputError(src, "<data>", "no data rows")
    data = np.array(rows, dtype=float)
    t = data[:, names.index("t")]
    if t.size >= 2:
        step = np.diff(t)
        if np.any(step <= 0):
            k = int(np.flatnonzero(step <= 0)[0])
            raise FJRInputError(src, "t", f"time must increase: row {k + 2} has t = {t[k + 1]!r} after {t[k]!r}")
        h = float(np.median(step))
        uneven = np.flatnonzero(np.abs(step - h) > 1e-3 * h)
        if uneven.size:
            k = int(uneven[0])
            raise FJRInputError(src, "t", f"unevenly spaced: step {step[k]:.6g} s at row {k + 2}, "
                                f"the median step is {h:.6g} s")

    def block(kind: str) -> np.ndarray | None:
        if not index[kind]:
            return None
        return np.vstack([data[:, index[kind][i]] for i in range(1, n + 1)])

    q, theta, tau = block("q"), block("theta"), block("tau")
    assert q is not None and theta is not None and tau is not None  # required columns, checked above
    return ExperimentLog(source=src, t=t, q=q, theta=theta, tau=tau, dq=block("dq"), dtheta=block("dtheta"))


@dataclass(frozen=True, eq=False)
class Derivatives:
    """Filtered signals and their derivatives at every sample; ``keep`` selects the samples the
    regression uses (edges trimmed, decimated)."""

    source: str
    """File of the log."""
    t: np.ndarray
    """Times (N,) [s]."""
    q: np.ndarray
    """(n, N) [rad]."""
    dq: np.ndarray
    """(n, N) [rad/s]."""
    ddq: np.ndarray
    """(n, N) [rad/s^2]."""
    theta: np.ndarray
    """(n, N) [rad]."""
    dtheta: np.ndarray
    """(n, N) [rad/s]."""
    ddtheta: np.ndarray
    """(n, N) [rad/s^2]."""
    tau: np.ndarray
    """Filtered motor torque (n, N) [Nm]."""
    tau_measured: np.ndarray
    """The logged (unfiltered) motor torque (n, N) [Nm]."""
    cutoff: float
    """Cut-off frequency used [Hz]."""
    chosen_from_log: bool
    """True if the cut-off was chosen from the log."""
    keep: slice
    """The samples the regression uses."""
    wide: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    """``(q, dq, ddq, theta, dtheta, ddtheta)`` through the filter at ``REGRESSOR_BANDWIDTH`` times the
    cut-off, each (n, N): the signals the regressor columns are computed from."""

    def states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The regressor inputs ``(q, dq, ddq, theta, dtheta, ddtheta)`` at every sample."""
        return self.q, self.dq, self.ddq, self.theta, self.dtheta, self.ddtheta

    @property
    def fs(self) -> float:
        """Sample rate of the log [Hz]."""
        return 1.0 / float(self.t[1] - self.t[0])

    @property
    def fs_kept(self) -> float:
        """Rate of the kept samples [Hz]."""
        return self.fs / (self.keep.step or 1)

    def lowpass(self, x: np.ndarray) -> np.ndarray:
        """``x`` (rows along time, every sample) through the same zero-phase filter."""
        return _lowpass(x, self.cutoff, self.fs)


REGRESSOR_BANDWIDTH = 4.0
"""The signals inside the regressor columns are filtered at this multiple of the cut-off [-]."""

FILTER_ORDER = 4
"""Order of the Butterworth low-pass (run forward and backward: effective order 8, zero phase)."""


def choose_cutoff(log: ExperimentLog, snr_db: float = 60.0) -> float:
    """The cut-off chosen from the log's position spectra [Hz] (module docstring)."""
    fs = 1.0 / log.dt
    nper = int(min(len(log), max(256, 2 ** int(math.log2(max(len(log) // 8, 1))))))
    best = 0.0
    for x in np.vstack([log.q, log.theta]):
        f, P = scipy.signal.welch(scipy.signal.detrend(x), fs=fs, nperseg=nper)
        floor = float(np.median(P[f >= fs / 4]))
        if floor <= 0:
            floor = float(np.max(P)) * 1e-12
        above = np.flatnonzero(P > floor * 10 ** (snr_db / 10))
        if above.size:
            best = max(best, float(f[above[-1]]))
    return float(np.clip(best, 0.5, fs / 10))


def _lowpass(x: np.ndarray, cutoff: float, fs: float) -> np.ndarray:
    b, a = scipy.signal.butter(FILTER_ORDER, cutoff / (fs / 2))
    return scipy.signal.filtfilt(b, a, x, axis=-1, padtype="odd", padlen=min(x.shape[-1] - 1, 3 * int(fs / cutoff)))


def minimum_samples(cutoff: float, fs: float) -> int:
    """Fewest samples a log needs for the filter at ``cutoff``: the trimmed edges plus 10 kept."""
    return 2 * edge_samples(cutoff, fs) + 10 * decimation(cutoff, fs)


def edge_samples(cutoff: float, fs: float) -> int:
    """Samples dropped at each end (the filter's transients): ``2 fs / f_c``."""
    return math.ceil(2 * fs / cutoff)


def decimation(cutoff: float, fs: float) -> int:
    """Keep every k-th sample, ``k = max(1, floor(fs / (20 f_c)))``."""
    return max(1, math.floor(fs / (20 * cutoff)))


def estimate_derivatives(log: ExperimentLog, cutoff: float | None = None, snr_db: float = 60.0) -> Derivatives:
    """Zero-phase filtered positions, velocities, accelerations and torque (module docstring).

    Raises
    ------
    FJRInputError
        If the cut-off is not in (0, fs/2) or the log is too short for the filter.
    """
    fs = 1.0 / log.dt
    chosen = cutoff is None
    fc = choose_cutoff(log, snr_db) if cutoff is None else float(cutoff)
    if not (math.isfinite(fc) and 0 < fc < fs / 2):
        raise FJRInputError(log.source, "cutoff", f"must be in (0, fs/2 = {fs / 2:g}) Hz, got {cutoff!r}")
    if len(log) < minimum_samples(fc, fs):
        raise FJRInputError(log.source, "t", f"{len(log)} samples are too few for the derivative filter at "
                            f"{fc:.3g} Hz (needs at least {minimum_samples(fc, fs)})")
    h = log.dt

    def diff(x: np.ndarray) -> np.ndarray:
        return np.gradient(x, h, axis=1)

    def band(f: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        q, th = _lowpass(log.q, f, fs), _lowpass(log.theta, f, fs)
        dq = _lowpass(log.dq, f, fs) if log.dq is not None else diff(q)
        dth = _lowpass(log.dtheta, f, fs) if log.dtheta is not None else diff(th)
        return q, dq, diff(dq), th, dth, diff(dth)

    q, dq, ddq, th, dth, ddth = band(fc)
    # the torque of tick k is held over [t_k, t_k + dt): centred at t_k it is the mean of ticks k-1 and k
    held = np.concatenate([log.tau[:, :1], 0.5 * (log.tau[:, 1:] + log.tau[:, :-1])], axis=1)
    tau = _lowpass(held, fc, fs)
    keep = slice(edge_samples(fc, fs), len(log) - edge_samples(fc, fs), decimation(fc, fs))
    return Derivatives(source=log.source, t=log.t, q=q, dq=dq, ddq=ddq, theta=th, dtheta=dth, ddtheta=ddth, tau=tau,
                       tau_measured=log.tau, cutoff=fc, chosen_from_log=chosen, keep=keep,
                       wide=band(min(REGRESSOR_BANDWIDTH * fc, fs / 4)))
