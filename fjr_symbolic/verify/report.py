"""Results of the proof obligations: one record per obligation and the whole report.

The JSON form (a contract, docs/guide/verify.md)::

    {"robot": ..., "obligations": [{"name": ..., "equation": "(34)", "method": ...,
      "max_residual": ..., "passed": true, "seconds": ...}], "passed": true}
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from enum import Enum


class Method(str, Enum):
    """How an obligation was established."""

    EXACT = "exact"
    """The residual simplified to 0 symbolically (SymPy), physical parameters as symbols."""
    NUMERIC = "numeric"
    """The residual was evaluated at seeded random and boundary points, within a tolerance."""
    PROOF = "proof"
    """An argument (certificate, case analysis, or a chain of passed obligations) was checked."""


@dataclass(frozen=True)
class ObligationResult:
    """The outcome of one proof obligation."""

    name: str
    """Short identifier, e.g. ``"energy_rate"``."""
    equation: str
    """The paper's equation or property, e.g. ``"(34)"`` or ``"P2"``."""
    statement: str
    """What is claimed, in words."""
    method: Method
    """How it was established."""
    max_residual: float
    """Largest residual (or violation of an inequality) over the checked points [units of the claim]."""
    passed: bool
    """Whether it holds."""
    seconds: float
    """Wall time of the check [s]."""
    detail: str = ""
    """How it was checked (samples, tolerance, premises) and, on failure, why."""
    required: bool = True
    """False for a reported assumption no other step needs (A3 (44)): when it does not hold it is a
    finding, listed in the report and the JSON ``findings``, and does not fail the verification."""
    by_construction: bool = False
    """True when the library builds the claimed identity into the model (e.g. J_c = diag(K) for the
    linear spring) and no independent form exists to compare with: it is evaluated and shown, but
    not counted as a check (a check that cannot fail is no evidence)."""

    def __post_init__(self) -> None:
        if not isinstance(self.method, Method):
            raise ValueError(f"method must be a Method, got {self.method!r}")
        if self.seconds < 0:
            raise ValueError("seconds must be >= 0")

    def to_dict(self) -> dict:
        """The JSON record of one obligation (name, equation, method, max_residual, passed, seconds)."""
        res = float(self.max_residual)
        return {"name": self.name, "equation": self.equation, "method": self.method.value,
                "max_residual": res if math.isfinite(res) else None, "passed": bool(self.passed),
                "seconds": round(float(self.seconds), 4)}


@dataclass(frozen=True)
class VerificationReport:
    """All obligations for one robot and one set of gains."""

    robot: str
    """Robot name."""
    obligations: tuple[ObligationResult, ...]
    """In the order of the paper's argument."""
    samples: int = 0
    """Random points per numeric check [-]."""
    seed: int = 0
    """Seed of the random points [-]."""
    source: str = field(default="<api>", compare=False)
    """Robot file or ``"<api>"``."""
    law: str = "pbc_lse"
    """The law verified."""
    not_checked: tuple[str, ...] = ()
    """What verify cannot check for this law (e.g. global stability of a user law), one phrase each."""

    @property
    def passed(self) -> bool:
        """True iff every required obligation passed."""
        return all(o.passed for o in self.obligations if o.required)

    @property
    def failed(self) -> tuple[ObligationResult, ...]:
        """The required obligations that failed."""
        return tuple(o for o in self.obligations if o.required and not o.passed)

    @property
    def findings(self) -> tuple[ObligationResult, ...]:
        """The reported assumptions (``required=False``) that do not hold."""
        return tuple(o for o in self.obligations if not o.required and not o.passed)

    def __getitem__(self, name: str) -> ObligationResult:
        for o in self.obligations:
            if o.name == name or o.equation == name:
                return o
        raise KeyError(name)

    def failure_message(self) -> str:
        """One line per failed obligation (empty when all passed)."""
        return "\n".join(f"{o.equation} {o.name} FAILED ({o.method.value}, max residual {o.max_residual:.3g}): "
                         f"{o.statement}. {o.detail}" for o in self.failed)

    def findings_message(self) -> str:
        """One line per assumption that does not hold (empty when none)."""
        return "\n".join(f"{o.equation} {o.name} NOT MET (a finding; no other step needs it): "
                         f"{o.statement}. {o.detail}" for o in self.findings)

    def __str__(self) -> str:
        head = f"fjr verify: {self.robot}: " + ("all obligations passed" if self.passed else
                                                 f"{len(self.failed)} of {len(self.obligations)} FAILED")
        return head if self.passed else head + "\n" + self.failure_message()

    def table(self) -> str:
        """The table of the CLI: obligation, equation, method, max residual, pass/fail, seconds."""
        rows = [("obligation", "equation", "method", "max residual", "result", "seconds")]
        for o in self.obligations:
            rows.append((o.name, o.equation, o.method.value, f"{o.max_residual:.3g}",
                         ("by constr." if o.by_construction else "pass") if o.passed else
                         ("FAIL" if o.required else "not met"), f"{o.seconds:.2f}"))
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        lines = ["  ".join(c.ljust(w) if i < 3 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
                 for r in rows]
        lines.insert(1, "  ".join("-" * w for w in widths))
        total = sum(o.seconds for o in self.obligations)
        required = [o for o in self.obligations if o.required and not o.by_construction]
        built = sum(o.by_construction for o in self.obligations)
        found = f", {len(self.findings)} assumption(s) not met" if self.findings else ""
        built_note = f", {built} more hold by construction (shown, not counted)" if built else ""
        lines.append(f"{self.robot}: {'PASSED' if self.passed else 'FAILED'} "
                     f"({sum(o.passed for o in required)}/{len(required)} obligations{built_note}{found}, "
                     f"{self.samples} samples per numeric check, seed {self.seed}, {total:.1f} s)")
        lines += [f"not checked for {self.law}: {t}" for t in self.not_checked]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The JSON document (docs/guide/verify.md), plus ``findings`` (the assumptions not
        met), ``by_construction`` (the obligations shown but not counted), ``law`` and
        ``not_checked`` (what verify cannot check for the law)."""
        return {"robot": self.robot, "obligations": [o.to_dict() for o in self.obligations],
                "passed": self.passed, "findings": [o.name for o in self.findings],
                "by_construction": [o.name for o in self.obligations if o.by_construction],
                "law": self.law, "not_checked": list(self.not_checked)}

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text."""
        return json.dumps(self.to_dict(), indent=2)
