"""The discrete-time conditions several branches check, each stated once (below the branches).

``fjr verify`` proves them, ``fjr tune`` searches inside them, the generated C refuses run-time
parameters that break the cheap ones, and PIL judges its run by the precision criterion; all
of them read the statements and the closed forms here, so that they cannot disagree:

* **The precision criterion** (:class:`PrecisionCriterion`): a build of a given floating-point
  type is acceptable on an arm when the link position its arithmetic moves, relative to
  exact (double) arithmetic, stays below ``N`` link-encoder counts on every joint,
  ``N = PRECISION_COUNTS = 1``.  Why one count: the link encoder is the sensor that measures
  the result (the paper's e_ss is read from it); a deviation below one count cannot be seen
  by the arm's own measurement, one count or more is a different measured response.  A robot
  file without ``[sensors]`` is judged at the paper's 65536 counts per revolution.
  ``fjr verify``'s ``single_precision`` estimates the deviation by replaying the tick in
  float32 in the closed loop, PIL measures it on the target, and the generated C's Newton
  tolerance check refuses a type that cannot even resolve q_bar to it.
* **The explicit proxy bound** (:func:`explicit_proxy_limit`): the firmware's
  ``e_p <- e_p + dt e_p'`` of (25) is a contraction iff ``dt < 2 min(S_i, Kd_i / Kp_i)``
  (slopes ``-1/S`` unsaturated, ``-Kp/Kd`` saturated); the implicit scheme has no bound.
* **The Newton certificate** (:func:`guaranteed_speed`, :func:`planar_newton_constants`): the
  capped, warm-started Newton (11) reaches ``newton_tol`` every tick while
  ``|theta'| <= |theta'|_max``; for a planar chain its constants are closed forms of the
  gravity coefficients and the stiffnesses.

This module imports only the ground floor (defaults, errors, gains) and the robot descriptions.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import Robot

PRECISION_COUNTS = 1.0
"""N of the precision criterion: the largest link deviation a build's arithmetic may cause [link counts]."""
LINK_COUNTS_PER_REV = 65536
"""Link encoder resolution used when the robot file has no ``[sensors]``: the paper's 65536 PPR (section 7)."""


class Precision(str, Enum):
    """Floating-point type of a controller build (``fjr_real`` of the generated C)."""

    DOUBLE = "double"
    """IEEE binary64 (``typedef double fjr_real``)."""
    SINGLE = "single"
    """IEEE binary32 (``typedef float fjr_real``): float math functions and literals only,
    for FPUs without double support such as the Cortex-M4F."""

    @property
    def c_type(self) -> str:
        """The C type name."""
        return "double" if self is Precision.DOUBLE else "float"

    @property
    def epsilon(self) -> float:
        """Machine epsilon of the type [-]."""
        return float(np.finfo(np.float32).eps) if self is Precision.SINGLE else sys.float_info.epsilon


class Sensors(str, Enum):
    """What the controller reads: the exact state, or the robot file's encoders."""

    EXACT = "exact"
    """The exact plant state (no quantisation, no differences)."""
    ENCODERS = "encoders"
    """The robot file's ``[sensors]``: quantised positions, differenced and filtered velocities."""


def sensors_of(robot: Robot, ideal: bool = False) -> Sensors:
    """The sensors of a run: exact with ``ideal`` or without ``[sensors]``, else the encoders."""
    return Sensors.EXACT if ideal or robot.sensors is None else Sensors.ENCODERS


def link_counts(robot: Robot) -> np.ndarray:
    """Link encoder counts per revolution per joint: the robot's ``[sensors]``, else :data:`LINK_COUNTS_PER_REV`."""
    if robot.sensors is not None:
        return np.asarray(robot.sensors.link_counts_per_rev, dtype=float)
    return np.full(robot.n, float(LINK_COUNTS_PER_REV))


@dataclass(frozen=True)
class PrecisionCriterion:
    """The one precision criterion: a build's link deviation below ``n_counts`` link counts per joint."""

    counts_per_rev: tuple[float, ...]
    """Link encoder counts per revolution, one per joint [counts/rev]."""
    from_sensors: bool
    """True if the counts are the robot file's ``[sensors]``, False for the paper's default."""
    n_counts: float = PRECISION_COUNTS
    """N: the largest admissible deviation [link counts]."""

    def __post_init__(self) -> None:
        if not self.counts_per_rev or not all(math.isfinite(c) and c > 0 for c in self.counts_per_rev):
            raise FJRInputError("<api>", "counts_per_rev", f"must be positive counts, got {self.counts_per_rev!r}")
        if not (math.isfinite(self.n_counts) and self.n_counts > 0):
            raise FJRInputError("<api>", "n_counts", f"must be a finite number > 0, got {self.n_counts!r}")

    @property
    def resolution(self) -> np.ndarray:
        """One link count per joint, ``2 pi / counts`` [rad]."""
        return 2 * np.pi / np.asarray(self.counts_per_rev, dtype=float)

    @property
    def tolerance(self) -> np.ndarray:
        """The admissible deviation per joint, ``N`` counts [rad]."""
        return self.n_counts * self.resolution

    def in_counts(self, deviation: ArrayLike) -> np.ndarray:
        """A link deviation per joint [rad] in link counts [-] (NaN stays NaN)."""
        return np.asarray(deviation, dtype=float) / self.resolution

    def accepts(self, deviation: ArrayLike) -> bool:
        """True iff every joint's deviation [rad] is finite and below ``N`` counts."""
        c = self.in_counts(deviation)
        return bool(np.all(np.isfinite(c)) and np.all(c < self.n_counts))

    def statement(self) -> str:
        """The criterion in words, with its resolution."""
        where = ("the robot file's [sensors]" if self.from_sensors
                 else f"the paper's {LINK_COUNTS_PER_REV} (no [sensors])")
        counts = ", ".join(f"{c:g}" for c in self.counts_per_rev)
        return (f"link deviation below {self.n_counts:g} link count(s) per joint ({counts} counts/rev from {where}: "
                + ", ".join(f"{x:.3g}" for x in self.tolerance) + " rad)")

    def describe(self, deviation: ArrayLike) -> str:
        """``max |dq| per joint [rad] = [counts]`` and the verdict against ``N``."""
        d = np.asarray(deviation, dtype=float)
        c = self.in_counts(d)
        return ("max |q - q_ref| per joint " + ", ".join(f"{x:.3g}" for x in d) + " rad = "
                + ", ".join(f"{x:.3g}" for x in c) + f" link counts (must be < {self.n_counts:g})")


def precision_criterion(robot: Robot) -> PrecisionCriterion:
    """The criterion for ``robot``: its link encoders (or the paper's 65536 counts per revolution)."""
    return PrecisionCriterion(tuple(float(c) for c in link_counts(robot)), robot.sensors is not None)


# ---------------------------------------------------------------------------------------------- proxy
def explicit_proxy_limit(S: ArrayLike, Kd: ArrayLike, Kp: ArrayLike) -> np.ndarray:
    """Per joint ``2 min(S_i, Kd_i / Kp_i)`` [s]: the explicit update of (25) is a contraction iff dt is below it.

    The update ``e <- e + dt f(e)`` has the slopes ``1 - dt / S_i`` where sat is the identity
    and ``1 - dt Kp_i / Kd_i`` where it is +-1 (:func:`fjr_symbolic.laws.common.proxy`);
    both lie in (-1, 1) iff ``dt < 2 S_i`` and ``dt < 2 Kd_i / Kp_i``.
    """
    s, kd, kp = (np.asarray(x, dtype=float) for x in (S, Kd, Kp))
    return 2 * np.minimum(s, kd / kp)


def explicit_proxy_fix(S: ArrayLike, Kd: ArrayLike, Kp: ArrayLike, dt: float) -> str:
    """What to change when the explicit proxy bound fails: the binding joint and gain, with dt/2."""
    s, kd, kp = (np.asarray(x, dtype=float) for x in (S, Kd, Kp))
    parts = []
    for i in range(s.size):
        if kd[i] / kp[i] <= dt / 2:
            parts.append(f"raise Kd_{i + 1}/Kp_{i + 1} (now {kd[i] / kp[i]:.3g} s) above dt/2 = {dt / 2:.3g} s")
        if s[i] <= dt / 2:
            parts.append(f"raise S_{i + 1} (now {s[i]:.3g} s) above dt/2 = {dt / 2:.3g} s")
    return ("; ".join(parts) or "keep dt below 2 min(S_i, Kd_i/Kp_i)") + ", or use --scheme implicit"


# ---------------------------------------------------------------------------------------------- Newton
@dataclass(frozen=True)
class NewtonConstants:
    """The constants of the Newton certificate (affine-covariant form, :func:`guaranteed_speed`)."""

    a: float
    """``1 / (1 - zeta_2 / min K)``: bounds ``||(I + K^-1 J_g)^-1||`` and ``||J_qbar||`` [-]."""
    L: float
    """Lipschitz constant of ``K^-1 J_g`` (2-norm) [1/rad]."""
    certified: bool
    """Both bounds are certificates (not samples)."""

    @property
    def c(self) -> float:
        """``a L / 2``: Newton's error obeys ``e_{k+1} <= c e_k^2`` [1/rad]."""
        return self.a * self.L / 2

    @property
    def kappa(self) -> float:
        """Bound of ``||J_qbar||``, so ``|q_bar'| <= kappa |theta'|`` [-]."""
        return self.a


def planar_lipschitz(coefficients: ArrayLike, K: ArrayLike) -> float:
    """``L_K = sum_k |c_k| k sqrt(sum_{i <= k} K_i^-2)`` for the chain ``U_g = -sum_k c_k cos(s_k)`` [1/rad].

    ``s_k = q_1 + ... + q_k``, the absolute angle of link k.

    ``J_g = sum_k c_k cos(s_k) a_k a_k^T`` (``a_k`` the first k unit entries), so
    ``||K^-1 dJ_g[v]|| <= sum_k |c_k| |a_k . v| ||K^-1 a_k|| |a_k| <= L_K |v|``.
    """
    c, Kv = np.asarray(coefficients, dtype=float), np.asarray(K, dtype=float)
    return float(sum(abs(ck) * (k + 1) * math.sqrt(float(np.sum(Kv[:k + 1] ** -2.0))) for k, ck in enumerate(c)))


def planar_newton_constants(coefficients: ArrayLike, K: ArrayLike, zeta2: float) -> NewtonConstants:
    """The certificate's constants of a planar chain (closed forms; A1 ``zeta_2 < min K`` needed)."""
    Kmin = float(np.min(np.asarray(K, dtype=float)))
    a = 1 / (1 - zeta2 / Kmin) if zeta2 < Kmin else math.inf
    return NewtonConstants(a=a, L=planar_lipschitz(coefficients, K), certified=math.isfinite(a))


def newton_drift(constants: NewtonConstants, speed: float, dt: float, n: int) -> float:
    """``kappa sqrt(n) |theta'|_max dt``: how far q_bar moves in one tick at the largest motor speed [rad]."""
    return constants.kappa * math.sqrt(n) * speed * dt


def guaranteed_speed(constants: NewtonConstants, tol: float, cap: int, dt: float, n: int) -> float:
    """Largest ``|theta'|_max`` [rad/s] for which ``cap`` warm-started Newton steps reach ``tol``.

    With ``e_{k+1} <= c e_k^2`` (:class:`NewtonConstants`) and the previous q_bar within ``tol``,
    ``e_0 <= tol + kappa sqrt(n) |theta'|_max dt``; ``cap`` steps give
    ``e_cap <= c^{2^cap - 1} e_0^{2^cap} <= tol`` iff ``(c e_0)^{2^cap} <= c tol``.  If the
    stopping rule (a step below tol) ends earlier, ``e_k <= c tol^2 / (1 - c e_0)^2 <= tol``
    needs ``c e_0 <= 1 - sqrt(c tol)``.  Both conditions are what the generated C checks.
    """
    c = constants.c
    if not math.isfinite(c) or c <= 0 or c * tol >= 1:
        return 0.0 if c != 0 else math.inf
    e0_cap = math.exp((math.log(tol) - (2 ** cap - 1) * math.log(c)) / 2 ** cap)
    e0_stop = (1 - math.sqrt(c * tol)) / c
    e0 = min(e0_cap, e0_stop)
    return max(0.0, (e0 - tol) / (constants.kappa * math.sqrt(n) * dt))


def needed_cap(constants: NewtonConstants, tol: float, speed: float, dt: float, n: int) -> float:
    """Smallest cap whose :func:`guaranteed_speed` covers ``speed`` (inf if none up to 63 does)."""
    for cap in range(1, 64):
        if guaranteed_speed(constants, tol, cap, dt, n) >= speed:
            return cap
    return math.inf
