"""``fjr compare``: the paper's experiment (section 5) in simulation, beside Tables 1-3 and beside what
practitioners use.

Runs the paper's four laws (``--laws``: any list of laws, ``all`` for every built-in law and every
``--law-file``) on the same robot, set point and case(s), prints the paper's hardware numbers
beside the simulated ones, every law's indexes and slowest modes side by side, and writes the
counterparts of the paper's Figs. 2-9 (q1, q2, tau_m1, tau_m2 for both cases, every law on one
axis each, q_d marked).
The paper's numbers come from hardware whose M(q), J and friction are unknown: the
simulation is compared for the ordering and the qualitative picture, not the digits.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import load_all
from fjr_symbolic.cli.outputs import write_json
from fjr_symbolic.cli.pil import add_pil_args, compare_pil
from fjr_symbolic.cli.scenario import add_scenario_args, report_backend, scenario_from_args
from fjr_symbolic.gains import PAPER_LAWS
from fjr_symbolic.laws import law_name
from fjr_symbolic.sim import (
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
    plain_words,
    run_ablation,
    run_comparison,
    side_by_side_markdown,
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
    options.laws(p, "the laws compared")
    options.law_file(p)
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
    robot, gains, registry = load_all(args)
    laws = registry.select(args.laws)
    cases = [Case.NOMINAL, Case.DISTURBANCE] if args.case == "all" else [Case(args.case)]
    report_backend(args.backend)
    results, metrics = run_comparison(robot, gains, lambda case: scenario_from_args(args, robot, case.value),
                                      cases, backend=args.backend, laws=laws)
    s0 = scenario_from_args(args, robot, cases[0].value)
    print(f"{robot.name}: q_d = {list(s0.qd)} rad, {s0.duration} s at dt = {s0.dt} s, "
          f"{'exact state' if args.ideal or robot.sensors is None else 'encoders (EGC: exact state and model)'}; "
          f"disturbance {s0.disturbance_label(robot.n)} for t in "
          f"[{s0.disturbance_start}, {s0.disturbance_start + s0.disturbance_duration}) s; settling band 2 %")
    print(format_tables(metrics))
    if orderings(metrics):
        print(format_orderings(metrics))
    if len(cases) == 2:
        print(format_changes(table3_changes(metrics), s0.with_(case=Case.DISTURBANCE).disturbance_label(robot.n)))
    law_modes_by = {spec.name: law_modes(robot, spec, gains.for_law(spec.name, robot.n), s0.qd, s0.dt)
                    for spec in laws}
    print("Slowest modes of each law's sampled loop, linearised at its equilibrium (local: sat = identity there, "
          "viscous friction only, exact state; Coulomb and Stribeck terms and the encoders are not in these figures):")
    print(modes_table(law_modes_by, count=4))
    doc: dict[str, object] = {case.value: {law_name(law): m.to_dict() for law, m in metrics[case].items()}
                              for case in cases}
    doc["modes"] = {law: modes_json(ms) for law, ms in law_modes_by.items()}
    if any(spec.name not in {x.value for x in PAPER_LAWS} for spec in laws):
        print("\nBeside what practitioners use: every law's indexes (joint 1 / joint 2 / ...) and slowest modes")
        print(side_by_side_markdown(doc))
        print("\n".join(plain_words(doc)) if "pbc_lse" in metrics[cases[0]] else "")
    rows = []
    paper_four = all(gains.tables().get(x.value) is not None for x in PAPER_LAWS)
    if (args.ablation or args.json) and paper_four:
        rows = run_ablation(robot, gains, lambda case: scenario_from_args(args, robot, case.value), cases,
                            backend=args.backend)
        print("\nAblation: what the energy feedback buys (same robot, set point and cases)")
        print(format_ablation(rows))
    pil = compare_pil(args, robot, gains, {c: scenario_from_args(args, robot, c.value) for c in cases}, laws) \
        if args.pil else None
    if args.json:
        doc["laws"] = {spec.name: {"title": spec.title, "equation": spec.equation} for spec in laws}
        doc["setup"] = {"robot": robot.name, "qd": list(s0.qd), "duration": s0.duration, "dt": s0.dt,
                        "sensors": "exact state" if args.ideal or robot.sensors is None else "encoders",
                        "disturbance": s0.with_(case=Case.DISTURBANCE).disturbance_label(robot.n),
                        "gains": args.gains or "default: the paper's gains and the practitioners' starting gains"}
        doc["orderings"] = orderings(metrics)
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
