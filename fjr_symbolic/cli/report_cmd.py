"""``fjr report``: run the whole workflow on a robot and write ``DIR/index.html`` and ``DIR/report.md``.

With ``--log`` the robot given is the prior: the report identifies the arm first and runs every
later stage on the identified robot -- the study (generated for it unless ``--study``), the
tuning, the proof obligations of the tuned gains, the Monte-Carlo, the generated C and, when
QEMU and the Cortex-M toolchain are there, processor in the loop
(:func:`fjr_symbolic.report.build_report`).  Exit status 0, or 1 when the tuned gains fail a
required proof obligation or the generated C does not compile (the report is written either way).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import parse_vector
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.cli.scenario import report_backend
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import load_gains
from fjr_symbolic.report import ReportInputs, build_report
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import load_study


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = sub.add_parser("report", help=help_of("report"),
                       description="With --log: identify the arm (--robot is the prior), then on the identified "
                                   "robot: the study (generated for it unless --study), the gain tuning, the proof "
                                   "obligations of the tuned gains, their robustness, the generated C and processor "
                                   "in the loop; for the built-in robot also the paper's comparison. Written, with "
                                   "timings, into DIR/index.html (self-contained) and DIR/report.md.")
    options.robot(p)
    options.gains(p)
    options.study(p)
    options.out_dir(p, "index.html, report.md, their figures and the files the stages write", default="report")
    options.budget(p)
    options.qd(p)
    options.logs(p)
    options.allow_unverified(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the report; 0, or 1 when the tuned gains fail a required proof obligation."""
    robot = load_robot(args.robot)
    gains = load_gains(args.gains) if args.gains else None
    qd = parse_vector(args.qd, robot.n, "--qd", ()) if args.qd is not None else None
    if args.study:
        load_study(args.study)  # a bad study file is refused before any work
    if args.validate and not args.log:
        raise FJRInputError(CLI, "--validate", "needs at least one --log")
    report_backend()
    page, md, problems = build_report(ReportInputs(robot=robot, out_dir=Path(args.out), gains=gains, study=args.study,
                                                   qd=qd, budget=args.budget, logs=tuple(args.log),
                                                   validation_logs=tuple(args.validate),
                                                   allow_unverified=args.allow_unverified))
    print(f"report written: {page.resolve()}\n               {md.resolve()}")
    for problem in problems:
        print(f"fjr report: {problem}", file=sys.stderr)
    if problems:
        return 1
    return 0
