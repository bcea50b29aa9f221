"""``fjr report``: the whole workflow on one robot, written as ``index.html`` and ``report.md``.

Stages, in the order of the data flow: with logs, the identification (the robot given is then
the prior and every later stage uses the identified robot); the robot and its assumptions, the proof obligations
(verify), the paper's comparison (sim), every law beside what practitioners use (sim), the gain
tuning (sim -> tune), the generated C
(codegen, for the tuned gains).  Each stage prints its progress and its wall time, and the
report ends with a table of the stage times.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet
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
from fjr_symbolic.robot import Robot, RobotDescription
from fjr_symbolic.tune import Study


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
        if not isinstance(robot, RobotDescription):
            raise FJRInputError(robot.source, "urdf", "fjr report --log supports planar-chain robot files only")
        section, robot = identification_section(robot, inputs.logs, inputs.validation_logs)
        seconds = time.perf_counter() - t0
        say(f"[0] identify done in {seconds:.1f} s")
        sections.append(Section(section.title, section.blocks, seconds))
        timings.append(("identify", seconds))
    stages += [
        ("robot", lambda: robot_section(robot, qd)),
        ("verify", lambda: verify_section(robot, inputs.gains)),
        ("compare", lambda: compare_section(robot, inputs.gains, qd)),
        ("practitioners", lambda: practitioners_section(robot, inputs.gains, qd)),
        ("tune", tune_stage),
        ("codegen", lambda: codegen_section(robot, tuned["gains"], qd)),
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
