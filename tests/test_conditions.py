"""The conditions' arithmetic (fjr_symbolic/conditions.py) against values worked by hand: the Newton-cap
certificate and the precision criterion.

With the constants ``c = a L / 2`` (Newton's quadratic rate) and ``kappa = a`` (bound of ||J_qbar||),
``guaranteed_speed = (min(e0_cap, e0_stop) - tol) / (kappa sqrt(n) dt)``, ``e0_cap =
(tol / c^(2^cap - 1))^(1 / 2^cap)``, ``e0_stop = (1 - sqrt(c tol)) / c``.  The cases below
use c = 1 or 10 (a = 2, L = 1 or 10), kappa = 2, tol = 1e-4 rad, dt = 1 ms, so that every root
is a power of ten: a certificate that lost its sqrt(n), its kappa or a power of c is off by a
factor of 2 or more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fjr_symbolic.conditions import NewtonConstants, guaranteed_speed, needed_cap, precision_criterion

TOL, DT = 1e-4, 1e-3


def constants(c: float) -> NewtonConstants:
    """kappa = a = 2 and Newton's rate c = a L / 2."""
    return NewtonConstants(a=2.0, L=c, certified=True)


@pytest.mark.parametrize(("c", "cap", "n", "speed"), [
    (1.0, 1, 4, 2.475),        # e0 = (1e-4)^(1/2) = 0.01: (0.01 - 1e-4) / (2 * 2 * 1e-3)
    (1.0, 1, 1, 4.95),         # the same with sqrt(1)
    (1.0, 2, 4, 24.975),       # e0 = (1e-4)^(1/4) = 0.1
    (1.0, 3, 4, 79.0319415),   # e0 = (1e-4)^(1/8) = 0.31622777
    (10.0, 2, 9, 2.9471324),   # e0 = (1e-4 / 10^3)^(1/4) = 10^(-7/4) = 0.017782794; (e0 - 1e-4) / (2 * 3 * 1e-3)
    (10.0, 3, 1, 21.0348252),  # e0 = (1e-4 / 10^7)^(1/8) = 10^(-11/8) = 0.04216965: the power 2^3 - 1 = 7 of c
    (1.0, 10, 1, 494.95),      # (1e-4)^(1/1024) = 0.99104 > e0_stop = 1 - sqrt(1e-4) = 0.99: the stopping rule binds
    (10.0, 10, 1, 48.3688612), # 10^(-1027/1024) = 0.09933 > e0_stop = (1 - sqrt(1e-3)) / 10 = 0.09683772
    (5000.0, 1, 1, 0.0),       # e0_stop = (1 - sqrt(0.5)) / 5000 = 5.86e-5 < tol: no speed is covered
])
def test_guaranteed_speed_by_hand(c: float, cap: int, n: int, speed: float) -> None:
    assert guaranteed_speed(constants(c), TOL, cap, DT, n) == pytest.approx(speed, rel=1e-7, abs=0)


def test_guaranteed_speed_at_the_edges() -> None:
    """c tol >= 1: no start is close enough (0); c = 0 (an affine map): any speed (inf)."""
    assert guaranteed_speed(constants(1e4), TOL, 3, DT, 2) == 0.0
    assert guaranteed_speed(constants(0.0), TOL, 3, DT, 2) == math.inf
    assert guaranteed_speed(constants(math.inf), TOL, 3, DT, 2) == 0.0


@pytest.mark.parametrize(("speed", "cap"), [(2.4, 1), (2.475, 1), (2.5, 2), (24.9, 2), (25.0, 3), (79.0, 3),
                                            (80.0, 4), (248.0, math.inf)])
def test_needed_cap_by_hand(speed: float, cap: float) -> None:
    """c = 1, kappa = 2, n = 4: caps 1, 2, 3 cover 2.475, 24.975, 79.03 rad/s (above); no cap covers
    (0.99 - 1e-4) / (2 * 2 * 1e-3) = 247.475 rad/s, the stopping rule's limit."""
    assert needed_cap(constants(1.0), TOL, speed * (1 - 1e-12), DT, 4) == cap


def test_the_smallest_cap_is_one_step() -> None:
    """A cap counts Newton steps: even at rest (speed 0) the firmware takes one."""
    assert needed_cap(constants(1.0), TOL, 0.0, DT, 4) == 1


def test_the_precision_criterion_is_one_link_count(robot2) -> None:
    """The built-in arm's 65536 link counts per revolution: one count is 2 pi / 65536 = 9.587e-5 rad;
    a deviation of 0.99 count passes, one count on any joint fails, a NaN fails (a criterion ten times
    too lax passed every verify test: their deviations are far below one count or far above ten)."""
    crit = precision_criterion(robot2)
    count = 2 * math.pi / 65536
    assert crit.n_counts == 1
    np.testing.assert_allclose(crit.tolerance, [count, count], rtol=1e-12, atol=0)
    assert crit.accepts([0.99 * count, 0.99 * count])
    assert not crit.accepts([0.0, 1.0 * count])
    assert not crit.accepts([1.5 * count, 0.0])
    assert not crit.accepts([math.nan, 0.0])
