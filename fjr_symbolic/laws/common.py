"""What every control law shares: its input signals, its output, its description, sat and the proxy (25).

A law is an expression builder ``law(model, signals, scheme) -> LawOutput``; it reads
``q_bar`` from the signals (already solved), so that proofs can pass a free symbol and
the controller the Newton iterate.  A :class:`LawSpec` describes one law to every branch
(name, source, gains and their sizes, whether it solves (11), has a state of its own, or has
a design step from its gains to its parameters); :func:`fjr_symbolic.laws.build_law_function`
wraps a law, Newton (11) included, as one named ``casadi.Function``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum

import casadi as ca

from fjr_symbolic.energy import J_qbar
from fjr_symbolic.gains import LawGains, Size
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


class Design(str, Enum):
    """How a law's parameters (the inputs of its Function) follow from its gains."""

    NONE = "none"
    """They are the gains."""
    LQR = "lqr"
    """The state feedback L from the weights Q, R by the discrete algebraic Riccati equation on the
    plant linearised at (q_d, theta_d) (:func:`fjr_symbolic.linear.lqr_gain`)."""


@dataclass(frozen=True, repr=False)
class LawSpec:
    """A control law as every branch reads it: name, source, expression builder, gains and needs.

    The built-in laws' specs are :data:`fjr_symbolic.laws.LAWS`; a user's law file gives one
    through :func:`fjr_symbolic.laws.load_law_file`; :class:`fjr_symbolic.laws.LawRegistry`
    holds the laws a command knows.
    """

    name: str
    """The law's name: its gains-file table and its Function names (``fjr_<name>``)."""
    equation: str
    """The paper's equation number (e.g. ``"(29)"``) or the source's short citation."""
    expr: LawExpr
    """Expression builder."""
    uses_qbar: bool
    """Whether the law needs q_bar (then the Function runs Newton (11))."""
    gains_class: type[LawGains] | None = None
    """The class of the law's gains (its gains-file table)."""
    title: str = ""
    """One line naming the law, e.g. ``"Tomei (1991): PD with constant gravity compensation"``."""
    has_state: bool = False
    """Whether the law has a state z of its own (e_p of the proxy laws, PID's integral): z <- z + dt z_dot."""
    substeps: int = 8
    """Default RK4 substeps of the plant per 1 ms tick in the simulator [-]."""
    design: Design = Design.NONE
    """How the law's parameters follow from its gains."""
    parameters: tuple[tuple[str, Size], ...] = ()
    """The law Function's parameter inputs and their sizes when ``design`` is not ``NONE`` (else the gains)."""
    exact_state: bool = False
    """Whether the simulator feeds it the exact plant state by default (EGC (52) needs q'' and q''')."""
    file: str | None = None
    """The law file of a user law (``None`` for a built-in law)."""
    digest: str | None = None
    """SHA-256 of the law file's text (a user law): part of the compiled simulator's cache key."""

    def __repr__(self) -> str:
        return f"LawSpec({self.name!r}{', file=' + repr(self.file) if self.file else ''})"

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", str(getattr(self.name, "value", self.name)))
        if not self.name.isidentifier():
            raise ValueError(f"a law's name must be an identifier (it names C functions), got {self.name!r}")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"substeps of {self.name} must be an integer >= 1, got {self.substeps!r}")
        if (self.design is Design.NONE) != (not self.parameters):
            raise ValueError(f"law {self.name}: parameters are declared exactly when the law has a design step")

    @property
    def gain_sizes(self) -> dict[str, Size]:
        """The gains (gains-file order, the Newton settings left out) and their sizes."""
        if self.gains_class is None:
            raise ValueError(f"law {self.name} has no gains class")
        return self.gains_class.sizes()

    @property
    def param_sizes(self) -> dict[str, Size]:
        """The law Function's parameters and their sizes: :attr:`parameters`, or the gains."""
        return dict(self.parameters) if self.design is not Design.NONE else self.gain_sizes

    @property
    def label(self) -> str:
        """The name and the equation or source, for tables."""
        return f"{self.name} {self.equation}"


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
