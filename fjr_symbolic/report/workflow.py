"""The stages of ``fjr report`` for an arm of the user's own: the study, robustness, the C, PIL.

Each function runs one stage through its package's public face (tune, target, codegen) and
returns a :class:`~fjr_symbolic.report.document.Section` (and what the later stages need).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fjr_symbolic.codegen import CodegenOptions, Precision, VerdictStamp, generate, write_files
from fjr_symbolic.gains import GainSet, LawName
from fjr_symbolic.report.document import Block, Paragraph, Section, table
from fjr_symbolic.robot import Robot
from fjr_symbolic.robot_gains import describe_scales
from fjr_symbolic.sim import Case, Scenario
from fjr_symbolic.target import (
    STRICT_FLAGS,
    Board,
    compile_shared,
    find_tool,
    missing_tools,
    run_pil,
)
from fjr_symbolic.tune import Study, budget_line, draw_population, evaluate_robustness, limits_lines, summary_table
from fjr_symbolic.verify import PRECISION_DURATION

ROBUSTNESS_ROBOTS = 32
"""Robots drawn from the study's uncertainty for the report's Monte-Carlo (one batch of 64 runs with two
scenarios) [-]."""
PIL_DURATION = PRECISION_DURATION
"""Length of the report's processor-in-the-loop run [s]: that of ``fjr verify``'s float32 replay, so that the
two judge the same reference step by the same precision criterion."""


def study_section(robot: Robot, study: Study, which: str) -> Section:
    """The study the tuning uses: where it came from, its set point, scenarios, bounds and budget."""
    sc = study.scenarios
    rows = [[b.name, ", ".join(f"{v:.3g}" for v in b.lower), ", ".join(f"{v:.3g}" for v in b.upper),
             "log" if b.log else "linear"] for b in study.tune]
    pulse = next((s for s in sc if s.case is Case.DISTURBANCE), None)
    blocks: list[Block] = [
        Paragraph(f"{which}. Study `{study.name}`: {study.law.name}, {len(sc)} scenarios of {study.duration:g} s at "
                  f"dt = {study.dt:g} s, set point q_d = {list(sc[0].qd)} rad"
                  + (f", a {pulse.disturbance_torque:g} Nm pulse on joint {pulse.disturbance_joint} from "
                     f"{pulse.disturbance_start:g} s for {pulse.disturbance_duration:g} s" if pulse is not None else "")
                  + f"; {study.uncertainty.tuning_robots} tuning and {study.uncertainty.held_out_robots} held-out "
                  f"robots; {budget_line(study)}."),
        Paragraph("Each joint matched with a joint of the paper's arm (the ratios that scale the paper's gains and "
                  "the shipped study's bounds): " + "; ".join(describe_scales(robot)) + "."),
        table(["gain", "lower (per joint)", "upper (per joint)", "search"], rows, caption="Search bounds"),
    ]
    return Section("The tuning study (fjr study init)", tuple(blocks))


def robustness_section(robot: Robot, study: Study, gains: GainSet, count: int = ROBUSTNESS_ROBOTS) -> Section:
    """The tuned gains on ``count`` robots drawn from the study's uncertainty (``fjr robustness``)."""
    robots = draw_population(robot, study, count)
    res = evaluate_robustness(robot, study, gains.for_law(study.law, robot.n), robots, label="tuned")
    lines = limits_lines([res])
    failing = [f"robot {i + 1} ({res.robots[i]}): {why}" for i, why in res.failures[:10]]
    blocks: list[Block] = [
        Paragraph(f"fjr robustness: the tuned {study.law.name} gains on {len(robots)} robots drawn from the "
                  f"study's uncertainty (seed {study.seed}; robot i is the held-out robot i of fjr tune) x "
                  f"{len(study.scenarios)} scenarios. " + " ".join(lines)),
        Paragraph(summary_table([res])),
    ]
    if failing:
        blocks.append(Paragraph("Failing robots (robots numbered from 1): " + "; ".join(failing) + "."))
    return Section("Robustness of the tuned gains (fjr robustness)", tuple(blocks))


def firmware_files(robot: Robot, gains: GainSet, qd: tuple[float, ...], out_dir: Path,
                   stamp: VerdictStamp | None = None) -> tuple[Section, Path, bool | None]:
    """The generated C for the tuned gains in ``out_dir/fw`` (single precision, for a Cortex-M4F, its header
    carrying the verdict record ``stamp``), compiled with the strict flags when a compiler is there; the
    section, the folder and whether it compiled (``None``: no compiler)."""
    fw = out_dir / "fw"
    paths = write_files(generate(robot, gains, CodegenOptions(qd=qd, precision=Precision.SINGLE), stamp=stamp), fw)
    cc = find_tool("gcc")
    compiled: bool | None = None
    if cc:
        build = out_dir / "fw_build"
        build.mkdir(parents=True, exist_ok=True)
        try:
            lib = compile_shared(fw, build / "libfjr_controller.so", cc)
            compiled = True
            built = (f"it compiles with `gcc {' '.join(STRICT_FLAGS)}` ({lib.stat().st_size:,} bytes as a shared "
                     "library)")
        except RuntimeError as exc:
            compiled = False
            built = "it DOES NOT compile with the strict flags: " + " ".join(str(exc).split())[:600]
    else:
        built = "gcc is not installed here: not compiled"
    blocks: list[Block] = [
        Paragraph(f"The PBC-LSE controller for the identified arm with the tuned gains, `fjr_real = float`: "
                  f"`{fw}` ({', '.join(sorted(p.name for p in paths))}); {built}. Build it with `make -C {fw}` or "
                  f"CMake (its README.md says how, and the log conventions the firmware must follow)."),
    ]
    return Section("The generated C for the tuned gains (fjr codegen)", tuple(blocks)), fw, compiled


def pil_section(robot: Robot, gains: GainSet, qd: tuple[float, ...], float_verdict: str = "") -> Section:
    """The generated controller on the emulated Cortex-M4F against the host plant (``fjr simulate --pil``);
    ``float_verdict``: what ``fjr verify --precision single`` says of the float build, printed beside the run
    (the two judge the same precision criterion)."""
    missing = missing_tools()
    if missing:
        return Section("Processor in the loop (fjr simulate --pil)", (
            Paragraph(f"Not run: {', '.join(missing)} not installed (fjr simulate --pil cortex-m4 runs it)."),))
    scenario = Scenario(qd=qd, case=Case.NOMINAL, duration=PIL_DURATION)
    result = run_pil(robot, gains, LawName.PBC_LSE, scenario, Board.CORTEX_M4, Precision.SINGLE)
    d = result.max_q_difference
    verdict = "matches" if result.matches() else "DOES NOT match"
    rows = [[f"joint {i + 1}", f"{d[i]:.3g}" if math.isfinite(d[i]) else "non-finite"] for i in range(robot.n)]
    codes = result.to_dict()["return_codes"]
    return Section("Processor in the loop (fjr simulate --pil)", (
        Paragraph(f"The tuned PBC-LSE controller (single precision) on the emulated Cortex-M4F (QEMU MPS2-AN386) "
                  f"closing the loop with the host plant, {PIL_DURATION:g} s of the nominal step to q_d = {list(qd)} "
                  f"rad: it {verdict} the host simulation (tolerance {result.to_dict()['tolerance']} rad); "
                  f"return codes {codes}, {float(np.mean(result.newton_iterations)):.2f} Newton iterations per tick "
                  "on average." + (f" {float_verdict}" if float_verdict else "")),
        table(["joint", "max |q_PIL - q_host| [rad]"], rows)))
