"""``fjr report``: the whole workflow on one robot, written as ``index.html`` and ``report.md``.

Stages, in the order of the data flow, each through the public face of its package:

* with logs, the identification (``fjr identify``; the robot given is then the prior, and every
  later stage uses the identified robot, written to ``DIR/identified_robot.toml``);
* the robot and its assumptions;
* the study (``fjr study init``): the given one, the shipped one for the built-in robot, or the
  one generated for this robot (``DIR/study.toml``), whose set point the later stages use;
* the paper's comparison (``fjr compare``), for the paper's own arm only (its Tables 1-3 are
  about that arm);
* the tuning (``fjr tune``) of PBC-LSE, and of PBC with the same study for the paper's arm,
  from the given gains or those derived from the robot (:mod:`fjr_symbolic.robot_gains`);
  the tuned gains in ``DIR/tuned_gains.toml``;
* the proof obligations (``fjr verify``) of the tuned PBC-LSE gains on the (identified) robot;
* the Monte-Carlo of the tuned gains (``fjr robustness``);
* the generated C (``fjr codegen``) for the tuned gains: its cost, and for an arm of the user's
  own the single-precision files in ``DIR/fw`` compiled with the strict flags;
* processor in the loop (``fjr simulate --pil``) when QEMU and the Cortex-M toolchain are there.

Each stage prints its progress and its wall time, and the report ends with a table of the stage
times.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fjr_symbolic.gains import GainSet, LawName
from fjr_symbolic.report.document import Report, Section, table, write_report
from fjr_symbolic.report.identification import identification_section
from fjr_symbolic.report.stages import codegen_section, compare_section, robot_section, verify_section
from fjr_symbolic.report.tuning import LAWS, tuning_section
from fjr_symbolic.report.workflow import firmware_files, pil_section, robustness_section, study_section
from fjr_symbolic.robot import Robot
from fjr_symbolic.robot_gains import derived_gains, is_paper_arm
from fjr_symbolic.tune import Study, study_for_robot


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
    """Set point of the comparison and of the generated C's defaults [rad]; ``None``: the study's nominal one."""
    budget: int | None = None
    """Overrides the study's budget (``--budget``: the same as ``budget =`` in the study file)."""
    logs: tuple[str, ...] = ()
    """Experiment logs: if given, ``robot`` is the prior and the report runs on the identified robot."""
    validation_logs: tuple[str, ...] = ()
    """Validation logs of the identification."""


@dataclass
class _State:
    """What the stages hand on to the later ones."""

    robot: Robot
    gains: GainSet | None = None
    study: Study | None = None
    qd: tuple[float, ...] = ()
    tuned: GainSet | None = None
    verified: bool | None = None
    compiled: bool | None = None


def build_report(inputs: ReportInputs, log: Callable[[str], None] | None = None) -> tuple[Path, Path, tuple[str, ...]]:
    """Run every stage and write the report.

    Returns
    -------
    index, markdown, problems
        The paths of index.html and report.md, and what went wrong (empty when the tuned PBC-LSE gains
        passed every required proof obligation on the (identified) robot and the generated C compiled,
        or no compiler is there).
    """
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    st = _State(robot=inputs.robot)
    paper = is_paper_arm(inputs.robot) and not inputs.logs
    laws = LAWS if paper else (LawName.PBC_LSE,)

    def identify_stage() -> Section:
        section, st.robot = identification_section(inputs.robot, inputs.logs, inputs.validation_logs, inputs.out_dir)
        return section

    def study_stage() -> Section:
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
        assert st.tuned is not None
        section, st.verified = verify_section(st.robot, st.tuned, "the tuned")
        return section

    def robustness_stage() -> Section:
        assert st.study is not None and st.tuned is not None
        return robustness_section(st.robot, st.study, st.tuned)

    def codegen_stage() -> Section:
        assert st.tuned is not None
        section = codegen_section(st.robot, st.tuned, st.qd)
        if paper:
            return section
        files, _, st.compiled = firmware_files(st.robot, st.tuned, st.qd, inputs.out_dir)
        return Section(section.title, files.blocks + section.blocks)

    def pil_stage() -> Section:
        assert st.tuned is not None
        return pil_section(st.robot, st.tuned, st.qd)

    stages: list[tuple[str, Callable[[], Section]]] = [("identify", identify_stage)] if inputs.logs else []
    # the study comes first (its set point is the robot section's q_d); the robot section is shown before it
    stages += [("study", study_stage), ("robot", lambda: robot_section(st.robot, st.qd))]
    if paper:
        stages.append(("compare", lambda: compare_section(st.robot, st.gains or derived_gains(st.robot), st.qd)))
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
    problems = (() if st.verified else ("the tuned gains fail a required proof obligation (see the verification "
                                         "section)",)) + \
        (("the generated C does not compile with the strict flags (see the codegen section)",)
         if st.compiled is False else ())
    return page, md, problems
