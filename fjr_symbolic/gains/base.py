"""The base of every law's gains: the built-in law names, gain sizes and the common validation."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from enum import Enum
from typing import Any, ClassVar

import numpy as np

from fjr_symbolic.errors import FJRInputError

_API = "<api>"


class LawName(str, Enum):
    """The built-in control laws: the paper's four, then the five practitioners use."""

    PBC_LSE = "pbc_lse"
    """Proxy-based sliding mode control with link-side energy feedback, eq. (29)."""
    PBC = "pbc"
    """Proxy-based sliding mode control, eq. (28)."""
    EGC = "egc"
    """PD with exact gravity cancellation, eq. (52)."""
    PID = "pid"
    """PID on link position with gravity feed-forward, eq. (53)."""
    PD_CGC = "pd_cgc"
    """Tomei (1991): PD with constant gravity compensation g(q_d)."""
    PD_OGC = "pd_ogc"
    """De Luca, Siciliano, Zollo (2005): PD with on-line gravity compensation g(theta - K^-1 g(q_d))."""
    PD_QBAR = "pd_qbar"
    """Ott, Albu-Schaffer, Kugi, Stramigioli, Hirzinger (2004): PD with gravity at the static link position."""
    TORQUE_FB = "torque_fb"
    """Albu-Schaffer, Ott, Hirzinger (2007): motor-inertia shaping by joint-torque feedback around pd_qbar."""
    LQR = "lqr"
    """Discrete-time LQR on the plant linearised at (q_d, theta_d), exact zero-order hold."""


PAPER_LAWS = (LawName.EGC, LawName.PID, LawName.PBC, LawName.PBC_LSE)
"""The paper's four laws, in the order of its tables (the default of ``fjr compare``)."""


class Size(str, Enum):
    """How many entries a gain has on an n-joint robot."""

    JOINT = "joint"
    """One per joint: n."""
    STATE = "state"
    """One per state of the plant (q, theta, dq, dtheta): 4 n."""
    SCALAR = "scalar"
    """One."""
    FEEDBACK = "feedback"
    """An n x 4 n matrix (a state feedback such as LQR's L; a law parameter, never a gains-file entry)."""

    def shape(self, n: int) -> tuple[int, int]:
        """(rows, columns) of the value for ``n`` joints (column vectors for the vectors)."""
        return {Size.JOINT: (n, 1), Size.STATE: (4 * n, 1), Size.SCALAR: (1, 1), Size.FEEDBACK: (n, 4 * n)}[self]

    def length(self, n: int) -> int:
        """The number of entries for ``n`` joints."""
        rows, cols = self.shape(n)
        return rows * cols


@dataclass(frozen=True)
class _LawGains:
    """Gains of one law (the base class): common validation; subclasses list their gains by size."""

    VECTOR: ClassVar[tuple[str, ...]] = ()
    """Per-joint gains (n entries)."""
    STATE: ClassVar[tuple[str, ...]] = ()
    """Per-state gains (4 n entries: q, theta, dq, dtheta)."""
    SCALAR: ClassVar[tuple[str, ...]] = ()
    """Scalar gains (``newton_tol`` included when the law solves (11))."""
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ()
    """Gains allowed to be 0 (finite and >= 0)."""
    SIGNED: ClassVar[tuple[str, ...]] = ()
    """Gains of any sign (finite)."""
    LAW: ClassVar[str]
    """The law's name (its gains-file table)."""

    def __post_init__(self) -> None:
        src = getattr(self, "source", _API)
        law = self.law
        lengths = set()
        for name in (*self.VECTOR, *self.STATE):
            value = getattr(self, name)
            if not isinstance(value, tuple) or len(value) == 0:
                raise FJRInputError(src, f"{law}.{name}", "must be a non-empty list of numbers")
            for x in value:
                self._check_value(src, name, x)
            lengths.add(len(value) if name in self.VECTOR else len(value) / 4)
        if len(lengths) > 1:
            raise FJRInputError(src, law, "per-joint gains have different lengths (per-state gains have 4 entries "
                                f"per joint): { {k: len(getattr(self, k)) for k in (*self.VECTOR, *self.STATE)} }")
        for name in self.SCALAR:
            self._check_value(src, name, getattr(self, name))
        if hasattr(self, "newton_max_iter"):
            it = self.newton_max_iter
            if isinstance(it, bool) or not isinstance(it, int) or not 1 <= it <= 50:
                raise FJRInputError(src, f"{law}.newton_max_iter", f"must be an integer in [1, 50], got {it!r}")

    def _check_value(self, src: str, name: str, x: object) -> None:
        where = f"{self.law}.{name}"
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise FJRInputError(src, where, f"must be a number, got {x!r}")
        if not math.isfinite(x):
            raise FJRInputError(src, where, f"must be finite, got {x!r}")
        if name in self.SIGNED:
            return
        if name in self.NONNEGATIVE:
            if x < 0:
                raise FJRInputError(src, where, f"must be finite and >= 0, got {x!r}")
        elif x <= 0:
            raise FJRInputError(src, where, f"must be finite and > 0, got {x!r}")

    @property
    def law(self) -> str:
        """The law's name (the gains-file table of these gains)."""
        return str(getattr(self.LAW, "value", self.LAW))

    @classmethod
    def sizes(cls) -> dict[str, Size]:
        """The law's gains (Function inputs; ``newton_tol`` left out) and their sizes, in
        :func:`law_gain_names` order: per-joint, per-state, then scalars."""
        out = {k: Size.JOINT for k in cls.VECTOR}
        out.update({k: Size.STATE for k in cls.STATE})
        out.update({k: Size.SCALAR for k in cls.SCALAR if k != "newton_tol"})
        return out

    @property
    def n(self) -> int:
        """Number of joints these gains are for."""
        if self.VECTOR:
            return len(getattr(self, self.VECTOR[0]))
        return len(getattr(self, self.STATE[0])) // 4

    def check_joints(self, n: int) -> None:
        """Raise :class:`FJRInputError` unless the per-joint gains have ``n`` entries."""
        if self.n != n:
            src = getattr(self, "source", _API)
            first = (*self.VECTOR, *self.STATE)[0]
            raise FJRInputError(src, f"{self.law}.{first}",
                                f"has {len(getattr(self, first))} entries but the robot has {n} joints")

    def arrays(self) -> dict[str, np.ndarray]:
        """Gains as Function inputs: name -> float array (scalars as shape (1,))."""
        out = {k: np.asarray(getattr(self, k), dtype=float) for k in (*self.VECTOR, *self.STATE)}
        out.update({k: np.atleast_1d(float(getattr(self, k))) for k in self.SCALAR})
        return out

    def with_values(self, **values: Any) -> _LawGains:
        """The same gains with some values replaced (validated again)."""
        return replace(self, **values)

    def to_toml(self) -> str:
        """The gains as a TOML table, in the gains-file format."""
        lines = [f"[{self.law}]"]
        for f in fields(self):
            if f.name == "source":
                continue
            v = getattr(self, f.name)
            lines.append(f"{f.name} = " + (f"[{', '.join(_num(x) for x in v)}]" if isinstance(v, tuple) else _num(v)))
        return "\n".join(lines) + "\n"


def _num(x: float | int) -> str:
    return repr(int(x)) if isinstance(x, int) else repr(float(x))


