"""The smallest Newton tolerance (11) a floating-point type can reach for a robot.

Newton's step ``||q_j - q_(j-1)||`` (the stopping test of the generated ``fjr_newton``)
cannot fall below the rounding of the iterate: at the solution each component of the step
is the rounding error of the residual ``K (theta - q) - g(q)`` divided by its Jacobian,
about one unit in the last place of the link angles.  For angles up to ``A`` the floor of
the step norm is therefore of the order ``eps A sqrt(n)`` (``eps`` = machine epsilon of
``fjr_real``: 1.19e-7 for float, 2.2e-16 for double); a tolerance below it makes every
call run the full Newton cap and return ``FJR_E_NEWTON``.  :func:`reachable_newton_tol`
takes ``A = n pi`` (the absolute angle of the last link for joint angles in [-pi, pi]) and a
safety factor :data:`SAFETY` of rounding errors; the tests show that the controller built
with this value converges at random states of that range, and that 1e-12 in single
precision never converges.

The same floor is held against the one precision criterion (:mod:`fjr_symbolic.conditions`):
a type whose rounding of q_bar alone (the floor) reaches N = 1 link-encoder count cannot
resolve the link position to the arm's encoder, so that build is refused whatever the
tolerance policy (``--precision double`` is the fix); e.g. float on a 2^24-count encoder.
"""

from __future__ import annotations

import math
import warnings
from enum import Enum

from fjr_symbolic.conditions import Precision, precision_criterion
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import Robot

SAFETY = 4.0
"""Units of rounding (ulps of the largest angle) the Newton step may keep at the solution [-]."""

EPSILON = {p: p.epsilon for p in Precision}
"""Machine epsilon of ``fjr_real`` per precision [-]."""


class TolerancePolicy(str, Enum):
    """What a build does with a Newton tolerance below :func:`reachable_newton_tol`."""

    REFUSE = "refuse"
    """Raise :class:`~fjr_symbolic.errors.FJRInputError` naming the value it would take."""
    CLAMP = "clamp"
    """Use the reachable value instead, with a warning."""


def angle_range(robot: Robot) -> float:
    """The largest absolute link angle considered, ``n pi`` [rad] (joint angles in [-pi, pi])."""
    return robot.n * math.pi


def reachable_newton_tol(robot: Robot, precision: Precision | str) -> float:
    """``SAFETY * eps * angle_range * sqrt(n)`` rounded up to two significant digits [rad]."""
    eps = EPSILON[Precision(precision)]
    raw = SAFETY * eps * angle_range(robot) * math.sqrt(robot.n)
    exponent = math.floor(math.log10(raw)) - 1
    return float(f"{math.ceil(raw / 10.0 ** exponent)}e{exponent}")


def check_newton_tol(robot: Robot, newton_tol: float, precision: Precision | str,
                     policy: TolerancePolicy | str = TolerancePolicy.REFUSE, source: str = "<api>") -> float:
    """The Newton tolerance a build of ``precision`` will use: ``newton_tol`` if reachable.

    Raises
    ------
    FJRInputError
        If ``newton_tol`` is below :func:`reachable_newton_tol` and ``policy`` is REFUSE, or if that
        floor itself reaches N link counts of the arm (the precision criterion; any policy).
    """
    floor = reachable_newton_tol(robot, precision)
    precision = Precision(precision)
    criterion = precision_criterion(robot)
    counts = floor / float(criterion.resolution.min())
    if counts >= criterion.n_counts:
        raise FJRInputError(source, "precision", f"{precision.value} precision resolves q_bar only to {floor:.2g} rad, "
                            f"{counts:.3g} link counts of this arm's finest link encoder (the precision criterion: "
                            f"< {criterion.n_counts:g}); use --precision double")
    if newton_tol >= floor:
        return float(newton_tol)
    text = (f"{newton_tol:g} rad is below what {precision.value} precision can reach for this robot "
            f"(about {SAFETY:g} ulps of angles up to {angle_range(robot):.3g} rad: {floor:.2g} rad); Newton would "
            f"run the full cap every tick and return FJR_E_NEWTON")
    if TolerancePolicy(policy) is TolerancePolicy.REFUSE:
        raise FJRInputError(source, "newton_tol", f"{text}; use newton_tol >= {floor:.2g} (or --clamp-tolerance)")
    warnings.warn(f"newton_tol {text}; using {floor:.2g} rad", stacklevel=2)
    return floor
