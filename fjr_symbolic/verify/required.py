"""Which obligations each law's proof requires, and which do not apply to it: one table, per law.

A law's entry lists, in the order of its argument, the checks ``verify`` runs for it and the
obligations of another law's argument that do not apply to it, each with the reason
(:class:`NotApplicable`: shown as ``n/a`` in the table and the JSON, never run, never counted).
Whether a run check is required or a reported assumption (A3 (44), the actuator bound) is the
check's own ``required`` flag.

* PBC-LSE (29): the whole chain of section 5, (4)-(51), the actuator bound, and the
  discrete-time obligations.
* PBC (28): the same plant, law and rest obligations, with its own Lyapunov function V_PBC
  (``*_pbc``: (35), (36)-(40), (42) with H for 1/2 K_H H^2) in place of PBC-LSE's K_H chain; the
  K_H rows -- (33) (PBC has no u), (35), (36)-(40) and (42) with the V of (35) -- do not apply.

* Every other law (EGC, PID, the practitioners' five, a user's law file): the plant's
  obligations (the q_bar ones (9)-(14) only for a law that reads q_bar), its source's stability
  condition (:data:`~fjr_symbolic.verify.practitioners.CONDITIONS`) and the obligations any
  controller of (1) gets (:func:`~fjr_symbolic.verify.general.general_obligations`), built by
  :func:`law_obligations` from the law's spec.

A new law with a proof of its own adds one :class:`LawObligations` to :data:`LAW_OBLIGATIONS`
(and its name to :data:`~fjr_symbolic.verify.context.VERIFIED_LAWS`): the checks that apply to
it, in order, and the rows of the other laws' arguments it does not need, with the reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import LawLike, law_spec
from fjr_symbolic.verify.actuator import actuator_bound
from fjr_symbolic.verify.context import VERIFIED_LAWS, Check
from fjr_symbolic.verify.discrete import DISCRETE_PROXY_NEWTON
from fjr_symbolic.verify.general import general_obligations
from fjr_symbolic.verify.law_checks import (
    LAW_CHECKS,
    energy_rate_term_dissipative,
    lyapunov_nonincreasing,
    lyapunov_rate,
)
from fjr_symbolic.verify.model_checks import MODEL_CHECKS
from fjr_symbolic.verify.practitioners import CONDITIONS
from fjr_symbolic.verify.precision import single_precision
from fjr_symbolic.verify.proof_rest import PBC_V_CHECKS, REST_CHECKS, a3_assumption, lyapunov_positive
from fjr_symbolic.verify.report import Method, ObligationResult
from fjr_symbolic.verify.sampled import sampled_data_stable


@dataclass(frozen=True)
class NotApplicable:
    """An obligation of another law's argument that a law does not need (listed, not run)."""

    name: str
    """The obligation's name."""
    equation: str
    """Its equation."""
    statement: str
    """What it claims."""
    reason: str
    """Why it does not apply to this law."""

    def result(self) -> ObligationResult:
        """The ``n/a`` record of the report."""
        return ObligationResult(name=self.name, equation=self.equation, statement=self.statement,
                                method=Method.NOT_APPLICABLE, max_residual=float("nan"), passed=False, seconds=0.0,
                                detail=self.reason, required=False)


def not_applicable(check: Check, reason: str) -> NotApplicable:
    """The :class:`NotApplicable` row of ``check`` (its name, equation and statement) with ``reason``."""
    return NotApplicable(check.obligation, check.equation, check.statement, reason)


@dataclass(frozen=True)
class LawObligations:
    """A law's rows of the report, in order: the checks it runs and the rows that do not apply."""

    law: str
    """The law's name."""
    entries: tuple[Check | NotApplicable, ...]
    """Checks (run) and :class:`NotApplicable` rows, in the order of the argument."""

    def __post_init__(self) -> None:
        names = self.names
        if len(set(names)) != len(names):
            raise ValueError(f"{self.law}: an obligation is listed twice: {names}")

    @property
    def names(self) -> tuple[str, ...]:
        """Every row's name, in order."""
        return tuple(e.name if isinstance(e, NotApplicable) else e.obligation for e in self.entries)

    @property
    def checks(self) -> tuple[Check, ...]:
        """The checks that run, in order."""
        return tuple(e for e in self.entries if not isinstance(e, NotApplicable))

    @property
    def not_applicable(self) -> tuple[NotApplicable, ...]:
        """The rows that do not apply."""
        return tuple(e for e in self.entries if isinstance(e, NotApplicable))


DISCRETE_CHECKS = DISCRETE_PROXY_NEWTON + (sampled_data_stable, single_precision)
"""The obligations on the controller as the firmware runs it (``equation = "discrete"``)."""


def _rest_with_actuator() -> tuple[Check, ...]:
    """(35), (43), A3 (44), the actuator bound (Remark 2), (45)-(51)."""
    i = REST_CHECKS.index(a3_assumption) + 1
    return REST_CHECKS[:i] + (actuator_bound,) + REST_CHECKS[i:]


_KH = "PBC (28) has no K_H H terms; "
_PBC_NA = {
    energy_rate_term_dissipative: "PBC (28) has no energy-rate term u (32)",
    lyapunov_rate: _KH + "K_H H H' of the V of (35) is not cancelled by it, so PBC's own V_PBC carries the "
                         "argument (lyapunov_rate_pbc is required instead)",
    lyapunov_nonincreasing: _KH + "lyapunov_nonincreasing_pbc (V_PBC) is required instead",
    lyapunov_positive: _KH + "the V of (35) is PBC-LSE's; lyapunov_positive_pbc (V_PBC) is required instead",
}


def _pbc_entries() -> tuple[Check | NotApplicable, ...]:
    law = tuple(not_applicable(c, _PBC_NA[c]) if c in _PBC_NA else c for c in LAW_CHECKS)
    rest = tuple(not_applicable(c, _PBC_NA[c]) if c in _PBC_NA else c for c in _rest_with_actuator())
    return MODEL_CHECKS + law + PBC_V_CHECKS + rest + DISCRETE_CHECKS


LAW_OBLIGATIONS: Mapping[LawName, LawObligations] = MappingProxyType({
    LawName.PBC_LSE: LawObligations(LawName.PBC_LSE.value, MODEL_CHECKS + LAW_CHECKS + _rest_with_actuator()
                                    + DISCRETE_CHECKS),
    LawName.PBC: LawObligations(LawName.PBC.value, _pbc_entries()),
})
"""Law -> its rows (the laws of :data:`~fjr_symbolic.verify.context.VERIFIED_LAWS`)."""


QBAR_CHECKS = ("static_gradient", "newton_fixed_point", "implicit_derivative")
"""The plant obligations about q_bar (9)-(14), run only for a law that reads it."""


def law_obligations(law: LawLike = LawName.PBC_LSE) -> LawObligations:
    """The rows of ``law``: the table's for PBC-LSE and PBC, else built from the law's spec (module docstring).

    Raises
    ------
    FJRInputError
        For a law the registry does not know.
    """
    try:
        spec = law_spec(law)
    except FJRInputError as exc:
        raise FJRInputError("<api>", "law_name", exc.reason) from None
    if spec.file is None and spec.name in (x.value for x in VERIFIED_LAWS):
        return LAW_OBLIGATIONS[LawName(spec.name)]
    model = MODEL_CHECKS if spec.uses_qbar else tuple(c for c in MODEL_CHECKS if c.obligation not in QBAR_CHECKS)
    own = CONDITIONS.get(spec.name, ()) if spec.file is None else ()
    return LawObligations(spec.name, (*model, *own, *general_obligations(spec)))
