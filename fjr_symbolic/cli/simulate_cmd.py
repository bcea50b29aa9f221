"""``fjr simulate``: one firmware-rate closed-loop run, its indexes, CSV/JSON/plot."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from fjr_symbolic.cli.common import add_robot_args, default_setpoint, load_inputs, parse_vector, writable_output
from fjr_symbolic.cli.excitation_cmd import add_reference_args, run_reference
from fjr_symbolic.cli.pil_cmd import add_pil_args, run_pil_cli
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws.common import ProxyScheme
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim import Backend, Case, Disturbance, Scenario, SimResult, Simulator

CLI = "<command line>"


def add_scenario_args(p: argparse.ArgumentParser, case_choices: tuple[str, ...]) -> None:
    """Options shared by ``simulate`` and ``compare``."""
    p.add_argument("--case", choices=case_choices, default=case_choices[0],
                   help="nominal step or step with the disturbance (see --disturbance)")
    p.add_argument("--qd", metavar="Q1,Q2,...", help="set point [rad]; default 0.6,0.5 (the paper's)")
    p.add_argument("--q0", metavar="Q1,Q2,...", help="initial link and motor position [rad]; default 0")
    p.add_argument("--duration", type=float, default=4.0, help="simulated time [s] (default 4)")
    p.add_argument("--dt", type=float, default=CONTROL_PERIOD, help=f"control period [s] (default {CONTROL_PERIOD:g})")
    p.add_argument("--ideal", action="store_true", help="exact state measurement (no encoder model)")
    p.add_argument("--scheme", choices=[s.value for s in ProxyScheme], default=ProxyScheme.EXPLICIT.value,
                   help="proxy discretisation (PBC, PBC-LSE): explicit (25) or implicit backward Euler")
    p.add_argument("--velocity-filter", type=float, default=None, metavar="SECONDS",
                   help="time constant of the low-pass on differenced velocities [s] (default: the robot file's "
                        "[sensors] velocity_filter, 0 if absent)")
    p.add_argument("--disturbance", choices=[d.value for d in Disturbance], default=Disturbance.JOINT.value,
                   help="disturbance case: a torque on the last joint (joint, the default: it reproduces the "
                        "paper's Table 3 changes of joint 1 better, see the README) or a push on the end of the "
                        "last link, J^T F (force)")
    p.add_argument("--disturbance-force", metavar="FX,FY", default=None,
                   help="force kind: the push [N], x horizontal, y up (default 5,0)")
    p.add_argument("--disturbance-torque", type=float, default=1.0, metavar="NM",
                   help="joint kind: torque on the last joint [Nm] (default 1.0)")
    p.add_argument("--backend", choices=[b.value for b in Backend], default=Backend.AUTO.value,
                   help="compiled C (cached) or CasADi's interpreter; auto = compiled if a C compiler exists")


def scenario_from_args(args: argparse.Namespace, robot: Robot, case: str) -> Scenario:
    """The :class:`Scenario` the options describe (errors name the option)."""
    n = robot.n
    qd = parse_vector(args.qd, n, "--qd", default_setpoint(n))
    q0 = parse_vector(args.q0, n, "--q0", tuple([0.0] * n)) if args.q0 is not None else None
    for flag, value in (("--duration", args.duration), ("--dt", args.dt)):
        if not math.isfinite(value) or value <= 0:
            raise FJRInputError(CLI, flag, f"must be a finite number > 0 s, got {value!r}")
    if args.velocity_filter is not None and (not math.isfinite(args.velocity_filter) or args.velocity_filter < 0):
        raise FJRInputError(CLI, "--velocity-filter", f"must be >= 0 s, got {args.velocity_filter!r}")
    force = parse_vector(args.disturbance_force, 2, "--disturbance-force", (5.0, 0.0))
    return Scenario(qd=qd, q0=q0, case=Case(case), duration=args.duration, dt=args.dt, ideal_sensors=args.ideal,
                    scheme=ProxyScheme(args.scheme), velocity_filter=args.velocity_filter,
                    disturbance=Disturbance(args.disturbance), disturbance_force=force,
                    disturbance_torque=args.disturbance_torque, source=CLI)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser("simulate", help="simulate one law at the firmware rate and print the paper's indexes",
                       description="Closed loop at a fixed control period with zero-order hold, encoder "
                                   "quantisation, torque saturation and (case 2) a disturbance torque; "
                                   "prints Amp, e_ss, t_s (2 % band), overshoot, peak torque, effort.")
    add_robot_args(p)
    p.add_argument("--law", choices=[law.value for law in LawName], default=LawName.PBC_LSE.value,
                   help="control law (default pbc_lse)")
    add_scenario_args(p, tuple(c.value for c in Case))
    p.add_argument("--csv", metavar="FILE", help="write t, q, theta, dq, dtheta, tau per tick")
    p.add_argument("--json", metavar="FILE", help="write the indexes as JSON")
    p.add_argument("--plot", metavar="FILE", help="write a plot of q and tau_m (PNG, PDF or SVG)")
    add_pil_args(p)
    add_reference_args(p)
    p.set_defaults(func=run)


def metrics_json(law: LawName, case: Case, metrics: RunMetrics) -> dict[str, object]:
    """``{"law", "case", "joints": [...], "effort", "saturated_fraction"}``."""
    return {"law": law.value, "case": case.value, **metrics.to_dict()}


def format_metrics(metrics: RunMetrics) -> str:
    """A small text table of the indexes."""
    lines = ["joint       Amp [rad]    e_ss [rad]    t_s [s]   overshoot [%]   peak |tau| [Nm]"]
    for i, j in enumerate(metrics.joints, start=1):
        ts = f"{j.t_s:9.3f}" if math.isfinite(j.t_s) else "    never"
        lines.append(f"{i:5d}   {j.amp:11.4f}   {j.e_ss:11.5f}   {ts}   {j.overshoot_pct:13.3f}   "
                     f"{j.peak_torque:15.3f}")
    lines.append(f"effort int tau^T tau dt = {metrics.effort:.4g} Nm^2 s, "
                 f"torque saturated in {100 * metrics.saturated_fraction:.2f} % of the periods")
    return "\n".join(lines)


def write_csv(result: SimResult, path: str | Path) -> None:
    """One row per control tick, t = 0 included (true states, applied torque)."""
    np.savetxt(path, result.table(), delimiter=",", header=result.csv_header(), comments="", fmt="%.10g")


def write_plot(result: SimResult, path: str | Path) -> None:
    """q_i with q_d marked, and tau_m,i, against time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = result.q.shape[0]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(n):
        line, = axes[0].plot(result.t, result.q[i], label=f"q{i + 1}")
        axes[0].axhline(result.qd[i], color=line.get_color(), ls="--", lw=0.8)
        axes[1].step(result.t, result.tau[i], where="post", lw=0.8, label=f"tau_m{i + 1}")
    axes[0].set_ylabel("link position [rad]")
    axes[1].set_ylabel("motor torque [Nm]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{result.law.value}, {result.scenario.case.value} (dashed: q_d)")
    for ax in axes:
        ax.legend(loc="best")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Simulate, print the indexes, write the requested files; returns the exit status."""
    if args.reference:
        return run_reference(args)
    robot, gains = load_inputs(args)
    law = LawName(args.law)
    law_gains = gains.for_law(law, robot.n)
    scenario = scenario_from_args(args, robot, args.case)
    for path, flag in ((args.csv, "--csv"), (args.json, "--json"), (args.plot, "--plot")):
        writable_output(path, flag)
    if getattr(args, "pil", None):
        return run_pil_cli(args, robot, gains, law, scenario)
    sim = Simulator(robot, law, scenario, backend=args.backend)
    result = sim.run(law_gains)
    metrics = result.metrics()
    sensors = ("exact state" if sim.ideal or (law is LawName.EGC and scenario.egc_exact_state)
               else "encoders")
    print(f"{robot.name}: {law.value}, case {scenario.case.value}, q_d = {list(scenario.qd)} rad, "
          f"{scenario.duration} s at dt = {scenario.dt} s, {sensors}, "
          f"{scenario.substeps_for(law)} RK4 substeps/tick ({sim.load_info.backend.value}"
          f"{', cached' if sim.load_info.cache_hit else ''})")
    print(format_metrics(metrics))
    if args.csv:
        write_csv(result, args.csv)
    if args.json:
        Path(args.json).write_text(json.dumps(metrics_json(law, scenario.case, metrics), indent=2) + "\n")
    if args.plot:
        write_plot(result, args.plot)
    bad = ~np.isfinite(result.q).all(axis=0)
    if bad.any():
        print(f"fjr simulate: the closed loop diverged: non-finite state from t = {result.t[np.argmax(bad)]:.4g} s "
              "(indexes are NaN); try a shorter --dt or other gains", file=sys.stderr)
        return 1
    return 0
