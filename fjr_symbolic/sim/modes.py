"""Modes of the sampled closed loop: eigenvalues as frequency, damping, decay rate and where they live.

Near the equilibrium (51) every saturation of the laws is the identity, so the sampled
closed loop ``x+ = F(x)`` is, to first order, ``dx+ = A dx`` with ``A`` the tick map of the
package's one linearisation (:func:`fjr_symbolic.linear.linearise`: plant (1) with viscous
friction, exact zero-order hold, ideal sensors or the encoders' differences and filter).
:func:`modes` reports the eigenvalues
``lambda`` of ``A`` as continuous-time equivalents ``s = ln(lambda) / dt`` -- frequency
``|Im s| / 2 pi`` [Hz], damping ratio ``-Re s / |s|``, decay rate ``-Re s`` [1/s] -- and
which states each mode lives in, from the participation factors
``p_k = |v_k w_k| / sum_k |v_k w_k|`` (``v``, ``w`` the right and left eigenvectors), summed
over labelled state groups (motor, link, proxy, sensor).  :func:`law_modes` does it for one
law on one robot; :func:`modes_table` prints them; :func:`largest_stable_period` is the
largest control period at which the sampled loop is still Schur stable.  Like python-control's ``poles``/``damp``,
the analysis lives with the system (the simulation branch); the tuner only uses it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from fjr_symbolic.checks import API
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawGains
from fjr_symbolic.laws import LawLike, ProxyScheme, gain_vector, law_spec
from fjr_symbolic.linear import largest_stable_dt, linearise, robot_loop, spectral_radius
from fjr_symbolic.model import parameter_vector
from fjr_symbolic.robot import Robot


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of a sampled closed loop, as a continuous-time mode."""

    eigenvalue: complex
    """Discrete-time eigenvalue lambda of A [-]."""
    frequency: float
    """Damped frequency ``|Im s| / (2 pi)``, ``s = ln(lambda) / dt`` [Hz]."""
    damping: float
    """Damping ratio ``-Re s / |s|`` [-] (1 for a real mode)."""
    decay_rate: float
    """-Re s [1/s]; negative for a growing mode."""
    participation: tuple[tuple[str, float], ...]
    """(state group, share of the participation factors) pairs, summing to 1 [-]."""

    @property
    def dominant(self) -> str:
        """The state group with the largest participation."""
        return max(self.participation, key=lambda kv: kv[1])[0]


def check_matrices(A: Sequence[np.ndarray], dt: float) -> list[np.ndarray]:
    """The matrices as float arrays; an error unless dt > 0 and they are finite, square, of one size."""
    if not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise FJRInputError(API, "dt", f"must be a finite number > 0 s, got {dt!r}")
    mats = [np.asarray(a, dtype=float) for a in A]
    if not mats:
        raise FJRInputError(API, "A", "needs at least one matrix")
    m = mats[0].shape[0]
    for i, a in enumerate(mats):
        if a.ndim != 2 or a.shape != (m, m):
            raise FJRInputError(API, f"A[{i}]", f"must be square {m} x {m}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise FJRInputError(API, f"A[{i}]", "has non-finite entries")
    return mats


def spectral_decay_rate(A: np.ndarray, dt: float) -> float:
    """``-ln(max |eig A|) / dt`` [1/s]: the slowest mode's decay rate (negative if unstable)."""
    rho = float(np.max(np.abs(np.linalg.eigvals(np.asarray(A, dtype=float)))))
    return -math.log(rho) / dt if rho > 0 else math.inf


def modes(A: np.ndarray, dt: float, groups: Mapping[str, Sequence[int]] | None = None) -> tuple[Mode, ...]:
    """Modes of a sampled closed loop ``dx+ = A dx``, slowest decay first.

    Parameters
    ----------
    A : numpy.ndarray
        ``m x m`` discrete-time closed-loop matrix.
    dt : float
        Sampling period [s].
    groups : mapping str -> sequence of int, optional
        State indices of each named group (e.g. ``{"link": [0, 1, 4, 5], "motor": ...}``);
        they must partition ``range(m)``.  Default: one group per state, ``"x0"``, ``"x1"``...

    Returns
    -------
    tuple of Mode
        One per eigenvalue; a complex pair appears once (the one with ``Im lambda > 0``).
    """
    (A,) = check_matrices([A], dt)
    m = A.shape[0]
    if groups is None:
        groups = {f"x{i}": [i] for i in range(m)}
    flat = sorted(i for idx in groups.values() for i in idx)
    if flat != list(range(m)):
        raise FJRInputError(API, "groups", f"must partition the {m} states, got {dict(groups)}")
    lam, W, V = scipy.linalg.eig(A, left=True, right=True)
    out = []
    for k in range(m):
        if lam[k].imag < -1e-12 * max(1.0, abs(lam[k])):
            continue
        p = np.abs(V[:, k] * W[:, k].conj())
        total = p.sum()
        share = p / total if total > 0 else np.full(m, 1.0 / m)
        part = tuple((name, float(share[list(idx)].sum())) for name, idx in groups.items())
        mag = abs(lam[k])
        if mag == 0:
            s = complex(-math.inf, 0.0)
            freq, zeta, rate = 0.0, 1.0, math.inf
        else:
            s = complex(math.log(mag), float(np.angle(lam[k]))) / dt
            freq = abs(s.imag) / (2 * math.pi)
            rate = -s.real
            zeta = -s.real / abs(s) if abs(s) > 0 else 1.0
        out.append(Mode(complex(lam[k]), freq, zeta, rate, part))
    return tuple(sorted(out, key=lambda md: md.decay_rate))


def modes_table(modes_by_name: Mapping[str, Sequence[Mode]], count: int = 6) -> str:
    """Markdown table of the slowest ``count`` modes of each named loop (e.g. gain sets or laws)."""
    lines = ["| loop | # | frequency [Hz] | damping [-] | decay rate [1/s] | lives in (participation) |",
             "|---|---|---|---|---|---|"]
    for name, ms in modes_by_name.items():
        for i, m in enumerate(ms[:count], start=1):
            part = ", ".join(f"{g} {v:.2f}" for g, v in sorted(m.participation, key=lambda kv: -kv[1]) if v >= 0.05)
            lines.append(f"| {name} | {i} | {m.frequency:.3f} | {m.damping:.3f} | {m.decay_rate:.4g} | {part} |")
    return "\n".join(lines)


def law_modes(robot: Robot, law: LawLike, gains: LawGains, qd: Sequence[float],
              dt: float = CONTROL_PERIOD, sensors: bool = False,
              scheme: ProxyScheme | str = ProxyScheme.EXPLICIT) -> tuple[Mode, ...]:
    """Modes of one law's sampled closed loop on the nominal robot, linearised at its equilibrium.

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
    law : LawName or str
    gains : the law's gains dataclass
    qd : set point [rad]
    dt : control period [s]
    sensors : bool
        False: the law reads the exact state.  True: it reads the velocities the firmware
        computes from the robot's ``[sensors]`` encoders (backward differences, low-pass
        ``velocity_filter``; unquantised), as the simulator does without ``ideal_sensors``
        (EGC, which reads the exact state in the simulator, and a robot without
        ``[sensors]`` stay ideal).
    scheme : ProxyScheme or str
        The proxy update the firmware runs (explicit (25) or implicit).

    Returns
    -------
    tuple of Mode
        Slowest first; each says which states (link, motor, proxy, sensor) it lives in.

    Raises
    ------
    FJRInputError
        When no unsaturated equilibrium is found.
    """
    spec = law_spec(law)
    tf = robot.sensors.velocity_filter if sensors and robot.sensors is not None and not spec.exact_state else None
    lin = linearise(robot_loop(robot, spec, ProxyScheme(scheme)), np.atleast_2d(np.asarray(qd, dtype=float)),
                    gain_vector(spec, gains, robot.n)[None], parameter_vector(robot)[None], dt,
                    robot.vector("torque_limit"), velocity_filter=tf)
    if not lin.ok[0]:
        raise FJRInputError(API, "qd", f"no unsaturated equilibrium of {spec.name} found at q_d = {list(qd)}")
    return modes(lin.A[0], dt, lin.groups)


def largest_stable_period(robot: Robot, law: LawLike, gains: LawGains, qd: Sequence[float],
                          sensors: bool = False, scheme: ProxyScheme | str = ProxyScheme.EXPLICIT) -> float:
    """The largest control period dt at which the law's sampled loop is Schur stable on (0, dt] [s].

    The loop is :func:`law_modes`' (plant (1) with viscous friction, exact zero-order hold, the
    proxy updated as the firmware does it, ideal sensors or, with ``sensors``, the encoders'
    differences and filter), linearised at its equilibrium for each dt; the limit is where its
    spectral radius ``max |eig A(dt)|`` first reaches 1
    (:func:`fjr_symbolic.linear.largest_stable_dt`: log scan, then bisection).  It is the
    figure ``fjr verify`` reports for ``sampled_data_stable``; a step response simulated for a few
    seconds can look well damped above it when the unstable mode grows slowly.

    Returns
    -------
    float
        The period [s]; 0 if the loop is unstable at 10 us, ``inf`` if stable up to 1 s.
    """
    spec = law_spec(law)
    tf = robot.sensors.velocity_filter if sensors and robot.sensors is not None and not spec.exact_state else None
    loop = robot_loop(robot, spec, ProxyScheme(scheme))
    columns = (np.atleast_2d(np.asarray(qd, dtype=float)), gain_vector(spec, gains, robot.n)[None],
               parameter_vector(robot)[None])

    def radius(dt: float) -> float:
        lin = linearise(loop, *columns, dt, robot.vector("torque_limit"), velocity_filter=tf)
        A = lin.A[0]
        return float(spectral_radius(A)) if lin.ok[0] and np.all(np.isfinite(A)) else math.inf

    return largest_stable_dt(radius)
