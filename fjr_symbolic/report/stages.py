"""The stages of ``fjr report``: each runs one part of the workflow and returns a Section.

The report sits on top of the data flow, like the CLI: it calls the three branches (verify,
sim -> tune, codegen) and never lets them call each other.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from fjr_symbolic.codegen import CodegenOptions, Precision, VerdictStamp, generate, write_files
from fjr_symbolic.energy import energy_functions
from fjr_symbolic.gains import GainSet
from fjr_symbolic.laws import LAWS, law_name
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.report.document import Block, Code, Image, Paragraph, Section, markdown_blocks, table
from fjr_symbolic.robot import Robot, UrdfRobotDescription
from fjr_symbolic.sim import (
    LAW_ORDER,
    PAPER_TABLES,
    TABLES,
    Case,
    Scenario,
    law_modes,
    mode_name,
    modes_json,
    plain_words,
    run_ablation,
    run_comparison,
    side_by_side_markdown,
    write_plots,
)
from fjr_symbolic.target import (
    CLOCK_HZ,
    CPI,
    Board,
    build_firmware,
    find_tool,
    m4_size,
    measure_controller,
    measure_cost,
    missing_tools,
)
from fjr_symbolic.verify import Verdict, VerificationReport

_INDEXES = (("amp", "Amp [rad]", "{:.4f}"), ("e_ss", "e_q [rad]", "{:.4f}"), ("t_s", "t_s [s]", "{:.3f}"),
            ("overshoot_pct", "mu [%]", "{:.3f}"))


def fmt(value: float | None, pattern: str) -> str:
    """A number for a table: ``-`` for None, ``never`` for infinity."""
    if value is None:
        return "-"
    return pattern.format(value) if math.isfinite(value) else "never"


def robot_section(robot: Robot, qd: tuple[float, ...]) -> Section:
    """The robot, its parameters, A1 (7) and the equilibrium (51)."""
    model = build_model(robot)
    if isinstance(robot, UrdfRobotDescription):
        return _urdf_robot_section(robot, model, qd)
    keys = ("link_mass", "link_length", "link_com", "link_inertia", "stiffness", "motor_inertia", "motor_viscous",
            "motor_coulomb", "link_viscous", "link_coulomb", "torque_limit")
    units = ("kg", "m", "m", "kg m^2", "Nm/rad", "kg m^2", "Nm s/rad", "Nm", "Nm s/rad", "Nm", "Nm")
    rows = [[f"{k} [{u}]", *(f"{v:g}" for v in robot.vector(k))] for k, u in zip(keys, units)]
    theta_d = np.array(energy_functions(model)["theta_d"](qd=qd)["theta_d"]).ravel()
    c = robot.gravity_coefficients()
    blocks: list[Block] = [
        Paragraph(f"`{robot.name}` from `{robot.source}`: {robot.n} flexible joints in a vertical plane, "
                  f"gravity {robot.gravity} m/s^2. U_g(q) = -sum_k c_k cos(q_1 + ... + q_k) with "
                  f"c = {np.round(c, 4).tolist()} Nm."),
        table(["field", *(f"joint {i + 1}" for i in range(robot.n))], rows),
        Paragraph(f"Assumption A1 (7): max_q ||J_g(q)|| = {robot.gravity_hessian_bound():.4f} Nm/rad (exact, "
                  f"vertex certificate) < min K_i = {robot.vector('stiffness').min():g} Nm/rad; margin "
                  f"{robot.a1_margin():.3f} Nm/rad. A2 (15): viscous plus smooth Coulomb friction "
                  f"F_c tanh(v / {model.coulomb_width} rad/s) is dissipative. Equilibrium (51) for "
                  f"q_d = {list(qd)} rad: theta_d = {np.round(theta_d, 5).tolist()} rad."),
        Paragraph("M(q), J and the friction of the paper's arm are not in the paper; the built-in values were "
                  "chosen from the hardware class before any closed-loop result was seen (docs/guide/robot-file.md, "
                  "'The built-in robot'). The simulation does not model gear backlash, motor electrical dynamics, "
                  "cogging, spring nonlinearity or communication delays."),
    ]
    sensors = ("exact measurement" if robot.sensors is None else
               f"motor encoders {list(robot.sensors.motor_counts_per_rev)} and link encoders "
               f"{list(robot.sensors.link_counts_per_rev)} counts/rev")
    blocks.append(Paragraph(f"Sensors: {sensors}."))
    return Section("The robot and its assumptions", tuple(blocks))


def _urdf_robot_section(robot: UrdfRobotDescription, model: FJRModel, qd: tuple[float, ...]) -> Section:
    keys = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb",
            "torque_limit")
    units = ("Nm/rad", "kg m^2", "Nm s/rad", "Nm", "Nm s/rad", "Nm", "Nm")
    rows = [[f"{k} [{u}]", *(f"{v:g}" for v in robot.vector(k))] for k, u in zip(keys, units)]
    theta_d = np.array(energy_functions(model)["theta_d"](qd=qd)["theta_d"]).ravel()
    margin = float(robot.vector("stiffness").min() - model.jg_bound)
    blocks: list[Block] = [
        Paragraph(f"`{robot.name}` from `{robot.source}`: the chain {robot.base_link} .. {robot.tip_link} of "
                  f"`{robot.urdf.name}` ({robot.n} flexible joints: {', '.join(robot.joint_names)}; locked at 0: "
                  f"{', '.join(robot.locked_joints) or 'none'}), gravity {list(robot.gravity_vector)} m/s^2 in "
                  f"the base frame. M(q) and U_g(q) from adam (CasADi)."),
        table(["field", *(f"joint {i + 1}" for i in range(robot.n))], rows),
        Paragraph(f"Assumption A1 (7): max_q ||J_g(q)|| <= {model.jg_bound:.4f} Nm/rad (rigorous trigonometric "
                  f"bound; sampled {model.jg_sampled:.4f} Nm/rad) < min K_i = {robot.vector('stiffness').min():g} "
                  f"Nm/rad; margin {margin:.3f} Nm/rad. Equilibrium (51) for q_d = {list(qd)} rad: "
                  f"theta_d = {np.round(theta_d, 5).tolist()} rad."),
    ]
    return Section("The robot and its assumptions", tuple(blocks))


def verify_section(report: VerificationReport, record: Verdict, robot_name: str = "this robot",
                   which: str = "the") -> Section:
    """The proof obligations of section 5 (``fjr verify``) for ``which`` PBC-LSE gains on ``robot_name``,
    and the verdict record the report's C carries."""
    rows = [[o.name, o.equation, o.label, f"{o.max_residual:.3g}" if o.applies else "-",
             ("pass" if o.passed else ("FAIL" if o.required else "not met")) if o.applies else "n/a",
             f"{o.seconds:.2f}"]
            for o in report.obligations]
    verdict = ("All obligations pass." if report.passed else
               f"{len(report.failed)} obligation(s) FAILED:\n" + report.failure_message())
    if report.findings:
        verdict += "\nAssumptions not met (findings, not failures):\n" + report.findings_message()
    if report.scope_note():
        verdict += "\nScope: " + report.scope_note() + "."
    return Section("Verification of the stability proof (fjr verify)", (
        Paragraph(f"Every identity and inequality the proof of PBC-LSE rests on ((4)-(51)), the actuator bound on "
                  f"{{V <= V(0)}}, and the discrete-time controller the firmware runs (equation 'discrete': proxy "
                  f"update, Newton cap, sampled-data loop at the exact zero-order hold, single precision), for "
                  f"`{robot_name}` and {which} PBC-LSE gains (`fjr verify --robot ROBOT --gains GAINS` repeats it); "
                  f"sampled checks use {report.samples} seeded points. {verdict}"),
        table(["obligation", "equation", "method", "max residual", "result", "seconds"], rows),
        Paragraph("The verdict record (fjr codegen, simulate --pil and this report consult it before they write):"),
        Code("\n".join(record.record_lines()))))


def _comparison_tables(metrics: dict[Case, dict]) -> list[Block]:
    blocks: list[Block] = []
    for key, case, joint, title in TABLES:
        if case not in metrics:
            continue
        sim: dict[str, RunMetrics] = metrics[case]
        if joint >= len(next(iter(sim.values())).joints):
            continue
        cols = [c for c in _INDEXES if key is None or c[0] in PAPER_TABLES[key][LAW_ORDER[0]]]
        header = ["law"] + [f"{label} {src}" for _, label, _ in cols for src in (("paper", "sim") if key else ("sim",))]
        rows = []
        for law in LAW_ORDER:
            jm = sim[law].joints[joint]
            row = [law.value]
            for name, _, pattern in cols:
                if key:
                    row.append(fmt(PAPER_TABLES[key][law].get(name), pattern))
                row.append(fmt(getattr(jm, name), pattern))
            rows.append(row)
        blocks.append(table(header, rows, caption=title))
    return blocks


def compare_section(robot: Robot, gains: GainSet, qd: tuple[float, ...]) -> Section:
    """The four laws on both cases beside the paper's Tables 1-3, and the Figs. 2-9 counterparts."""
    results, metrics = run_comparison(robot, gains, lambda case: Scenario(qd=qd, case=case))
    s = Scenario(qd=qd, case=Case.DISTURBANCE)
    blocks: list[Block] = [Paragraph(
        f"The paper's gains, q_d = {list(qd)} rad, {s.duration} s at dt = {s.dt} s with zero-order hold, "
        f"{'exact measurement' if robot.sensors is None else 'quantised encoders and backward-difference velocities'}"
        f" (EGC reads the exact state and model, as the paper assumes), torque limits. Case 2 adds "
        f"a {s.disturbance_label(robot.n)} for t in [{s.disturbance_start}, "
        f"{s.disturbance_start + s.disturbance_duration}) s. Settling band 2 % of the step. 'paper' is the hardware "
        "value of Tables 1-3 (an arm whose M(q), J and friction are unknown), 'sim' this simulation: compare the "
        "ordering, not the digits.")]
    blocks += _comparison_tables(metrics)
    effort = [[law.value, *(f"{metrics[c][law].effort:.2f}" for c in metrics),
               *(f"{max(j.peak_torque for j in metrics[c][law].joints):.2f}" for c in metrics)] for law in LAW_ORDER]
    blocks.append(table(["law", *(f"effort {c.value} [N^2 m^2 s]" for c in metrics),
                         *(f"peak |tau_m| {c.value} [Nm]" for c in metrics)], effort, caption="Control effort"))
    with tempfile.TemporaryDirectory() as tmp:
        for path in write_plots(results, Path(tmp)):
            case, _, signal = path.stem.partition("_")
            caption = ("all four laws, both cases" if path.stem == "comparison" else
                       f"{case.replace('case', 'case ')}: {signal.replace('tau', 'tau_m')}, all four laws "
                       "(counterpart of the paper's Figs. 2-9)")
            blocks.append(Image(f"compare_{path.stem}", path.read_bytes(), caption))
    blocks += ablation_blocks(robot, gains, qd)
    return Section("The paper's comparison in simulation (fjr compare)", tuple(blocks))


def cycle_label(board: Board) -> str:
    """The report's label of the cycle estimate: the CPI range and the clock the estimate assumes (the
    constants of :mod:`fjr_symbolic.target`, not literals)."""
    lo, hi = CPI[board]
    return (f"Cortex-M4F worst tick, cycle estimate (CPI {lo:g}-{hi:g}) / share of 1 kHz at "
            f"{CLOCK_HZ[board] / 1e6:g} MHz")


def target_rows(single: Path, work: Path) -> list[list[str]]:
    """Rows of the cost on the emulated Cortex-M4F (QEMU MPS2-AN386) of the single-precision build."""
    if missing_tools():
        return [["on the emulated Cortex-M4F", f"n/a ({', '.join(missing_tools())} not installed)"]]
    cost = measure_cost(build_firmware(single, work / "m4", Board.CORTEX_M4), campaign_calls=2000)
    lo, hi = cost.tick_share()
    return [["Cortex-M4F (QEMU) instructions per fjr_step, at rest / Newton cap",
             f"{cost.instructions_rest:,} / {cost.instructions_worst:,}"],
            [cycle_label(cost.board),
             f"{cost.cycles()[0]:,.0f}-{cost.cycles()[1]:,.0f} / {100 * lo:.1f}-{100 * hi:.1f} %"],
            ["Cortex-M4F stack, worst path / painted", f"{cost.stack_static} / {cost.stack_painted} bytes"],
            ["Cortex-M4F flash / static RAM (controller + libm, libc, libgcc)",
             f"{cost.controller_flash():,} / {cost.controller_ram()} bytes"]]
def ablation_blocks(robot: Robot, gains: GainSet, qd: tuple[float, ...]) -> list[Block]:
    """``fjr compare --ablation``: PBC at PBC-LSE's proxy gains, PBC-LSE with K_H, rho -> 0, each law at its own."""
    rows = run_ablation(robot, gains, lambda case: Scenario(qd=qd, case=case))
    body = []
    for r in rows:
        j, slow = r.metrics.joints, r.modes[0]
        body.append([r.variant.label, r.case.value, *(f"{x.amp:.4f}" for x in j[:2]),
                     *(f"{x.overshoot_pct:.2f}" for x in j[:2]),
                     f"{mode_name(slow)}: {slow.decay_rate:.3g} 1/s, damping {slow.damping:.3f}"])
    head = ["variant", "case", *(f"Amp{i + 1} [rad]" for i in range(min(2, robot.n))),
            *(f"mu{i + 1} [%]" for i in range(min(2, robot.n))), "slowest mode (linearised, Coulomb removed)"]
    return [Paragraph(
        "Ablation (fjr compare --ablation): what the energy feedback of PBC-LSE buys. PBC-LSE = PBC + "
        "(K_H H - 1) K (q - q_bar) + u, and H, u are of third order at the equilibrium, so the linear modes "
        "do not see K_H or rho: compare PBC-LSE with PBC at the same proxy gains, and PBC-LSE with K_H, rho -> 0."),
        table(head, body, caption="Ablation")]


def codegen_section(robot: Robot, gains: GainSet, qd: tuple[float, ...], stamp: VerdictStamp | None = None,
                    single_stamp: VerdictStamp | None = None, host_cost: bool = True) -> Section:
    """The generated C: files, sizes, Cortex-M4F code size, ns and instructions per fjr_step (the headers carry
    the verdict records ``stamp`` (double) and ``single_stamp`` (the float build))."""
    blocks: list[Block] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        double, single = work / "double", work / "single"
        paths = write_files(generate(robot, gains, CodegenOptions(qd=qd), stamp=stamp), double)
        write_files(generate(robot, gains, CodegenOptions(qd=qd, precision=Precision.SINGLE), stamp=single_stamp),
                    single)
        blocks.append(table(["file", "bytes"], [[p.name, p.stat().st_size] for p in paths],
                            caption="fjr codegen output (double precision)"))
        header = (double / "fjr_controller.h").read_text()
        start = header.find("void fjr_default_params")
        blocks.append(Code(header[start:start + 1200] if start >= 0 else header[:1200]))
        rows = []
        if host_cost and find_tool("gcc"):  # host_cost False: the time and callgrind count are left out
            cost = measure_controller(double, robot, work, reps=11)
            instr = cost["instructions"]
            rows += [["fjr_step median time (gcc -O2, this machine)", f"{cost['median_ns']:.1f} ns"],
                     ["fjr_step instructions (callgrind)", f"{instr:,.0f}" if instr else "n/a (no valgrind)"],
                     ["Newton iterations per tick (mean, step response)", f"{cost['mean_newton_iterations']:.2f}"]]
        for label, d, flags in (("Cortex-M4F .text, single, -O2", single, ("-O2",)),
                                ("Cortex-M4F .text, single, -Os", single, ("-Os",))):
            size = m4_size(d, work, flags)
            rows.append([label, f"{size:,} bytes" if size else "n/a (arm-none-eabi-gcc not installed)"])
        rows += target_rows(single, work)
        blocks.append(table(["measure", "value"], rows, caption="Cost of one control tick"))
    blocks.insert(0, Paragraph(
        "The PBC-LSE controller as C99 for the firmware: the robot's model baked in, the gains as run-time "
        "parameters (struct fjr_params) defaulting to the report's gains, no heap, no I/O, no static mutable "
        "state, Newton (11) bounded by a compile-time cap."))
    return Section("The generated C controller (fjr codegen)", tuple(blocks))


def practitioners_section(robot: Robot, gains: GainSet, qd: tuple[float, ...]) -> Section:
    """Beside what practitioners use: every law with gains in ``gains`` (the paper's four, the practitioners'
    five), both cases, indexes and slowest modes side by side, and what the numbers say in plain words."""
    laws = [spec for name, spec in LAWS.items() if name in gains.tables()]
    cases = (Case.NOMINAL, Case.DISTURBANCE)
    _, metrics = run_comparison(robot, gains, lambda case: Scenario(qd=qd, case=case), cases, laws=laws)
    doc: dict[str, object] = {c.value: {law_name(k): m.to_dict() for k, m in metrics[c].items()} for c in cases}
    doc["modes"] = {s.name: modes_json(law_modes(robot, s, gains.for_law(s.name, robot.n), qd)) for s in laws}
    missing = [name for name in LAWS if name not in gains.tables()]
    blocks: list[Block] = [Paragraph(
        "The laws the paper's introduction names as what an arm owner runs today -- Tomei's PD with constant "
        "gravity compensation (pd_cgc), De Luca, Siciliano and Zollo's PD with on-line gravity compensation "
        "(pd_ogc), Ott et al.'s PD with gravity at the static link position (pd_qbar), Albu-Schaffer et al.'s "
        "joint-torque feedback (torque_fb) -- and the discrete-time LQR on the linearised plant (lqr), beside "
        "the paper's four, on the same robot, set point, cases and sensors, each at the report's gains"
        + (f" (no gains for {', '.join(missing)}: left out)" if missing else "") + ". Each cell lists joint 1 / "
        "joint 2 / ...; the modes are the linearised sampled loop's (local).")]
    blocks += markdown_blocks(side_by_side_markdown(doc))
    if "pbc_lse" in doc["nominal"]:  # type: ignore[operator]
        blocks.append(Paragraph(" ".join(plain_words(doc))))
    return Section("Beside what practitioners use (fjr compare --laws all)", tuple(blocks))
