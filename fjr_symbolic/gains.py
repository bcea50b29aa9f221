"""Gains of the four control laws: frozen, validated dataclasses and the TOML file.

A gains file has one table per law, ``[pbc_lse]``, ``[pbc]``, ``[egc]``, ``[pid]``; a
table may be left out, and then that law cannot be run from the file.  Per-joint gains
are lists with one entry per joint; all gains must be finite and positive.  The paper's
gains (the paper's section 7, Tables 1-3) are the built-in default, :func:`paper_gains`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields, replace
from enum import Enum
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from fjr_symbolic.checks import read_toml, take
from fjr_symbolic.defaults import NEWTON_MAX_ITER, NEWTON_TOL
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write

_API = "<api>"


class LawName(str, Enum):
    """The four control laws of the paper."""

    PBC_LSE = "pbc_lse"
    """Proxy-based sliding mode control with link-side energy feedback, eq. (29)."""
    PBC = "pbc"
    """Proxy-based sliding mode control, eq. (28)."""
    EGC = "egc"
    """PD with exact gravity cancellation, eq. (52)."""
    PID = "pid"
    """PID on link position with gravity feed-forward, eq. (53)."""


@dataclass(frozen=True)
class _LawGains:
    """Gains of one law (the base class): common validation; subclasses list their per-joint and scalar gains."""

    VECTOR: ClassVar[tuple[str, ...]] = ()
    SCALAR: ClassVar[tuple[str, ...]] = ()
    LAW: ClassVar[LawName]

    def __post_init__(self) -> None:
        src = getattr(self, "source", _API)
        law = self.LAW.value
        lengths = set()
        for name in self.VECTOR:
            value = getattr(self, name)
            if not isinstance(value, tuple) or len(value) == 0:
                raise FJRInputError(src, f"{law}.{name}", "must be a non-empty list of numbers")
            for x in value:
                _check_positive(src, f"{law}.{name}", x)
            lengths.add(len(value))
        if len(lengths) > 1:
            raise FJRInputError(src, law, f"per-joint gains have different lengths: "
                                f"{ {n: len(getattr(self, n)) for n in self.VECTOR} }")
        for name in self.SCALAR:
            _check_positive(src, f"{law}.{name}", getattr(self, name))
        if hasattr(self, "newton_max_iter"):
            it = self.newton_max_iter
            if isinstance(it, bool) or not isinstance(it, int) or not 1 <= it <= 50:
                raise FJRInputError(src, f"{law}.newton_max_iter", f"must be an integer in [1, 50], got {it!r}")

    @property
    def n(self) -> int:
        """Number of joints these gains are for."""
        return len(getattr(self, self.VECTOR[0]))

    def check_joints(self, n: int) -> None:
        """Raise :class:`FJRInputError` unless the per-joint gains have ``n`` entries."""
        if self.n != n:
            src = getattr(self, "source", _API)
            raise FJRInputError(src, f"{self.LAW.value}.{self.VECTOR[0]}",
                                f"has {self.n} entries but the robot has {n} joints")

    def arrays(self) -> dict[str, np.ndarray]:
        """Gains as Function inputs: name -> float array (scalars as shape (1,))."""
        out = {k: np.asarray(getattr(self, k), dtype=float) for k in self.VECTOR}
        out.update({k: np.atleast_1d(float(getattr(self, k))) for k in self.SCALAR})
        return out

    def to_toml(self) -> str:
        """The gains as a TOML table, in the gains-file format."""
        lines = [f"[{self.LAW.value}]"]
        for f in fields(self):
            if f.name == "source":
                continue
            v = getattr(self, f.name)
            lines.append(f"{f.name} = " + (f"[{', '.join(_num(x) for x in v)}]" if isinstance(v, tuple) else _num(v)))
        return "\n".join(lines) + "\n"


def _num(x: float | int) -> str:
    return repr(int(x)) if isinstance(x, int) else repr(float(x))


def _check_positive(src: str, where: str, x: object) -> None:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise FJRInputError(src, where, f"must be a number, got {x!r}")
    if not math.isfinite(x) or x <= 0:
        raise FJRInputError(src, where, f"must be finite and > 0, got {x!r}")


@dataclass(frozen=True)
class PBCLSEGains(_LawGains):
    """Gains of PBC-LSE, eq. (29) with (25) and (32)."""

    VECTOR: ClassVar[tuple[str, ...]] = ("Kp", "Kd", "S", "Gamma", "Km", "rho")
    SCALAR: ClassVar[tuple[str, ...]] = ("KH", "newton_tol")
    LAW: ClassVar[LawName] = LawName.PBC_LSE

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
    LAW: ClassVar[LawName] = LawName.PBC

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
    LAW: ClassVar[LawName] = LawName.EGC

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
    LAW: ClassVar[LawName] = LawName.PID

    Kp: tuple[float, ...]
    """Motor position gain [Nm/rad]."""
    Ki: tuple[float, ...]
    """Integral gain on the link error [Nm/(rad s)]."""
    Kd: tuple[float, ...]
    """Motor velocity gain [Nm s/rad]."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""


LawGains = PBCLSEGains | PBCGains | EGCGains | PIDGains
"""The gains of any one law (the type of a GainSet entry, of GAIN_CLASSES values' instances)."""
GAIN_CLASSES: Mapping[LawName, type[LawGains]] = MappingProxyType(
    {c.LAW: c for c in (PBCLSEGains, PBCGains, EGCGains, PIDGains)})


def law_gain_names(law: LawName | str) -> tuple[str, ...]:
    """A law's gains as Function inputs: the per-joint ones, then the scalars.

    ``newton_tol`` is left out: it is an input of Newton (11), not of the law.
    """
    cls = GAIN_CLASSES[LawName(law)]
    return (*cls.VECTOR, *(k for k in cls.SCALAR if k != "newton_tol"))


@dataclass(frozen=True)
class GainSet:
    """Gains for any of the four laws (a law whose table is absent is ``None``)."""

    pbc_lse: PBCLSEGains | None = None
    """Gains of (29)."""
    pbc: PBCGains | None = None
    """Gains of (28)."""
    egc: EGCGains | None = None
    """Gains of (52)."""
    pid: PIDGains | None = None
    """Gains of (53)."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""

    def for_law(self, law: LawName | str, n: int | None = None) -> LawGains:
        """The gains of one law, checked against ``n`` joints when given."""
        law = LawName(law)
        gains = getattr(self, law.value)
        if gains is None:
            raise FJRInputError(self.source, law.value, f"no [{law.value}] table in the gains file")
        if n is not None:
            gains.check_joints(n)
        return gains

    def for_proxy_law(self, law: LawName | str, n: int | None = None) -> PBCLSEGains | PBCGains:
        """The gains of a proxy law (PBC-LSE or PBC: the laws with Newton (11) and C generation)."""
        gains = self.for_law(law, n)
        if not isinstance(gains, (PBCLSEGains, PBCGains)):
            raise FJRInputError(self.source, "law", f"{LawName(law).value} is not a proxy law (pbc_lse or pbc)")
        return gains

    def with_gains(self, *gains: LawGains) -> GainSet:
        """The same set with the tables of ``gains`` (one per law) replaced."""
        changes: dict[str, Any] = {g.LAW.value: g for g in gains}
        return replace(self, **changes)

    def to_toml(self) -> str:
        """The whole set in the gains-file format."""
        parts = [g.to_toml() for g in (self.pbc_lse, self.pbc, self.egc, self.pid) if g is not None]
        return "\n".join(parts)


def parse_gains(data: dict[str, Any], source: str = _API) -> GainSet:
    """Build a :class:`GainSet` from a parsed gains TOML document.

    Raises
    ------
    FJRInputError
        For unknown tables or keys, missing gains, wrong types or non-positive values.
    """
    unknown = sorted(set(data) - {law.value for law in LawName})
    if unknown:
        raise FJRInputError(source, unknown[0], f"unknown table (allowed: {', '.join(m.value for m in LawName)})")
    laws: dict[str, Any] = {}
    for law, cls in GAIN_CLASSES.items():
        if law.value not in data:
            continue
        allowed = [f.name for f in fields(cls) if f.name != "source"]
        required = [f.name for f in fields(cls) if f.default is MISSING]
        table = take(data[law.value], allowed, required, source, f"{law.value}.", word="gain")
        kwargs: dict[str, Any] = {}
        for key, value in table.items():
            if key in cls.VECTOR:
                if not isinstance(value, list):
                    raise FJRInputError(source, f"{law.value}.{key}",
                                        f"must be a list with one entry per joint, got {value!r}")
                kwargs[key] = tuple(value)
            else:
                kwargs[key] = value
        laws[law.value] = cls(**kwargs, source=source)
    return GainSet(**laws, source=source)


def load_gains(path: str | Path | None = None) -> GainSet:
    """Load a gains file; ``None`` gives the paper's gains (:func:`paper_gains`)."""
    if path is None:
        path = Path(str(resources.files("fjr_symbolic") / "data" / "gains" / "paper.toml"))
    path = Path(path)
    data = read_toml(path)
    return parse_gains(data, str(path))


def paper_gains(n: int = 2) -> GainSet:
    """The paper's gains (the paper's section 7, Tables 1-3) for ``n`` joints.

    The paper's arm has two joints.  For ``n != 2`` joint 1 keeps the paper's joint-1
    gains and every further joint takes the paper's joint-2 gains: a starting point to
    tune from, not a claim that they suit another arm.
    """
    base = load_gains(None)

    def extend(g: LawGains) -> LawGains:
        kw = {k: tuple((list(getattr(g, k)) + [getattr(g, k)[-1]] * n)[:n]) for k in g.VECTOR}
        return type(g)(**{**{f.name: getattr(g, f.name) for f in fields(g)}, **kw})

    return GainSet(source=base.source).with_gains(*(extend(base.for_law(law)) for law in LawName))


def save_gains(gains: GainSet, path: str | Path) -> None:
    """Write a gains file atomically (a temporary file renamed over the target)."""
    atomic_write(path, gains.to_toml(), "<gains file>")
