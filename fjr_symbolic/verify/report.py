"""Results of the proof obligations: one record per obligation and the whole report.

The JSON form (a contract, docs/guide/verify.md)::

    {"robot": ..., "obligations": [{"name": ..., "equation": "(34)", "method": ...,
      "max_residual": ..., "passed": true, "seconds": ...}], "passed": true}

A record's ``method`` says what the check is (:class:`Method`): ``exact`` and ``proof`` only
where the argument is complete (its premises are other rows, each with its own label),
``local`` for a linearisation at one point, ``sampled`` with the number of points (or ticks)
otherwise; ``n/a`` marks an obligation that does not apply to the law or the build (listed,
with the reason, but not run).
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
    PROOF = "proof"
    """A complete argument (certificate, case analysis, closed-form bound, or a chain of passed
    obligations) was checked; samples, if any, only cross-check it."""
    LOCAL = "local"
    """A statement about the loop linearised at one equilibrium (small deviations only)."""
    SAMPLED = "sampled"
    """Evaluated at seeded random and boundary points (or along a simulated run), within a tolerance:
    evidence, not a proof; the record's ``samples`` says how many."""
    NOT_APPLICABLE = "n/a"
    """Not run: the obligation does not apply to the law or the build (the detail says why)."""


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
    samples: int = 0
    """Points (or simulated ticks) a ``sampled`` check evaluated [-] (0 for the other methods)."""
    figure: str = ""
    """The headline figure of the check, e.g. ``"contraction factor 1.06 (must be < 1)"``."""
    fix: str = ""
    """What to change when it fails, e.g. ``"raise Kd_2/Kp_2 above dt/2 = 5e-04 s, or use --scheme implicit"``."""

    def __post_init__(self) -> None:
        if not isinstance(self.method, Method):
            raise ValueError(f"method must be a Method, got {self.method!r}")
        if self.seconds < 0:
            raise ValueError("seconds must be >= 0")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 0:
            raise ValueError(f"samples must be an integer >= 0, got {self.samples!r}")
        if (self.method is Method.SAMPLED) != (self.samples > 0):
            raise ValueError(f"{self.name}: a sampled check states its count (and only a sampled one): "
                             f"method {self.method.value}, samples {self.samples}")
        if self.method is Method.NOT_APPLICABLE and (self.required or self.passed):
            raise ValueError(f"{self.name}: an obligation that does not apply is neither required nor passed")

    @property
    def applies(self) -> bool:
        """False for an obligation that does not apply (method ``n/a``)."""
        return self.method is not Method.NOT_APPLICABLE

    @property
    def label(self) -> str:
        """The method as the table prints it: ``sampled (10000)``, ``proof``, ``local``, ..."""
        return f"sampled ({self.samples})" if self.method is Method.SAMPLED else self.method.value

    @property
    def headline(self) -> str:
        """:attr:`figure`, or the largest residual when the check states none."""
        return self.figure or f"max residual {self.max_residual:.3g}"

    def to_dict(self) -> dict:
        """The JSON record of one obligation (name, equation, method, max_residual, passed, required,
        by_construction, seconds; ``samples`` for a sampled check, ``figure`` and ``fix`` when the check
        states them).  ``required``: whether the verdict counts it (false for a reported assumption and for
        an ``n/a`` row); ``by_construction``: it holds by how the model is built (shown, not counted)."""
        res = float(self.max_residual)
        out = {"name": self.name, "equation": self.equation, "method": self.method.value,
               "max_residual": res if math.isfinite(res) else None, "passed": bool(self.passed),
               "required": bool(self.required), "by_construction": bool(self.by_construction),
               "seconds": round(float(self.seconds), 4)}
        if self.samples:
            out["samples"] = self.samples
        if self.figure:
            out["figure"] = self.figure
        if self.fix:
            out["fix"] = self.fix
        return out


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
        return tuple(o for o in self.obligations if not o.required and not o.passed and o.applies)

    @property
    def not_applicable(self) -> tuple[ObligationResult, ...]:
        """The obligations listed as not applying to the law or the build (not run)."""
        return tuple(o for o in self.obligations if not o.applies)

    @property
    def unlimited_actuator_only(self) -> bool:
        """True when the actuator bound did not hold: the global result is then for an unlimited actuator."""
        return any(o.name == "actuator_bound" for o in self.findings)

    def __getitem__(self, name: str) -> ObligationResult:
        for o in self.obligations:
            if o.name == name or o.equation == name:
                return o
        raise KeyError(name)

    def failure_message(self) -> str:
        """One line per failed obligation (empty when all passed)."""
        return "\n".join(f"{o.equation} {o.name} FAILED ({o.label}, {o.headline}): "
                         f"{o.statement}. {o.detail}" + (f" Fix: {o.fix}." if o.fix else "") for o in self.failed)

    def findings_message(self) -> str:
        """One line per assumption that does not hold (empty when none)."""
        return "\n".join(f"{o.equation} {o.name} NOT MET (a finding; no other step needs it): "
                         f"{o.statement}. {o.detail}" for o in self.findings)

    def scope_note(self) -> str:
        """What the global result covers, when a finding limits it (empty otherwise)."""
        if self.unlimited_actuator_only and self.law in ("pbc_lse", "pbc"):
            return ("the global asymptotic stability of (50)-(51) then holds for an unlimited actuator only: "
                    "on the sublevel set {V <= V(0)} the law may ask for more than torque_limit (actuator_bound)")
        if self.unlimited_actuator_only:
            return ("any stability result then holds for an unlimited actuator only: the law asks for more than "
                    "torque_limit between the run's start and the equilibrium (actuator_bound)")
        return ""

    def __str__(self) -> str:
        applied = [o for o in self.obligations if o.applies]
        head = f"fjr verify: {self.robot}: " + ("all obligations passed" if self.passed else
                                                 f"{len(self.failed)} of {len(applied)} FAILED")
        return head if self.passed else head + "\n" + self.failure_message()

    def table(self) -> str:
        """The table of the CLI: obligation, equation, method, max residual, pass/fail, seconds."""
        rows = [("obligation", "equation", "method", "max residual", "result", "seconds")]
        for o in self.obligations:
            if not o.applies:
                rows.append((o.name, o.equation, o.label, "-", "n/a", "-"))
                continue
            rows.append((o.name, o.equation, o.label, f"{o.max_residual:.3g}",
                         ("by constr." if o.by_construction else "pass") if o.passed else
                         ("FAIL" if o.required else "not met"), f"{o.seconds:.2f}"))
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        lines = ["  ".join(c.ljust(w) if i < 3 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
                 for r in rows]
        lines.insert(1, "  ".join("-" * w for w in widths))
        total = sum(o.seconds for o in self.obligations)
        required = [o for o in self.obligations if o.required and not o.by_construction and o.applies]
        built = sum(o.by_construction for o in self.obligations)
        found = f", {len(self.findings)} assumption(s) not met" if self.findings else ""
        built_note = f", {built} more hold by construction (shown, not counted)" if built else ""
        na = f", {len(self.not_applicable)} not applicable" if self.not_applicable else ""
        lines.append(f"{self.robot}: {'PASSED' if self.passed else 'FAILED'} "
                     f"({sum(o.passed for o in required)}/{len(required)} obligations{built_note}{na}{found}, "
                     f"{self.samples} samples per sampled check, seed {self.seed}, {total:.1f} s)")
        if self.scope_note():
            lines.append(self.scope_note())
        lines += [f"not checked for {self.law}: {t}" for t in self.not_checked]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The JSON document (docs/guide/verify.md), plus ``findings`` (the assumptions not
        met), ``by_construction`` (the obligations shown but not counted), ``law`` and
        ``not_checked`` (what verify cannot check for the law)."""
        return {"robot": self.robot, "obligations": [o.to_dict() for o in self.obligations],
                "passed": self.passed, "findings": [o.name for o in self.findings],
                "by_construction": [o.name for o in self.obligations if o.by_construction],
                "not_applicable": [o.name for o in self.not_applicable],
                "unlimited_actuator_only": self.unlimited_actuator_only,
                "law": self.law, "not_checked": list(self.not_checked)}

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text."""
        return json.dumps(self.to_dict(), indent=2)
