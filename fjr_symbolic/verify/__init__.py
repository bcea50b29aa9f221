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
analysis, chains of passed obligations), and always numerically at seeded random points.
Broken variants are injected through :class:`VerifyOptions` (a law builder, a model
transform, or a replacement of one foundation function).

This package imports only robot, gains, model, energy, laws, functions and errors.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawGains, LawName, PBCGains, PBCLSEGains, default_gains
from fjr_symbolic.laws import LawLike, LawSpec, law_spec
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import Robot, RobotDescription, UrdfRobotDescription
from fjr_symbolic.verify.context import DEFAULT_SAMPLES, DTHETA_MAX, VERIFIED_LAWS, Context, VerifyOptions, load_gainset
from fjr_symbolic.verify.discrete import DISCRETE_PROXY_NEWTON
from fjr_symbolic.verify.general import LawContext, carrier_gains, general_obligations, not_checked
from fjr_symbolic.verify.law_checks import LAW_CHECKS, energy_rate_term_dissipative
from fjr_symbolic.verify.model_checks import MODEL_CHECKS
from fjr_symbolic.verify.practitioners import CONDITIONS
from fjr_symbolic.verify.precision import single_precision
from fjr_symbolic.verify.proof_rest import PBC_V_CHECKS, REST_CHECKS
from fjr_symbolic.verify.report import Method, ObligationResult, VerificationReport
from fjr_symbolic.verify.sampled import sampled_data_stable

DISCRETE_CHECKS = DISCRETE_PROXY_NEWTON + (sampled_data_stable, single_precision)
"""The obligations on the controller as the firmware runs it (``equation = "discrete"``)."""
OBLIGATIONS = MODEL_CHECKS + LAW_CHECKS + REST_CHECKS + DISCRETE_CHECKS
"""Every obligation check for PBC-LSE (29), in the order of the argument."""
PBC_OBLIGATIONS = (MODEL_CHECKS + tuple(c for c in LAW_CHECKS if c is not energy_rate_term_dissipative)
                   + PBC_V_CHECKS + REST_CHECKS + DISCRETE_CHECKS)
"""For PBC (28): every obligation that applies ((33) does not: PBC has no u), plus the chain of the
Lyapunov function derived for PBC (``*_pbc``)."""

__all__ = ["DEFAULT_SAMPLES", "DISCRETE_CHECKS", "DTHETA_MAX", "OBLIGATIONS", "PBC_OBLIGATIONS", "QBAR_CHECKS",
           "VERIFIED_LAWS", "Method", "ObligationResult", "VerificationReport", "VerifyOptions", "assert_verified",
           "obligation_names", "obligations", "verify"]


QBAR_CHECKS = ("static_gradient", "newton_fixed_point", "implicit_derivative")
"""The plant obligations about q_bar (9)-(14), run only for a law that reads it."""


def obligations(law: LawLike = LawName.PBC_LSE) -> tuple:
    """The obligation checks run for ``law``, in order: the whole proof for PBC-LSE and PBC; for any
    other law the plant's obligations, :func:`~fjr_symbolic.verify.general.general_obligations` and
    its stability condition (:data:`~fjr_symbolic.verify.practitioners.CONDITIONS`)."""
    try:
        spec = law_spec(law)
    except FJRInputError as exc:
        raise FJRInputError("<api>", "law_name", exc.reason) from None
    if spec.name == LawName.PBC_LSE.value:
        return OBLIGATIONS
    if spec.name == LawName.PBC.value:
        return PBC_OBLIGATIONS
    model = MODEL_CHECKS if spec.uses_qbar else tuple(c for c in MODEL_CHECKS if c.obligation not in QBAR_CHECKS)
    return (*model, *CONDITIONS.get(spec.name, ()), *general_obligations(spec))


def obligation_names(law: LawLike = LawName.PBC_LSE) -> tuple[str, ...]:
    """Names of all obligations run for ``law``, in order."""
    return tuple(f.obligation for f in obligations(law))


def verify(robot_or_model: Robot | FJRModel, gains: GainSet | LawGains | None = None,
           options: VerifyOptions | None = None, only: tuple[str, ...] | None = None,
           **overrides: Any) -> VerificationReport:
    """Check every proof obligation of section 5 for one robot and one set of PBC-LSE gains.

    Parameters
    ----------
    robot_or_model : RobotDescription or FJRModel
        A robot description (exact checks then use ``build_model(robot, symbolic=True)``),
        or a model, e.g. from ``build_model_from_expressions`` (exact checks run on it as it is).
    gains : GainSet or a law's gains, optional
        The gains (``GainSet.pbc_lse``, or the table of ``law_name``); default: the paper's gains
        and the practitioners' starting gains for n joints.
    options : VerifyOptions, optional
        Samples, seed, the law (``law_name``), the discrete-time settings (``dt``,
        ``newton_max_iter``, ``dtheta_max``, ``scheme``) and the overrides for negative tests.
    only : tuple of str, optional
        Run only the obligations with these names (premises of a proof that were not run
        count as not established).
    **overrides
        Shorthand for fields of :class:`VerifyOptions` (``samples=2000``, ``law=my_law``, ...).

    Returns
    -------
    VerificationReport
        ``.passed``, ``.failure_message()``, ``.table()``, ``.to_json()``.

    Raises
    ------
    FJRInputError
        For gains that do not match the robot, or bad options.
    """
    options = options or VerifyOptions()
    if overrides:
        try:
            options = replace(options, **overrides)
        except TypeError as exc:
            raise FJRInputError("<api>", "options", str(exc)) from None
    if isinstance(robot_or_model, UrdfRobotDescription):
        # M(q) of a spatial chain (adam's CRBA) has hundreds of float-coefficient trig terms:
        # SymPy's exact simplification does not finish in minutes for n >= 5, so the
        # identities are checked numerically at the seeded samples (method "numeric").
        options = replace(options, exact=False)
    if isinstance(robot_or_model, (RobotDescription, UrdfRobotDescription)):
        numeric, symbolic = build_model(robot_or_model), build_model(robot_or_model, symbolic=True)
        name, source = robot_or_model.name, robot_or_model.source
    elif isinstance(robot_or_model, FJRModel):
        numeric = symbolic = robot_or_model
        name, source = robot_or_model.name, "<api>"
    else:
        raise FJRInputError("<api>", "robot_or_model",
                            f"must be a RobotDescription or FJRModel, got {type(robot_or_model).__name__}")
    if options.model_variant is not None:
        numeric, symbolic = options.model_variant(numeric), options.model_variant(symbolic)
    gains = default_gains(numeric.n) if gains is None else gains
    spec = law_spec(options.law_name)
    if spec.name in (LawName.PBC_LSE.value, LawName.PBC.value):
        ctx: Context = Context(name=name, numeric=numeric, symbolic=symbolic,
                               gains=load_gainset(cast(GainSet | PBCLSEGains | PBCGains, gains), numeric.n,
                                                  LawName(spec.name)), options=options)
    else:
        law_gains = _law_gains(gains, spec, numeric.n)
        ctx = LawContext(name=name, numeric=numeric, symbolic=symbolic, gains=carrier_gains(law_gains, numeric.n),
                         options=options, spec=spec, law_gains=law_gains)
    names = obligation_names(spec)
    if only is not None:
        unknown = sorted(set(only) - set(names))
        if unknown:
            raise FJRInputError("<api>", "only", f"unknown obligation {unknown[0]!r} "
                                f"(known: {', '.join(names)})")
    done: dict[str, ObligationResult] = {}
    for check in obligations(spec):
        if only is None or check.obligation in only:
            done[check.obligation] = check(ctx, done)
    return VerificationReport(robot=name, obligations=tuple(done.values()), samples=options.samples,
                              seed=options.seed, source=source, law=spec.name, not_checked=not_checked(spec))


def _law_gains(gains: GainSet | LawGains, spec: LawSpec, n: int) -> LawGains:
    """The gains of ``spec`` from a gains set or as given, checked for ``n`` joints."""
    if isinstance(gains, GainSet):
        return gains.for_law(spec.name, n)
    if spec.gains_class is None or not isinstance(gains, spec.gains_class):
        raise FJRInputError("<api>", "gains", f"must be a GainSet or the gains of {spec.name}, "
                                              f"got {type(gains).__name__}")
    gains.check_joints(n)
    return gains


def assert_verified(robot_or_model: Robot | FJRModel,
                    gains: GainSet | LawGains | None = None,
                    options: VerifyOptions | None = None, **overrides: Any) -> VerificationReport:
    """Raise ``AssertionError`` naming every failed obligation; return the report otherwise.

    Takes the options of :func:`verify` (``law_name=``, ``dt=``, ``newton_max_iter=``, ...).
    Assumptions that do not hold (A3 (44)) are findings and do not raise.

    For a user's own test suite::

        def test_my_robot_is_stable():
            assert_verified(load_robot("my_arm.toml"), load_gains("my_gains.toml"))
    """
    report = verify(robot_or_model, gains, options, **overrides)
    if not report.passed:
        raise AssertionError(f"fjr verify failed for {report.robot}:\n{report.failure_message()}")
    return report
