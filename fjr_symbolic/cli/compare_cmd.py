"""``fjr compare``: the paper's experiment (section 5) in simulation, beside Tables 1-3.

Runs the four laws on the same robot, set point and case(s), prints the paper's hardware
numbers beside the simulated ones and writes the counterparts of the paper's Figs. 2-9
(q1, q2, tau_m1, tau_m2 for both cases, all four laws on one axis each, q_d marked).
The paper's numbers come from hardware whose M(q), J and friction are unknown: the
simulation is compared for the ordering and the qualitative picture, not the digits.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import load_inputs
from fjr_symbolic.cli.outputs import write_json
from fjr_symbolic.cli.pil import add_pil_args, compare_pil
from fjr_symbolic.cli.scenario import add_scenario_args, report_backend, scenario_from_args
from fjr_symbolic.sim import (
    LAW_ORDER,
    Case,
    ablation_json,
    format_ablation,
    format_changes,
    format_orderings,
    format_tables,
    law_modes,
    modes_json,
    modes_table,
    orderings,
    run_ablation,
    run_comparison,
    table3_changes,
    write_plots,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` subcommand."""
    p = sub.add_parser("compare", help=help_of("compare"),
                       description="Reproduce the paper's experiment (section 5) in simulation: the four laws, "
                                   "case 1 (nominal) and/or case 2 (disturbance), the paper's hardware numbers "
                                   "beside the simulated ones; plots are the counterparts of Figs. 2-9.")
    options.robot(p)
    options.gains(p)
    add_scenario_args(p, ("all", Case.NOMINAL.value, Case.DISTURBANCE.value))
    options.json_file(p, '{"nominal": {law: {"joints": [...]}}, "disturbance": ..., "modes": {law: [{"name", '
                         '"rate", "damping"}]}, "ablation": [{"label", "law", "case", "gains", "joints", "modes"}]} '
                         "(runs the ablation)")
    p.add_argument("--ablation", action="store_true",
                   help="also run PBC at PBC-LSE's proxy gains and PBC-LSE with K_H, rho -> 0 beside each law at "
                        "its own gains, with their modes (what the energy feedback buys)")
    p.add_argument("--plots", metavar="DIR", action=options.Checked, check=options.not_a_file,
                   help="write the Fig. 2-9 counterparts (PNG) to DIR")
    add_pil_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the comparison, print the tables, write JSON/plots; returns the exit status."""
    robot, gains = load_inputs(args)
    cases = [Case.NOMINAL, Case.DISTURBANCE] if args.case == "all" else [Case(args.case)]
    report_backend(args.backend)
    results, metrics = run_comparison(robot, gains, lambda case: scenario_from_args(args, robot, case.value),
                                      cases, backend=args.backend)
    s0 = scenario_from_args(args, robot, cases[0].value)
    print(f"{robot.name}: q_d = {list(s0.qd)} rad, {s0.duration} s at dt = {s0.dt} s, "
          f"{'exact state' if args.ideal or robot.sensors is None else 'encoders (EGC: exact state and model)'}; "
          f"disturbance {s0.disturbance_label(robot.n)} for t in "
          f"[{s0.disturbance_start}, {s0.disturbance_start + s0.disturbance_duration}) s; settling band 2 %")
    print(format_tables(metrics))
    print(format_orderings(metrics))
    if len(cases) == 2:
        print(format_changes(table3_changes(metrics), s0.with_(case=Case.DISTURBANCE).disturbance_label(robot.n)))
    law_modes_by = {law: law_modes(robot, law, gains.for_law(law, robot.n), s0.qd, s0.dt) for law in LAW_ORDER}
    print("Slowest modes of each law's sampled loop, linearised at its equilibrium (local: sat = identity there, "
          "viscous friction only, exact state; Coulomb and Stribeck terms and the encoders are not in these figures):")
    print(modes_table({law.value: ms for law, ms in law_modes_by.items()}, count=4))
    rows = []
    if args.ablation or args.json:
        rows = run_ablation(robot, gains, lambda case: scenario_from_args(args, robot, case.value), cases,
                            backend=args.backend)
        print("\nAblation: what the energy feedback buys (same robot, set point and cases)")
        print(format_ablation(rows))
    pil = compare_pil(args, robot, gains, {c: scenario_from_args(args, robot, c.value) for c in cases}) \
        if args.pil else None
    if args.json:
        doc: dict[str, object] = {case.value: {law.value: metrics[case][law].to_dict() for law in LAW_ORDER}
                                  for case in cases}
        doc["orderings"] = orderings(metrics)
        doc["modes"] = {law.value: modes_json(ms) for law, ms in law_modes_by.items()}
        doc["ablation"] = ablation_json(rows)
        if pil is not None:
            doc["pil"] = pil
        write_json(doc, args.json)
    if args.plots:
        paths = write_plots(results, Path(args.plots))
        print(f"wrote {len(paths)} plots to {args.plots}")
    if pil is not None and not all(r["matches"] for per_case in pil.values() for r in per_case.values()):
        print("fjr compare: a PIL run left the host simulation by more than the tolerance", file=sys.stderr)
        return 1
    return 0
