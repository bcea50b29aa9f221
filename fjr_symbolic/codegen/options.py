"""What the C generator is asked to produce: one frozen, validated options object.

The options describe the *problem* (precision, law, worst-case Newton iterations, the
run-time defaults that are not gains); :mod:`fjr_symbolic.codegen.emit` turns them, with a
robot and its gains, into files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from fjr_symbolic.conditions import Precision
from fjr_symbolic.defaults import CONTROL_PERIOD, DTHETA_MAX, NEWTON_CAP
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.laws import LawLike, LawSpec, law_spec
from fjr_symbolic.robot import MAX_JOINTS

_API = "<api>"

CodegenLaw = Literal["pbc_lse", "pbc"]
"""The paper's two laws with the proxy (25) (every law generates C: :attr:`CodegenOptions.law` takes any)."""

MAX_NEWTON_CAP = 50
"""Largest generation-time Newton cap accepted (the gains file allows up to 50 iterations)."""


__all__ = ["MAX_NEWTON_CAP", "CodegenLaw", "CodegenOptions", "Precision", "VerdictStamp"]


@dataclass(frozen=True)
class VerdictStamp:
    """What the generated files say about ``fjr verify``'s verdict (the caller has it; codegen only prints it).

    Raises
    ------
    ValueError
        For an empty record, a line that would end a C comment, or an unverified stamp without failures.
    """

    lines: tuple[str, ...]
    """The verdict record, one line each (robot and gains SHA-256 in hex, law, dt, precision, result)."""
    verified: bool
    """Every required obligation holds."""
    failures: tuple[str, ...] = ()
    """One line per failed obligation (name, figure, fix): the UNVERIFIED banner."""

    def __post_init__(self) -> None:
        if not self.lines or not all(isinstance(x, str) for x in (*self.lines, *self.failures)):
            raise ValueError("a verdict stamp needs its record lines (text)")
        if any("*/" in x or "\n" in x for x in (*self.lines, *self.failures)):
            raise ValueError("a verdict stamp's lines must be single lines without '*/'")
        if not self.verified and not self.failures:
            raise ValueError("an unverified stamp names its failed obligations")


@dataclass(frozen=True)
class CodegenOptions:
    """Options of one ``fjr codegen`` run (validated when built).

    Raises
    ------
    FJRInputError
        If a field is out of range.
    """

    precision: Precision = Precision.DOUBLE
    """Floating-point type of ``fjr_real`` [-]."""
    law: LawLike = "pbc_lse"
    """Control law: any built-in law by name or any law's spec (a user law file's); kept as its
    :class:`~fjr_symbolic.laws.LawSpec` [-].  Laws that read q_bar (PBC-LSE (29), PBC (28),
    pd_qbar, torque_fb) run Newton (11) in C; the others are one straight-line kernel."""
    newton_cap: int | None = None
    """Generation-time worst case of Newton (11) iterations per call (``FJR_NEWTON_CAP``); the
    run-time ``newton_max_iter`` must lie in ``[1, newton_cap]``.  ``None``: follow the gains,
    ``max(NEWTON_CAP, newton_max_iter)`` (:meth:`cap_for`) [-]."""
    dt: float = CONTROL_PERIOD
    """Default control period baked into ``fjr_default_params`` [s] (the paper's 1 ms)."""
    qd: tuple[float, ...] | None = None
    """Default set point q_d baked into ``fjr_default_params`` [rad]; ``None`` = all zero."""
    dtheta_max: float = DTHETA_MAX
    """Largest motor speed the generated C's check of the Newton certificate's premise covers [rad/s]
    (``fjr verify --dtheta-max``)."""
    tolerance_policy: str = "refuse"
    """What to do with a gains file's ``newton_tol`` below what ``precision`` can reach for
    the robot (:func:`fjr_symbolic.codegen.tolerance.reachable_newton_tol`): ``"refuse"``
    (an :class:`~fjr_symbolic.errors.FJRInputError` naming the value) or ``"clamp"`` (use
    the reachable value, with a warning) [-]."""
    source: str = _API
    """Where the options came from, for error messages."""

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(self.precision, Precision):
            try:
                object.__setattr__(self, "precision", Precision(self.precision))
            except ValueError:
                raise FJRInputError(src, "precision", f"must be 'double' or 'single', got {self.precision!r}") from None
        try:
            object.__setattr__(self, "law", law_spec(self.law))
        except FJRInputError as exc:
            raise FJRInputError(src, "law", exc.reason) from None
        if self.tolerance_policy not in ("refuse", "clamp"):
            raise FJRInputError(src, "tolerance_policy", f"must be 'refuse' or 'clamp', got {self.tolerance_policy!r}")
        cap = self.newton_cap
        if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or not 1 <= cap <= MAX_NEWTON_CAP):
            raise FJRInputError(src, "newton_cap", f"must be an integer in [1, {MAX_NEWTON_CAP}], got {cap!r}")
        for name in ("dt", "dtheta_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise FJRInputError(src, name, f"must be a finite number > 0, got {v!r}")
        if self.qd is not None:
            if not isinstance(self.qd, tuple) or not self.qd:
                raise FJRInputError(src, "qd", "must be a non-empty tuple of numbers")
            for x in self.qd:
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    raise FJRInputError(src, "qd", f"entries must be finite numbers, got {x!r}")

    @property
    def spec(self) -> LawSpec:
        """The law's spec."""
        assert isinstance(self.law, LawSpec)
        return self.law

    def check_joints(self, n: int) -> None:
        """Raise :class:`FJRInputError` unless ``qd`` (if given) has ``n`` entries and 1 <= n <= MAX_JOINTS."""
        if not 1 <= n <= MAX_JOINTS:
            raise FJRInputError(self.source, "robot", f"fjr codegen supports 1 to {MAX_JOINTS} joints, the robot "
                                f"has {n}")
        if self.qd is not None and len(self.qd) != n:
            raise FJRInputError(self.source, "qd", f"has {len(self.qd)} entries but the robot has {n} joints")

    def cap_for(self, newton_max_iter: int) -> int:
        """``FJR_NEWTON_CAP`` for gains asking for ``newton_max_iter`` iterations: the explicit
        ``newton_cap``, else ``max(NEWTON_CAP, newton_max_iter)``.

        The cap bounds the worst-case tick time, so a default never lowers it below
        :data:`fjr_symbolic.defaults.NEWTON_CAP` (gains tuned with fewer iterations keep the
        headroom to raise ``newton_max_iter`` at run time) and never refuses a gains file (a
        file asking for more gets exactly what it asks).  An explicit cap is the embedded
        engineer's time budget: it is kept, and gains that need more are refused by
        :func:`fjr_symbolic.codegen.generator.build_info`.
        """
        return self.newton_cap if self.newton_cap is not None else max(NEWTON_CAP, int(newton_max_iter))
