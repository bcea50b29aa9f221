"""The gains file: :class:`GainSet`, parsing, loading, the shipped gains, saving."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields, replace
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

from fjr_symbolic.checks import read_toml, take
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.gains.base import _API, LawName
from fjr_symbolic.gains.classes import (
    BUILTIN_GAIN_CLASSES,
    EGCGains,
    LawGains,
    LQRGains,
    PBCGains,
    PBCLSEGains,
    PDCGCGains,
    PDOGCGains,
    PDQbarGains,
    PIDGains,
    TorqueFBGains,
)


@dataclass(frozen=True)
class GainSet:
    """Gains for any of the laws (a built-in law whose table is absent is ``None``)."""

    pbc_lse: PBCLSEGains | None = None
    """Gains of (29)."""
    pbc: PBCGains | None = None
    """Gains of (28)."""
    egc: EGCGains | None = None
    """Gains of (52)."""
    pid: PIDGains | None = None
    """Gains of (53)."""
    pd_cgc: PDCGCGains | None = None
    """Gains of Tomei's PD."""
    pd_ogc: PDOGCGains | None = None
    """Gains of the PD with on-line gravity compensation."""
    pd_qbar: PDQbarGains | None = None
    """Gains of the PD with gravity at q_bar."""
    torque_fb: TorqueFBGains | None = None
    """Gains of the joint-torque feedback."""
    lqr: LQRGains | None = None
    """Weights of the LQR."""
    user: tuple[LawGains, ...] = ()
    """Gains of user laws (one per law file), in file order."""
    source: str = field(default=_API, compare=False)
    """Where the gains came from, for error messages."""

    def tables(self) -> dict[str, LawGains]:
        """Every law with gains in this set, by name (built-in ones first)."""
        out: dict[str, LawGains] = {c.LAW.value: g for c in BUILTIN_GAIN_CLASSES  # type: ignore[attr-defined]
                                    if (g := getattr(self, c.LAW.value)) is not None}  # type: ignore[attr-defined]
        out.update({g.law: g for g in self.user})
        return out

    def for_law(self, law: object, n: int | None = None) -> LawGains:
        """The gains of one law (a :class:`LawName`, a name, or a law's spec), checked against ``n`` joints
        when given."""
        name = _law_name(law)
        gains = self.tables().get(name)
        if gains is None:
            raise FJRInputError(self.source, name, f"no [{name}] table in the gains file")
        if n is not None:
            gains.check_joints(n)
        return gains

    def for_proxy_law(self, law: LawName | str, n: int | None = None) -> PBCLSEGains | PBCGains:
        """The gains of a proxy law (PBC-LSE or PBC: the laws with the proxy (25))."""
        gains = self.for_law(law, n)
        if not isinstance(gains, (PBCLSEGains, PBCGains)):
            raise FJRInputError(self.source, "law", f"{gains.law} is not a proxy law (pbc_lse or pbc)")
        return gains

    def with_gains(self, *gains: LawGains) -> GainSet:
        """The same set with the tables of ``gains`` (one per law) replaced or added."""
        builtin = {c.LAW.value for c in BUILTIN_GAIN_CLASSES}  # type: ignore[attr-defined]
        changes: dict[str, Any] = {g.law: g for g in gains if g.law in builtin}
        user = {g.law: g for g in self.user}
        user.update({g.law: g for g in gains if g.law not in builtin})
        return replace(self, **changes, user=tuple(user.values()))

    def to_toml(self) -> str:
        """The whole set in the gains-file format."""
        return "\n".join(g.to_toml() for g in self.tables().values())


def _law_name(law: object) -> str:
    """A law's name from a :class:`LawName`, a string, or anything with a ``name`` (a law's spec)."""
    if isinstance(law, Enum):
        return str(law.value)
    if isinstance(law, str):
        return law
    return str(getattr(law, "name", law))


def parse_gains(data: dict[str, Any], source: str = _API,
                user: Mapping[str, type[LawGains]] | None = None) -> GainSet:
    """Build a :class:`GainSet` from a parsed gains TOML document.

    Parameters
    ----------
    data : dict
        The parsed TOML.
    source : str
        The file, for error messages.
    user : mapping, optional
        Table name -> gains class of the user laws that may appear (from the law registry,
        :meth:`fjr_symbolic.laws.LawRegistry.gain_classes`).

    Raises
    ------
    FJRInputError
        For unknown tables or keys, missing gains, wrong types or out-of-range values.
    """
    classes: dict[str, type[LawGains]] = {c.LAW.value: c for c in BUILTIN_GAIN_CLASSES}  # type: ignore[attr-defined]
    classes.update(user or {})
    unknown = sorted(set(data) - set(classes))
    if unknown:
        raise FJRInputError(source, unknown[0], f"unknown table (allowed: {', '.join(classes)}; a user law's "
                                                "table needs its --law-file)")
    builtin: dict[str, Any] = {}
    users = []
    for law, cls in classes.items():
        if law not in data:
            continue
        allowed = [f.name for f in fields(cls) if f.name != "source"]
        required = [f.name for f in fields(cls) if f.default is MISSING]
        table = take(data[law], allowed, required, source, f"{law}.", word="gain")
        kwargs: dict[str, Any] = {}
        for key, value in table.items():
            if key in (*cls.VECTOR, *cls.STATE):
                if not isinstance(value, list):
                    what = "one entry per joint" if key in cls.VECTOR else "4 entries per joint (q, theta, dq, dtheta)"
                    raise FJRInputError(source, f"{law}.{key}", f"must be a list with {what}, got {value!r}")
                kwargs[key] = tuple(value)
            else:
                kwargs[key] = value
        gains = cls(**kwargs, source=source)  # type: ignore[call-arg]  # every gains class has a source
        if law in (user or {}):
            users.append(gains)
        else:
            builtin[law] = gains
    return GainSet(**builtin, user=tuple(users), source=source)


def load_gains(path: str | Path | None = None, user: Mapping[str, type[LawGains]] | None = None) -> GainSet:
    """Load a gains file; ``None`` gives the paper's gains (:func:`paper_gains`).

    ``user`` names the tables of user laws the file may hold (see :func:`parse_gains`).
    """
    if path is None:
        path = _data_file("paper.toml")
    path = Path(path)
    data = read_toml(path)
    return parse_gains(data, str(path), user)


def _data_file(name: str) -> Path:
    return Path(str(resources.files("fjr_symbolic") / "data" / "gains" / name))


def _extend(g: LawGains, n: int) -> LawGains:
    """Gains for n joints: joint 1 keeps its values, every further joint the last joint's."""
    kw = {k: tuple((list(getattr(g, k)) + [getattr(g, k)[-1]] * n)[:n]) for k in g.VECTOR}
    for k in g.STATE:  # per block of the state (q, theta, dq, dtheta)
        v, m = list(getattr(g, k)), g.n
        kw[k] = tuple(x for b in range(4) for x in (v[b * m:(b + 1) * m] + [v[(b + 1) * m - 1]] * n)[:n])
    return replace(g, **kw)


def paper_gains(n: int = 2) -> GainSet:
    """The paper's gains (the paper's section 7, Tables 1-3) for ``n`` joints.

    The paper's arm has two joints.  For ``n != 2`` joint 1 keeps the paper's joint-1
    gains and every further joint takes the paper's joint-2 gains: a starting point to
    tune from, not a claim that they suit another arm.
    """
    base = load_gains(None)
    return GainSet(source=base.source).with_gains(*(_extend(g, n) for g in base.tables().values()))


def default_gains(n: int = 2) -> GainSet:
    """The paper's gains plus untuned starting gains of the five practitioners' laws
    (``data/gains/practitioners.toml``: the PD gains are the paper's EGC gains, LQR's weights
    Bryson-style guesses), extended to ``n`` joints as :func:`paper_gains` does."""
    extra = load_gains(_data_file("practitioners.toml"))
    return paper_gains(n).with_gains(*(_extend(g, n) for g in extra.tables().values()))


def save_gains(gains: GainSet, path: str | Path) -> None:
    """Write a gains file atomically (a temporary file renamed over the target)."""
    atomic_write(path, gains.to_toml(), "<gains file>")
