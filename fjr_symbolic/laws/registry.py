"""The laws a command knows: the built-in ones and the user's law files, in one immutable registry.

Every branch reads a law through its :class:`~fjr_symbolic.laws.LawSpec`; a name is turned
into a spec by :func:`fjr_symbolic.laws.law_spec` (built-in laws) or by a
:class:`LawRegistry` (built-in laws and the user's).  The registry is a value, made per command
by :func:`law_registry` from the ``--law-file`` options and the robot's model, and passed on
(no module-level state): the gains file reads its user tables from
:meth:`LawRegistry.gain_classes`, ``--law``/``--laws`` resolve through :meth:`LawRegistry.get`
and :meth:`LawRegistry.select`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import PAPER_LAWS, LawGains, LawName
from fjr_symbolic.laws.common import LawSpec
from fjr_symbolic.laws.user import load_law_file
from fjr_symbolic.model import FJRModel


@dataclass(frozen=True)
class LawRegistry:
    """Laws by name: the built-in ones first, then the user's (validated when built)."""

    laws: Mapping[str, LawSpec]
    """Name -> spec (read-only)."""
    source: str = field(default="<api>", compare=False)
    """Where the names come from, for error messages (e.g. ``"<command line>"``)."""

    def __post_init__(self) -> None:
        for name, spec in self.laws.items():
            if name != spec.name:
                raise ValueError(f"registry key {name!r} names the law {spec.name!r}")
        object.__setattr__(self, "laws", MappingProxyType(dict(self.laws)))

    def __iter__(self) -> Iterator[LawSpec]:
        return iter(self.laws.values())

    def __contains__(self, name: object) -> bool:
        return str(getattr(name, "value", name)) in self.laws

    @property
    def names(self) -> tuple[str, ...]:
        """Every law's name, built-in ones first."""
        return tuple(self.laws)

    @property
    def user(self) -> tuple[LawSpec, ...]:
        """The user's laws (from law files), in the order given."""
        return tuple(s for s in self.laws.values() if s.file is not None)

    def get(self, name: str | LawName | LawSpec, field_name: str = "--law") -> LawSpec:
        """The spec of ``name`` (a spec is returned as it is)."""
        if isinstance(name, LawSpec):
            return name
        key = str(getattr(name, "value", name))
        if key not in self.laws:
            raise FJRInputError(self.source, field_name, f"unknown law {key!r} (known: {', '.join(self.laws)}; "
                                                         "a law of your own: --law-file FILE.py)")
        return self.laws[key]

    def select(self, text: str | None, field_name: str = "--laws") -> tuple[LawSpec, ...]:
        """``all`` (every law), ``paper`` or ``None`` (the paper's four), or ``L1,L2,...`` (each once, in order)."""
        if text is None or text == "paper":
            return tuple(self.laws[k.value] for k in PAPER_LAWS)
        if text == "all":
            return tuple(self.laws.values())
        names = [t.strip() for t in text.split(",")]
        if not all(names):
            raise FJRInputError(self.source, field_name,
                                f"must be all, paper or comma-separated law names, got {text!r}")
        if len(set(names)) != len(names):
            raise FJRInputError(self.source, field_name, f"names a law twice: {text!r}")
        return tuple(self.get(k, field_name) for k in names)

    def gain_classes(self) -> dict[str, type[LawGains]]:
        """The gains-file tables of the user laws and their classes (for :func:`fjr_symbolic.gains.load_gains`)."""
        return {s.name: s.gains_class for s in self.user if s.gains_class is not None}


def law_registry(builtin: Mapping[str, LawSpec], files: Sequence[str | Path] = (), model: FJRModel | None = None,
                 source: str = "<command line>") -> LawRegistry:
    """The built-in laws plus one law per law file, checked on ``model`` (required with files).

    Raises
    ------
    FJRInputError
        For a bad law file (:func:`~fjr_symbolic.laws.load_law_file`) or two files of one name.
    """
    laws: dict[str, LawSpec] = {str(getattr(k, "value", k)): v for k, v in builtin.items()}
    if files and model is None:
        raise ValueError("law files are checked on the robot's model: pass model=")
    for path in files:
        assert model is not None
        spec = load_law_file(path, model)
        if spec.name in laws:
            raise FJRInputError(str(path), "--law-file", f"a law named {spec.name!r} is already loaded")
        laws[spec.name] = spec
    return LawRegistry(laws, source)
