"""``fjr study init``: write a commented tuning study for a robot (:func:`fjr_symbolic.tune.initial_study`).

``fjr tune``, ``fjr robustness`` and ``fjr report`` write the same study themselves when a robot
other than the built-in one comes without ``--study``; ``fjr study init`` writes it to a file of
the user's choosing, to read and edit before tuning.
"""

from __future__ import annotations

import argparse

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import budget_line, initial_study, load_study, write_study


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``study`` subcommand and its ``init`` subcommand."""
    p = sub.add_parser("study", help=help_of("study"),
                       description="Tuning studies. 'fjr study init --robot FILE --out STUDY.toml' writes a "
                                   "commented study for the robot (any number of joints); 'fjr study init --help' "
                                   "lists its options.")
    studies = p.add_subparsers(dest="study_command", metavar="STUDY_COMMAND")
    studies.required = True
    init = studies.add_parser("init", help="write a commented tuning study for a robot",
                              description="Writes a study for the robot: n joints, search bounds scaled from "
                                          "the shipped study by each joint's stiffness, inertia and torque limit, "
                                          "a set point the torque limits hold against gravity, a nominal and a "
                                          "disturbance scenario, the shipped uncertainty, held-out robots, "
                                          "objective and optimiser. The file is commented and every field may be "
                                          "edited.")
    options.robot(init)
    options.law(init, what="law whose gains the study tunes")
    options.out_file(init, "study file to write (TOML)")
    init.set_defaults(func=run_init)


def run_init(args: argparse.Namespace) -> int:
    """Write the study, read it back (it must parse to the same study) and say what it holds."""
    robot = load_robot(args.robot)
    study = initial_study(robot, args.law or args.law_default, source=args.out)
    path = write_study(study, robot, args.out, robot.source)
    back = load_study(path)
    sc = back.scenarios[0]
    print(f"study written to {path}: {back.law.name} on {robot.name} ({robot.n} joints), "
          f"{back.dimension} tuned gains, set point {list(sc.qd)} rad, {len(back.scenarios)} scenarios of "
          f"{back.duration:g} s, {back.uncertainty.tuning_robots} tuning and {back.uncertainty.held_out_robots} "
          "held-out robots")
    print(budget_line(back))
    return 0
