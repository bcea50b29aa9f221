"""``fjr report``: the whole workflow on one robot, written as ``index.html`` and ``report.md``.

Stages, in the order of the data flow: with logs, the identification (the robot given is then
the prior and every later stage uses the identified robot); the robot and its assumptions, the proof obligations
(verify), the paper's comparison (sim), every law beside what practitioners use (sim), the gain
tuning (sim -> tune), the generated C
(codegen, for the tuned gains).  Each stage prints its progress and its wall time, and the
report ends with a table of the stage times.

Before any stage runs, the given gains go through ``fjr verify``'s verdict (PBC-LSE, the
control period of the comparison, double precision, the robot's sensors): a failed verdict is
refused (:class:`~fjr_symbolic.errors.FJRInputError` naming each failed obligation, nothing
written) unless ``allow_unverified``; the generated C of the last stage carries the verdict
record of the tuned gains (and the UNVERIFIED banner when that one fails and it is allowed).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fjr_symbolic.codegen import VerdictStamp
from fjr_symbolic.conditions import Precision, sensors_of
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawName
from fjr_symbolic.report.document import Report, Section, table, write_report
from fjr_symbolic.report.identification import identification_section
from fjr_symbolic.report.stages import (
    codegen_section,
    compare_section,
    practitioners_section,
    robot_section,
    verify_section,
)
from fjr_symbolic.report.tuning import tuning_section
from fjr_symbolic.robot import Robot
from fjr_symbolic.tune import Study
from fjr_symbolic.verify import Verdict, VerifyOptions, verdict, verdict_and_report, verify


@dataclass(frozen=True)
class ReportInputs:
    """What the report is made of."""

    robot: Robot
    """The robot."""
    gains: GainSet
    """Gains of all four laws (the comparison and the tuning's start point)."""
    study: Study
    """The tuning study."""
    qd: tuple[float, ...]
    """Set point of the comparison and of the generated C's defaults [rad]."""
    out_dir: Path
    """Where index.html, report.md and the figures go."""
    logs: tuple[str, ...] = ()
    """Experiment logs: if given, ``robot`` is the prior and the report runs on the identified robot."""
    validation_logs: tuple[str, ...] = ()
    """Validation logs of the identification."""
    allow_unverified: bool = False
    """Go on when ``fjr verify`` rejects the gains (the generated C is then marked UNVERIFIED)."""


def _record(robot: Robot, gains: GainSet, qd: tuple[float, ...], precision: Precision,
            allow: bool, what: str) -> tuple[Verdict, VerdictStamp]:
    """The verdict of PBC-LSE ``gains`` (cached), refused when it fails and ``allow`` is False."""
    v = verdict(robot, gains, law=LawName.PBC_LSE, dt=CONTROL_PERIOD, precision=precision,
                sensors=sensors_of(robot), qd=qd)
    if not v.passed and not allow:
        raise FJRInputError(gains.source, what, v.refusal())
    return v, VerdictStamp(*v.stamp_fields())


def build_report(inputs: ReportInputs, log: Callable[[str], None] | None = None) -> tuple[Path, Path]:
    """Run every stage and write the report; returns the paths of index.html and report.md."""
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    robot, qd = inputs.robot, inputs.qd
    sections: list[Section] = []
    timings: list[tuple[str, float]] = []
    tuned: dict[str, GainSet] = {"gains": inputs.gains}

    def tune_stage() -> Section:
        section, gainset = tuning_section(robot, inputs.gains, inputs.study, inputs.out_dir)
        tuned["gains"] = gainset
        return section

    stages: list[tuple[str, Callable[[], Section]]] = []
    if inputs.logs:
        say("[0] identify ...")
        t0 = time.perf_counter()
        section, robot = identification_section(robot, inputs.logs, inputs.validation_logs, inputs.out_dir)
        seconds = time.perf_counter() - t0
        say(f"[0] identify done in {seconds:.1f} s")
        sections.append(Section(section.title, section.blocks, seconds))
        timings.append(("identify", seconds))
    # the gate: the given gains' verdict before any stage (the identified robot's, with logs)
    record, checked = verdict_and_report(robot, inputs.gains, qd=qd, sensors=sensors_of(robot))
    if not record.passed and not inputs.allow_unverified:
        raise FJRInputError(inputs.gains.source, "pbc_lse", record.refusal())
    if checked is None:  # the record came from the cache: the table needs the full report
        checked = verify(robot, inputs.gains, VerifyOptions(qd=qd, sensors=sensors_of(robot)))

    def codegen_stage() -> Section:
        _, stamp = _record(robot, tuned["gains"], qd, Precision.DOUBLE, inputs.allow_unverified, "tuned pbc_lse")
        single = verdict(robot, tuned["gains"], dt=CONTROL_PERIOD, precision=Precision.SINGLE,
                         sensors=sensors_of(robot), qd=qd)
        return codegen_section(robot, tuned["gains"], qd, stamp, VerdictStamp(*single.stamp_fields()))

    stages += [
        ("robot", lambda: robot_section(robot, qd)),
        ("verify", lambda: verify_section(checked, record)),
        ("compare", lambda: compare_section(robot, inputs.gains, qd)),
        ("practitioners", lambda: practitioners_section(robot, inputs.gains, qd)),
        ("tune", tune_stage),
        ("codegen", codegen_stage),
    ]
    for i, (name, stage) in enumerate(stages, start=1):
        say(f"[{i}/{len(stages)}] {name} ...")
        t0 = time.perf_counter()
        section = stage()
        seconds = time.perf_counter() - t0
        say(f"[{i}/{len(stages)}] {name} done in {seconds:.1f} s")
        sections.append(Section(section.title, section.blocks, seconds))
        timings.append((name, seconds))
    total = sum(s for _, s in timings)
    sections.append(Section("How long each stage took", (
        table(["stage", "seconds"], [[n, f"{s:.1f}"] for n, s in timings] + [["total", f"{total:.1f}"]]),)))
    report = Report(f"fjr-workbench report: {robot.name}", tuple(sections))
    return write_report(report, inputs.out_dir)
