"""``fjr report``: the whole workflow on one robot, written as ``index.html`` and ``report.md``.

Stages, in the order of the data flow, each through the public face of its package:

* with logs, the identification (``fjr identify``; the robot given is then the prior, and every
  later stage uses the identified robot, written to ``DIR/identified_robot.toml`` and read back);
* the robot and its assumptions;
* the study (``fjr study init``): the given one, the shipped one for the built-in robot, or the
  one generated for this robot (``DIR/study.toml``), whose set point the later stages use;
* for the paper's own arm only, the paper's comparison (``fjr compare``; its Tables 1-3 are about
  that arm) and every law beside what practitioners use;
* the tuning (``fjr tune``) of PBC-LSE, and of PBC with the same study for the paper's arm,
  from the given gains or those derived from the robot (:mod:`fjr_symbolic.robot_gains`);
  the tuned gains in ``DIR/tuned_gains.toml``;
* the proof obligations and the verdict record (``fjr verify``) of the tuned PBC-LSE gains on the
  (identified) robot at the study's set point, the study's control period and the robot's sensors;
* the Monte-Carlo of the tuned gains (``fjr robustness``);
* the generated C (``fjr codegen``) for the tuned gains, carrying their verdict records: its cost,
  and for an arm of the user's own the single-precision files in ``DIR/fw`` compiled with the
  strict flags;
* processor in the loop (``fjr simulate --pil``) when QEMU and the Cortex-M toolchain are there.

The gate of ``fjr verify`` (issue 25): gains the user gives (``gains``) go through the verdict
before tuning, and a failed verdict is refused (:class:`~fjr_symbolic.errors.FJRInputError`
naming each failed obligation) unless ``allow_unverified``; gains derived from the robot are a
starting point only and are not gated.  The tuned gains' verdict gates the generated C and PIL:
when it fails (and ``allow_unverified`` is not given) those stages say so instead of running and
:func:`build_report` returns the failure among its problems (the report is written either way).
Each stage prints its progress and its wall time, and the report ends with a table of the stage
times.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fjr_symbolic.codegen import VerdictStamp
from fjr_symbolic.conditions import Precision, sensors_of
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawName
from fjr_symbolic.report.document import Paragraph, Report, Section, table, write_report
from fjr_symbolic.report.identification import identification_section
from fjr_symbolic.report.stages import (
    codegen_section,
    compare_section,
    practitioners_section,
    robot_section,
    verify_section,
)
from fjr_symbolic.report.tuning import LAWS, tuning_section
from fjr_symbolic.report.workflow import firmware_files, pil_section, robustness_section, study_section
from fjr_symbolic.robot import Robot
from fjr_symbolic.robot_gains import derived_gains, is_paper_arm
from fjr_symbolic.tune import Study, initial_study, load_study, study_for_robot
from fjr_symbolic.verify import Verdict, VerifyOptions, verdict, verdict_and_report, verify

CODEGEN_TITLE = "The generated C controller (fjr codegen)"
"""Title of the codegen section when the gate stops it."""


@dataclass(frozen=True)
class ReportInputs:
    """What the report is made of."""

    robot: Robot
    """The robot (the prior, when ``logs`` are given)."""
    out_dir: Path
    """Where index.html, report.md, the figures and the written files go."""
    gains: GainSet | None = None
    """Start gains of the tuning (and of the comparison); ``None``: derived from the (identified) robot."""
    study: str | Path | None = None
    """The study file; ``None``: the shipped study for the built-in robot, else one generated for the
    (identified) robot and written to ``out_dir/study.toml``."""
    qd: tuple[float, ...] | None = None
    """Set point of the comparison, the verdict and the generated C's defaults [rad]; ``None``: the
    study's nominal one."""
    budget: int | None = None
    """Overrides the study's budget [candidates] (``--budget``: the same as ``budget =`` in the study file)."""
    logs: tuple[str, ...] = ()
    """Experiment logs: if given, ``robot`` is the prior and the report runs on the identified robot."""
    validation_logs: tuple[str, ...] = ()
    """Validation logs of the identification."""
    allow_unverified: bool = False
    """Go on when ``fjr verify`` rejects the gains (the generated C is then marked UNVERIFIED)."""


@dataclass
class _State:
    """What the stages hand on to the later ones."""

    robot: Robot
    gains: GainSet | None = None
    study: Study | None = None
    qd: tuple[float, ...] = ()
    tuned: GainSet | None = None
    record: Verdict | None = None
    single: Verdict | None = None
    compiled: bool | None = None


def _verdict(st: _State, gains: GainSet, precision: Precision) -> Verdict:
    """The (cached) verdict of PBC-LSE ``gains`` on the stage's robot, set point, period and sensors."""
    assert st.study is not None
    return verdict(st.robot, gains, law=LawName.PBC_LSE, dt=st.study.dt, precision=precision,
                   sensors=sensors_of(st.robot), qd=st.qd)


def build_report(inputs: ReportInputs,
                 log: Callable[[str], None] | None = None) -> tuple[Path, Path, tuple[str, ...]]:
    """Run every stage and write the report.

    Returns
    -------
    index, markdown, problems
        The paths of index.html and report.md, and what went wrong (empty when the tuned PBC-LSE gains
        pass ``fjr verify``'s verdict on the (identified) robot and the generated C compiled, or no
        compiler is there).

    Raises
    ------
    FJRInputError
        When the given gains fail the verdict and ``allow_unverified`` is not set.
    """
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    st = _State(robot=inputs.robot)
    paper = is_paper_arm(inputs.robot) and not inputs.logs
    laws = LAWS if paper else (LawName.PBC_LSE,)
    allow = inputs.allow_unverified

    def identify_stage() -> Section:
        section, st.robot = identification_section(inputs.robot, inputs.logs, inputs.validation_logs, inputs.out_dir)
        return section

    def gate(study: Study) -> None:
        """The given gains' verdict before they are used (nothing written yet without logs)."""
        if inputs.gains is None or allow:
            return
        qd = inputs.qd if inputs.qd is not None else study.scenarios[0].qd
        given = verdict(st.robot, inputs.gains, law=LawName.PBC_LSE, dt=study.dt, precision=Precision.DOUBLE,
                        sensors=sensors_of(st.robot), qd=qd)
        if not given.passed:
            raise FJRInputError(inputs.gains.source, "pbc_lse", given.refusal())

    def study_stage() -> Section:
        if inputs.logs:  # the identified robot's study: the gate could not run before identification
            gate(load_study(inputs.study) if inputs.study else initial_study(st.robot))
        inputs.out_dir.mkdir(parents=True, exist_ok=True)
        study, which = study_for_robot(st.robot, inputs.study, inputs.out_dir / "study.toml", reuse=False)
        st.study = study.with_overrides(budget=inputs.budget)
        st.qd = inputs.qd if inputs.qd is not None else st.study.scenarios[0].qd
        st.gains = inputs.gains if inputs.gains is not None else derived_gains(st.robot)
        say(which)
        return study_section(st.robot, st.study, which)

    def tune_stage() -> Section:
        assert st.study is not None and st.gains is not None
        section, st.tuned = tuning_section(st.robot, st.gains, st.study, inputs.out_dir, laws=laws)
        return section

    def verify_stage() -> Section:
        assert st.tuned is not None and st.study is not None
        record, checked = verdict_and_report(st.robot, st.tuned, dt=st.study.dt, qd=st.qd,
                                             sensors=sensors_of(st.robot))
        if checked is None:  # the record came from the cache: the table needs the full report
            checked = verify(st.robot, st.tuned, VerifyOptions(dt=st.study.dt, qd=st.qd,
                                                               sensors=sensors_of(st.robot)))
        st.record = record
        return verify_section(checked, record, st.robot.name, "the tuned")

    def robustness_stage() -> Section:
        assert st.study is not None and st.tuned is not None
        return robustness_section(st.robot, st.study, st.tuned)

    def gated() -> str | None:
        """Why the tuned gains may not go to C (None: they may)."""
        assert st.record is not None
        if st.record.passed or allow:
            return None
        return st.record.refusal()

    def codegen_stage() -> Section:
        assert st.tuned is not None and st.record is not None
        refused = gated()
        if refused is not None:
            return Section(CODEGEN_TITLE, (Paragraph(
                "Not generated: `fjr verify` rejects the tuned gains (`--allow-unverified` generates the C, marked "
                "UNVERIFIED). " + refused),))
        stamp = VerdictStamp(*st.record.stamp_fields())
        st.single = _verdict(st, st.tuned, Precision.SINGLE)
        single = VerdictStamp(*st.single.stamp_fields())
        # the own arm: the cost on the target, not the host's time and callgrind count (they take most of the stage)
        section = codegen_section(st.robot, st.tuned, st.qd, stamp, single, host_cost=paper)
        if paper:
            return section
        files, _, st.compiled = firmware_files(st.robot, st.tuned, st.qd, inputs.out_dir, single)
        return Section(section.title, files.blocks + section.blocks)

    def pil_stage() -> Section:
        assert st.tuned is not None
        if gated() is not None:
            return Section("Processor in the loop (fjr simulate --pil)", (
                Paragraph("Not run: `fjr verify` rejects the tuned gains (see the verification section)."),))
        note = ""
        if st.single is not None:
            note = (f"`fjr verify --precision single` on this float build: {st.single.result}"
                    + ("" if st.single.passed else " (" + "; ".join(f.line() for f in st.single.failed) + "): the "
                       "float build's header carries that record, and a PIL mismatch is what the precision "
                       "criterion predicts; generate with --precision double for this arm") + ".")
        return pil_section(st.robot, st.tuned, st.qd, note)

    if not inputs.logs:  # the gate before any stage writes anything
        gate(load_study(inputs.study) if inputs.study else load_study(None) if paper else initial_study(st.robot))
    stages: list[tuple[str, Callable[[], Section]]] = [("identify", identify_stage)] if inputs.logs else []
    # the study comes first (its set point is the robot section's q_d); the robot section is shown before it
    stages += [("study", study_stage), ("robot", lambda: robot_section(st.robot, st.qd))]
    if paper:
        stages += [("compare", lambda: compare_section(st.robot, st.gains or derived_gains(st.robot), st.qd)),
                   ("practitioners", lambda: practitioners_section(st.robot, st.gains or derived_gains(st.robot),
                                                                   st.qd))]
    stages += [("tune", tune_stage), ("verify", verify_stage), ("robustness", robustness_stage),
               ("codegen", codegen_stage), ("pil", pil_stage)]
    sections: list[Section] = []
    timings: list[tuple[str, float]] = []
    for i, (name, stage) in enumerate(stages, start=1):
        say(f"[{i}/{len(stages)}] {name} ...")
        t0 = time.perf_counter()
        section = stage()
        seconds = time.perf_counter() - t0
        say(f"[{i}/{len(stages)}] {name} done in {seconds:.1f} s")
        sections.append(Section(section.title, section.blocks, seconds))
        timings.append((name, seconds))
        if name == "robot":
            sections[-2], sections[-1] = sections[-1], sections[-2]
    total = sum(s for _, s in timings)
    sections.append(Section("How long each stage took", (
        table(["stage", "seconds"], [[n, f"{s:.1f}"] for n, s in timings] + [["total", f"{total:.1f}"]]),)))
    report = Report(f"fjr-workbench report: {st.robot.name}", tuple(sections))
    page, md = write_report(report, inputs.out_dir)
    problems: list[str] = []
    if st.record is not None and not st.record.passed:
        problems.append("fjr verify rejects the tuned gains (see the verification section)")
    if st.compiled is False:
        problems.append("the generated C does not compile with the strict flags (see the codegen section)")
    return page, md, tuple(problems)
