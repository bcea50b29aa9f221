"""``fjr simulate``: one firmware-rate closed-loop run, its indexes, CSV/JSON/plot.

``--pil BOARD`` runs the controller on an emulated board instead (:mod:`.pil`),
``--reference FILE`` rehearses an identification experiment (:mod:`.rehearse`).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import chosen_law, load_all
from fjr_symbolic.cli.outputs import format_metrics, metrics_json, write_csv, write_json, write_plot
from fjr_symbolic.cli.pil import add_pil_args, run_pil_cli
from fjr_symbolic.cli.rehearse import add_reference_args, run_reference
from fjr_symbolic.cli.scenario import add_scenario_args, scenario_from_args
from fjr_symbolic.sim import Case, Simulator, reads_exact_state


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser("simulate", help=help_of("simulate"),
                       description="Closed loop at a fixed control period with zero-order hold, encoder "
                                   "quantisation, torque saturation and (case 2) a disturbance torque; "
                                   "prints Amp, e_ss, t_s (2 % band), overshoot, peak torque, effort.")
    options.robot(p)
    options.gains(p)
    options.law(p)
    options.law_file(p)
    add_scenario_args(p, tuple(c.value for c in Case))
    options.csv_file(p, "t, q, theta, dq, dtheta, tau per tick (with --reference: the experiment's log)")
    options.json_file(p, "the indexes")
    options.plot_file(p, "q and tau_m against time")
    add_pil_args(p)
    add_reference_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate, print the indexes, write the requested files; returns the exit status."""
    if args.reference:
        return run_reference(args)
    robot, gains, registry = load_all(args)
    law = chosen_law(args, registry)
    law_gains = gains.for_law(law.name, robot.n)
    scenario = scenario_from_args(args, robot, args.case)
    if args.pil:
        return run_pil_cli(args, robot, gains, law, scenario)
    sim = Simulator(robot, law, scenario, backend=args.backend)
    result = sim.run(law_gains)
    metrics = result.metrics()
    sensors = "exact state" if sim.ideal or reads_exact_state(law, scenario) else "encoders"
    print(f"{robot.name}: {law.name}, case {scenario.case.value}, q_d = {list(scenario.qd)} rad, "
          f"{scenario.duration} s at dt = {scenario.dt} s, {sensors}, "
          f"{scenario.substeps_for(law)} RK4 substeps/tick ({sim.load_info.backend.value}"
          f"{', cached' if sim.load_info.cache_hit else ''})")
    print(format_metrics(metrics))
    if args.csv:
        write_csv(result, args.csv)
    if args.json:
        write_json(metrics_json(law, scenario.case, metrics), args.json)
    if args.plot:
        write_plot(result, args.plot)
    bad = ~np.isfinite(result.q).all(axis=0)
    if bad.any():
        print(f"fjr simulate: the closed loop diverged: non-finite state from t = {result.t[np.argmax(bad)]:.4g} s "
              "(indexes are NaN); try a shorter --dt or other gains", file=sys.stderr)
        return 1
    return 0
