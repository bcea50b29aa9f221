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
"""

from __future__ import annotations

import math
import sys
import warnings
from enum import Enum

import numpy as np

from fjr_symbolic.codegen.options import Precision
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import Robot

SAFETY = 4.0
"""Units of rounding (ulps of the largest angle) the Newton step may keep at the solution [-]."""

EPSILON = {Precision.SINGLE: float(np.finfo(np.float32).eps), Precision.DOUBLE: sys.float_info.epsilon}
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
        If ``newton_tol`` is below :func:`reachable_newton_tol` and ``policy`` is REFUSE.
    """
    floor = reachable_newton_tol(robot, precision)
    if newton_tol >= floor:
        return float(newton_tol)
    precision = Precision(precision)
    text = (f"{newton_tol:g} rad is below what {precision.value} precision can reach for this robot "
            f"(about {SAFETY:g} ulps of angles up to {angle_range(robot):.3g} rad: {floor:.2g} rad); Newton would "
            f"run the full cap every tick and return FJR_E_NEWTON")
    if TolerancePolicy(policy) is TolerancePolicy.REFUSE:
        raise FJRInputError(source, "newton_tol", f"{text}; use newton_tol >= {floor:.2g} (or --clamp-tolerance)")
    warnings.warn(f"newton_tol {text}; using {floor:.2g} rad", stacklevel=2)
    return floor
