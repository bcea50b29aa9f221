"""The gains classes of the built-in laws and of user laws (:func:`user_gains_class`)."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, make_dataclass
from types import MappingProxyType
from typing import Any, ClassVar

from fjr_symbolic.defaults import NEWTON_MAX_ITER, NEWTON_TOL
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains.base import _API, LawName, Size, _LawGains


@dataclass(frozen=True)
class PBCLSEGains(_LawGains):
    """Gains of PBC-LSE, eq. (29) with (25) and (32)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd", "S", "Gamma", "Km", "rho")
    SCALAR: ClassVar[tuple[str, ...]] = ("KH", "newton_tol")
    LAW: ClassVar[str] = LawName.PBC_LSE

    Kp: tuple[float, ...]
    """Proxy-link coupling stiffness, diagonal of Kp [Nm/rad]."""
    Kd: tuple[float, ...]
    """Proxy-link coupling damping, diagonal of Kd [Nm s/rad]."""
    S: tuple[float, ...]
    """Sliding-surface time constants, diagonal of S [s]."""
    Gamma: tuple[float, ...]
    """Sliding-mode torque bound, diagonal of Gamma [Nm]."""
    Km: tuple[float, ...]
    """Motor velocity damping, diagonal of Km [Nm s/rad]."""
    rho: tuple[float, ...]
    """Energy-rate gains rho_i of (32) [Nm s^3/rad^3]."""
    KH: float
    """Link-side energy feedback gain K_H of (29) [1/J]."""
    newton_tol: float = NEWTON_TOL
    """Newton (11) stops when the step norm is below this [rad]."""
    newton_max_iter: int = NEWTON_MAX_ITER
    """Largest number of Newton (11) iterations per control tick [-]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class PBCGains(_LawGains):
    """Gains of PBC, eq. (28) with (25)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd", "S", "Gamma", "Km")
    SCALAR: ClassVar[tuple[str, ...]] = ("newton_tol",)
    LAW: ClassVar[str] = LawName.PBC

    Kp: tuple[float, ...]
    """Proxy-link coupling stiffness [Nm/rad]."""
    Kd: tuple[float, ...]
    """Proxy-link coupling damping [Nm s/rad]."""
    S: tuple[float, ...]
    """Sliding-surface time constants [s]."""
    Gamma: tuple[float, ...]
    """Sliding-mode torque bound [Nm]."""
    Km: tuple[float, ...]
    """Motor velocity damping [Nm s/rad]."""
    newton_tol: float = NEWTON_TOL
    """Newton (11) stops when the step norm is below this [rad]."""
    newton_max_iter: int = NEWTON_MAX_ITER
    """Largest number of Newton (11) iterations per control tick [-]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class EGCGains(_LawGains):
    """Gains of PD with exact gravity cancellation, eq. (52)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd")
    LAW: ClassVar[str] = LawName.EGC

    Kp: tuple[float, ...]
    """Motor position gain [Nm/rad]."""
    Kd: tuple[float, ...]
    """Motor velocity gain [Nm s/rad]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class PIDGains(_LawGains):
    """Gains of the PID with gravity feed-forward, eq. (53)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Ki", "Kd")
    LAW: ClassVar[str] = LawName.PID

    Kp: tuple[float, ...]
    """Motor position gain [Nm/rad]."""
    Ki: tuple[float, ...]
    """Integral gain on the link error [Nm/(rad s)]."""
    Kd: tuple[float, ...]
    """Motor velocity gain [Nm s/rad]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class PDCGCGains(_LawGains):
    """Gains of Tomei's PD with constant gravity compensation (:mod:`fjr_symbolic.laws.pd_cgc`)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd")
    LAW: ClassVar[str] = LawName.PD_CGC

    Kp: tuple[float, ...]
    """Motor position gain, diagonal of Kp [Nm/rad]."""
    Kd: tuple[float, ...]
    """Motor velocity gain, diagonal of Kd [Nm s/rad]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class PDOGCGains(_LawGains):
    """Gains of the PD with on-line gravity compensation of De Luca et al. (:mod:`fjr_symbolic.laws.pd_ogc`)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd")
    LAW: ClassVar[str] = LawName.PD_OGC

    Kp: tuple[float, ...]
    """Motor position gain, diagonal of Kp [Nm/rad]."""
    Kd: tuple[float, ...]
    """Motor velocity gain, diagonal of Kd [Nm s/rad]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class PDQbarGains(_LawGains):
    """Gains of the PD with gravity compensation at the static link position (:mod:`fjr_symbolic.laws.pd_qbar`)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd")
    SCALAR: ClassVar[tuple[str, ...]] = ("newton_tol",)
    LAW: ClassVar[str] = LawName.PD_QBAR

    Kp: tuple[float, ...]
    """Motor position gain, diagonal of Kp [Nm/rad]."""
    Kd: tuple[float, ...]
    """Motor velocity gain, diagonal of Kd [Nm s/rad]."""
    newton_tol: float = NEWTON_TOL
    """Newton (11) stops when the step norm is below this [rad]."""
    newton_max_iter: int = NEWTON_MAX_ITER
    """Largest number of Newton (11) iterations per control tick [-]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class TorqueFBGains(_LawGains):
    """Gains of the motor-inertia shaping by joint-torque feedback (:mod:`fjr_symbolic.laws.torque_fb`)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd", "B", "D")
    SCALAR: ClassVar[tuple[str, ...]] = ("newton_tol",)
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("D",)
    LAW: ClassVar[str] = LawName.TORQUE_FB

    Kp: tuple[float, ...]
    """Motor position gain of the inner pd_qbar torque u, diagonal of Kp [Nm/rad]."""
    Kd: tuple[float, ...]
    """Motor velocity gain of u, diagonal of Kd [Nm s/rad]."""
    B: tuple[float, ...]
    """Desired (shaped) motor inertia, diagonal of B [kg m^2]."""
    D: tuple[float, ...]
    """Joint-torque damping, diagonal of D (0 allowed) [Nm s/rad]."""
    newton_tol: float = NEWTON_TOL
    """Newton (11) stops when the step norm is below this [rad]."""
    newton_max_iter: int = NEWTON_MAX_ITER
    """Largest number of Newton (11) iterations per control tick [-]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


@dataclass(frozen=True)
class LQRGains(_LawGains):
    """Weights of the discrete-time LQR (:mod:`fjr_symbolic.laws.lqr`); the feedback L is designed from them."""

    VECTOR: ClassVar[tuple[str, ...]] = ("R",)
    STATE: ClassVar[tuple[str, ...]] = ("Q",)
    LAW: ClassVar[str] = LawName.LQR

    Q: tuple[float, ...]
    """State weights, diagonal of Q, 4 n entries for q, theta, dq, dtheta [Nm^2/rad^2 ... : 1/unit^2 of the state]."""
    R: tuple[float, ...]
    """Torque weights, diagonal of R, one per joint [1/Nm^2]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""

    @classmethod
    def sizes(cls) -> dict[str, Size]:
        """``Q`` (4 n) then ``R`` (n): the order of the LQR's gains vector."""
        return {"Q": Size.STATE, "R": Size.JOINT}


BUILTIN_GAIN_CLASSES = (PBCLSEGains, PBCGains, EGCGains, PIDGains, PDCGCGains, PDOGCGains, PDQbarGains,
                        TorqueFBGains, LQRGains)
LawGains = _LawGains
"""The gains of any one law (a built-in class above, or a user law's from :func:`user_gains_class`)."""
GAIN_CLASSES: Mapping[LawName, type[LawGains]] = MappingProxyType(
    {LawName(c.LAW): c for c in BUILTIN_GAIN_CLASSES})
"""The built-in laws' gain classes by law name (read-only)."""


@functools.lru_cache(maxsize=64)
def user_gains_class(law: str, names: tuple[str, ...], newton: bool) -> type[LawGains]:
    """The gains class of a user law: one per-joint field per name of its law file's ``GAINS``
    (signed: any finite value), plus ``newton_tol`` and ``newton_max_iter`` when it reads q_bar.

    One class per ``(law, names, newton)`` in a process, so that gains of the same law compare equal.
    """
    if not law.isidentifier():
        raise FJRInputError(_API, "law", f"a user law's name must be a Python identifier, got {law!r}")
    for k in names:
        if not k.isidentifier() or k in ("source", "newton_tol", "newton_max_iter"):
            raise FJRInputError(_API, f"{law}.GAINS", f"{k!r} is not a usable gain name")
    specs: list[Any] = [(k, tuple[float, ...]) for k in names]
    if newton:
        specs += [("newton_tol", float, field(default=NEWTON_TOL)),
                  ("newton_max_iter", int, field(default=NEWTON_MAX_ITER))]
    specs.append(("source", str, field(default=_API, compare=False)))
    cls = make_dataclass(f"UserGains_{law}", specs, bases=(_LawGains,), frozen=True, namespace={
        "VECTOR": names, "SIGNED": names, "SCALAR": ("newton_tol",) if newton else (), "LAW": law,
        "__reduce__": _reduce_user_gains,
        "__doc__": f"Gains of the user law {law!r}: per-joint vectors {', '.join(names)} (any finite value)."})
    return cls


def _reduce_user_gains(self: LawGains) -> tuple:
    """Pickle a user law's gains by value (its class is made at run time, e.g. in a worker process)."""
    values = {f.name: getattr(self, f.name) for f in fields(self)}
    return (_rebuild_user_gains, (self.law, type(self).VECTOR, bool(type(self).SCALAR), values))


def _rebuild_user_gains(law: str, names: tuple[str, ...], newton: bool, values: dict[str, Any]) -> LawGains:
    return user_gains_class(law, names, newton)(**values)


def law_gain_names(law: LawName | str | type[LawGains]) -> tuple[str, ...]:
    """A built-in law's gains as Function inputs: the per-joint ones, per-state ones, then the scalars.

    ``newton_tol`` is left out: it is an input of Newton (11), not of the law.
    """
    cls = law if isinstance(law, type) else GAIN_CLASSES[LawName(law)]
    return tuple(cls.sizes())


