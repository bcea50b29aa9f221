"""``verify``: run a law's rows of the obligation table for one robot and one set of gains."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawGains, LawName, PBCGains, PBCLSEGains, default_gains
from fjr_symbolic.laws import LawSpec, law_spec
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import Robot, RobotDescription, UrdfRobotDescription
from fjr_symbolic.verify.context import Context, VerifyOptions, load_gainset
from fjr_symbolic.verify.general import LawContext, carrier_gains, not_checked
from fjr_symbolic.verify.report import ObligationResult, VerificationReport
from fjr_symbolic.verify.required import NotApplicable, law_obligations


def verify(robot_or_model: Robot | FJRModel, gains: GainSet | LawGains | None = None,
           options: VerifyOptions | None = None, only: tuple[str, ...] | None = None,
           **overrides: Any) -> VerificationReport:
    """Check every proof obligation of a law's rows (:mod:`~fjr_symbolic.verify.required`) for one robot
    and one set of gains: section 5 for PBC-LSE (29) and PBC (28), the plant's, the source's condition and
    the discrete-time ones for any other law (:mod:`~fjr_symbolic.verify.general`).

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
    table = law_obligations(spec)
    if spec.file is None and spec.name in (LawName.PBC_LSE.value, LawName.PBC.value):
        ctx: Context = Context(name=name, numeric=numeric, symbolic=symbolic,
                               gains=load_gainset(cast(GainSet | PBCLSEGains | PBCGains, gains), numeric.n,
                                                  LawName(spec.name)), options=options)
    else:
        law_gains = _law_gains(gains, spec, numeric.n)
        ctx = LawContext(name=name, numeric=numeric, symbolic=symbolic, gains=carrier_gains(law_gains, numeric.n),
                         options=options, spec=spec, law_gains=law_gains)
    names = table.names
    if only is not None:
        unknown = sorted(set(only) - set(names))
        if unknown:
            raise FJRInputError("<api>", "only", f"unknown obligation {unknown[0]!r} "
                                f"(known: {', '.join(names)})")
    done: dict[str, ObligationResult] = {}
    for entry in table.entries:
        if isinstance(entry, NotApplicable):
            if only is None or entry.name in only:
                done[entry.name] = entry.result()
        elif only is None or entry.obligation in only:
            done[entry.obligation] = entry(ctx, done)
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
