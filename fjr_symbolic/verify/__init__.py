"""Branch 1 of the data flow: the proof obligations of the stability argument (section 5).

``verify(robot, gains)`` checks, for the user's own robot and gains, every identity and
inequality the stability proof of PBC-LSE (29) rests on, each named after the paper's
equation, and returns a :class:`VerificationReport`; ``law_name=`` any other law (EGC, PID,
the practitioners' five, a user law's spec) gets what applies to any law -- the plant's
obligations, the equilibrium at q_d, the discrete-time loop, precision, the actuator --
and the stability condition its source proves (:mod:`fjr_symbolic.verify.general`,
:mod:`fjr_symbolic.verify.practitioners`), with what cannot be checked listed::

    from fjr_symbolic.verify import verify, assert_verified
    report = verify(robot, gains)
    assert report.passed, report.failure_message()
    assert_verified(robot, gains)          # the same, as a pytest-friendly helper

Each obligation is checked exactly where the identity is exact (SymPy, with the physical
parameters and gains as symbols), by a proof where an argument exists (certificates, case
analysis, closed-form bounds, chains of passed obligations), and always numerically at seeded
random points; the method column says which (``exact``, ``proof``, ``local`` for one
linearisation, ``sampled (N)``).  Which obligations a law requires, and which do not apply to
it, is one table (:mod:`fjr_symbolic.verify.required`).  Broken variants are injected through
:class:`VerifyOptions` (a law builder, a model transform, or a replacement of one foundation
function).

The verdict (:mod:`fjr_symbolic.verify.verdict`) is the small record of one run -- robot and
gains SHA-256, law, dt, precision, sensors, passed/failed obligations with their figures and
fixes, findings -- cached by those keys, which ``fjr codegen``, ``fjr simulate --pil`` and
``fjr report`` consult before they write anything.

This package imports only robot, gains, model, energy, laws, linear, conditions, functions and errors.
"""

from __future__ import annotations

from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import LawLike
from fjr_symbolic.verify.context import DEFAULT_SAMPLES, DTHETA_MAX, PRECISION_DURATION, VERIFIED_LAWS, VerifyOptions
from fjr_symbolic.verify.report import Method, ObligationResult, VerificationReport
from fjr_symbolic.verify.required import (
    DISCRETE_CHECKS,
    LAW_OBLIGATIONS,
    QBAR_CHECKS,
    LawObligations,
    NotApplicable,
    law_obligations,
    not_applicable,
)
from fjr_symbolic.verify.run import assert_verified, verify
from fjr_symbolic.verify.verdict import (
    Verdict,
    file_digest,
    gains_digest,
    robot_digest,
    verdict,
    verdict_and_report,
    verdict_from_report,
)

OBLIGATIONS = law_obligations(LawName.PBC_LSE).checks
"""Every obligation check for PBC-LSE (29), in the order of the argument."""
PBC_OBLIGATIONS = law_obligations(LawName.PBC).checks
"""The checks run for PBC (28): every obligation that applies (not the K_H chain of (29), listed as
``n/a``), plus the chain of the Lyapunov function derived for PBC (``*_pbc``)."""

__all__ = ["DEFAULT_SAMPLES", "DISCRETE_CHECKS", "DTHETA_MAX", "LAW_OBLIGATIONS", "OBLIGATIONS", "PBC_OBLIGATIONS",
           "PRECISION_DURATION", "QBAR_CHECKS", "VERIFIED_LAWS", "LawObligations", "Method", "NotApplicable",
           "ObligationResult", "Verdict",
           "VerificationReport", "VerifyOptions", "assert_verified", "file_digest", "gains_digest", "law_obligations",
           "not_applicable", "obligation_names", "obligations", "robot_digest", "verdict", "verdict_and_report",
           "verdict_from_report", "verify"]


def obligations(law: LawLike = LawName.PBC_LSE) -> tuple:
    """The obligation checks run for ``law``, in order (the ``n/a`` rows are not among them): the whole
    proof for PBC-LSE and PBC; for any other law the plant's obligations, its source's stability condition
    and :func:`~fjr_symbolic.verify.general.general_obligations`."""
    return law_obligations(law).checks


def obligation_names(law: LawLike = LawName.PBC_LSE) -> tuple[str, ...]:
    """Names of every row of ``law``'s report, in order: the checks run and the rows that do not apply."""
    return law_obligations(law).names
