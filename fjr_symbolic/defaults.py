"""The workbench's default numbers, named once.

Every module that needs a control period or a Newton cap takes it from here (or from the
gains file / robot file / command line that overrides it), never from a literal.
"""

from __future__ import annotations

from typing import Final

CONTROL_PERIOD: Final[float] = 1e-3
"""Control period dt [s]: the paper's 1 kHz loop (section 6)."""

NEWTON_TOL: Final[float] = 1e-3
"""Stopping rule of the Newton iteration (11) for q_bar: step norm below this [rad]."""

NEWTON_MAX_ITER: Final[int] = 5
"""Default iteration limit of Newton (11) in a gains file (``newton_max_iter``) [-]."""

NEWTON_CAP: Final[int] = 8
"""Iterations unrolled in :func:`fjr_symbolic.laws.build_law_function` and the largest loop count of the
generated C (``FJR_NEWTON_CAP``) when the gains file asks for fewer [-]."""

SIM_NEWTON_CAP: Final[int] = 3
"""Newton iterations unrolled per tick by the simulator: warm-started from the previous tick's q_bar the
stopping rule ends after 1-2, and a test shows 3 gives the same run as 5 [-]."""

SCHEDULER_TIMEOUT: Final[float] = 10.0
"""Seconds to reach a Dask scheduler (``--scheduler tcp://...``) and to see its first worker before
giving up (``--timeout``) [s]."""

DTHETA_MAX: Final[float] = 10.0
"""Largest motor speed |theta'|_max the Newton-cap obligation (and the generated C's check of its
premise) must cover [rad/s]."""


def default_setpoint(n: int) -> tuple[float, ...]:
    """The paper's set point q_d = (0.6, 0.5) rad, continued by steps of -0.1 rad for n > 2 joints [rad]."""
    return tuple(round(0.6 - 0.1 * i, 10) for i in range(n))
