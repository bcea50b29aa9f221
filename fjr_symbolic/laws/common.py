"""What every control law shares: its input signals, its output, sat and the proxy (25).

A law is an expression builder ``law(model, signals, scheme) -> LawOutput``; it reads
``q_bar`` from the signals (already solved), so that proofs can pass a free symbol and
the controller the Newton iterate.  :func:`fjr_symbolic.laws.build_law_function` wraps a
law, Newton (11) included, as one named ``casadi.Function``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum

import casadi as ca

from fjr_symbolic.energy import J_qbar
from fjr_symbolic.gains import LawName
from fjr_symbolic.model import FJRModel


class ProxyScheme(str, Enum):
    """Discretisation of the proxy relation (24) over one control period."""

    EXPLICIT = "explicit"
    """(25) at the current e_p, then ``e_p <- e_p + dt e_p'`` (the paper's, the default)."""
    IMPLICIT = "implicit"
    """Backward Euler of (24), resolved exactly by sat as Kikuuwe does for PSMC."""


@dataclass(frozen=True, eq=False)
class LawSignals:
    """Symbols (or expressions) a law reads; vectors are length-n SX columns."""

    q: ca.SX
    """Measured link positions [rad]."""
    theta: ca.SX
    """Measured motor positions [rad]."""
    dq: ca.SX
    """Measured link velocities [rad/s]."""
    dtheta: ca.SX
    """Measured motor velocities [rad/s]."""
    z: ca.SX
    """The law's own state: e_p for the proxy laws [rad], the integral of q_d - q for PID [rad s]."""
    qbar: ca.SX
    """Static link position q_bar(theta), solving (9) [rad]."""
    qd: ca.SX
    """Constant set point q_d [rad]."""
    dt: ca.SX
    """Control period [s] (used by the implicit proxy scheme)."""
    gains: Mapping[str, ca.SX]
    """Gain name -> value (diagonals as length-n columns, scalars as 1x1)."""


@dataclass(frozen=True, eq=False)
class LawOutput:
    """What a law computes at one tick."""

    tau: ca.SX
    """Motor torque tau_m before saturation [Nm]."""
    z_dot: ca.SX
    """Rate of the law state; the update is ``z <- z + dt z_dot``."""
    terms: Mapping[str, ca.SX]
    """Named intermediate terms (e.g. ``psi``, ``sat``, ``H``, ``u``) for checks and plots."""


LawExpr = Callable[[FJRModel, LawSignals, ProxyScheme], LawOutput]


@dataclass(frozen=True)
class LawSpec:
    """A control law: its name, equation number, expression builder and needs."""

    name: LawName
    """The law."""
    equation: str
    """The paper's equation number, e.g. ``"(29)"``."""
    expr: LawExpr
    """Expression builder."""
    uses_qbar: bool
    """Whether the law needs q_bar (then the Function runs Newton (11))."""


def sat(z: ca.SX) -> ca.SX:
    """Elementwise ``sat(z) = z / max(1, |z|)``, eq. (17)."""
    return ca.fmin(1, ca.fmax(-1, z))


def psi(model: FJRModel, s: LawSignals) -> ca.SX:
    """``psi = q_d - q_bar - e_p - S J_qbar theta'``, eqs. (19)-(21) with (13) [rad]."""
    return s.qd - s.qbar - s.z - s.gains["S"] * ca.mtimes(J_qbar(model, s.qbar), s.dtheta)


def proxy(model: FJRModel, s: LawSignals, scheme: ProxyScheme) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Proxy dynamics: the sat term, ``e_p'`` and ``psi``.

    Explicit, eq. (25)::

        y = sat[Gamma^{-1}(Kd S^{-1} psi + Kp e_p)],   e_p' = Kd^{-1}(Gamma y - Kp e_p)

    Implicit (backward Euler of (24) with ``e_p+ = e_p + dt v``, both ``Kp e_p`` and the
    ``-e_p`` inside psi (19)-(21) taken at ``e_p+``, so ``psi+ = psi - dt v``): (24) becomes
    ``y = sgn(z - y)`` with ``z = Gamma^{-1}((Kp dt + Kd)(S + dt)^{-1} psi + Kp e_p)``, so by
    (26) ``y = sat(z)`` and ``v = (Gamma y - Kp e_p) / (Kp dt + Kd)``; ``dt = 0`` gives (25).

    Returns
    -------
    y, ep_dot, psi : SX
        ``y`` is the element of ``sgn(sigma)`` in (27); ``Gamma y`` is the proxy torque.
    """
    Kp, Kd, S, Gamma = (s.gains[k] for k in ("Kp", "Kd", "S", "Gamma"))
    p = psi(model, s)
    if scheme is ProxyScheme.EXPLICIT:
        damping, horizon = Kd, S
    else:
        damping, horizon = Kp * s.dt + Kd, S + s.dt
    y = sat((damping / horizon * p + Kp * s.z) / Gamma)
    return y, (Gamma * y - Kp * s.z) / damping, p
