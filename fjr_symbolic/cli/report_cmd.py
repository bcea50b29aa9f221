"""``fjr report``: run the whole workflow on a robot and write ``DIR/index.html`` and ``DIR/report.md``."""

from __future__ import annotations

import argparse
from pathlib import Path

from fjr_symbolic.cli.common import add_robot_args, default_setpoint, load_inputs, parse_vector, report_backend
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.report import ReportInputs, build_report
from fjr_symbolic.tune import load_study


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = sub.add_parser("report", help="run the whole workflow and write an HTML + Markdown report",
                       description="Robot and assumptions, the proof obligations, the paper's comparison, "
                                   "the gain tuning and the generated C, with timings, into DIR/index.html "
                                   "(self-contained) and DIR/report.md.")
    add_robot_args(p)
    p.add_argument("--study", metavar="FILE",
                   help="tuning study (TOML); default: the shipped study (tuning/paper_2dof.toml)")
    p.add_argument("--out", metavar="DIR", default="report", help="output directory (default: report)")
    p.add_argument("--budget", type=int, help="tuning budget (overrides the study's; a quick look: --budget 30)")
    p.add_argument("--qd", metavar="Q1,Q2,...", help="set point q_d [rad]; default 0.6,0.5 (the paper's)")
    p.add_argument("--log", metavar="FILE", action="append", default=[],
                   help="experiment log (repeatable): identify the robot first (--robot is then the prior)")
    p.add_argument("--validate", metavar="FILE", action="append", default=[],
                   help="validation log of the identification (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the report; returns the exit status."""
    robot, gains = load_inputs(args)
    qd = parse_vector(args.qd, robot.n, "--qd", default_setpoint(robot.n))
    study = load_study(args.study)
    if args.budget is not None:
        if args.budget < 1:
            raise FJRInputError("<command line>", "--budget", f"must be >= 1, got {args.budget}")
        study = study.with_overrides(budget=args.budget)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise FJRInputError("<command line>", "--out", f"{out} exists and is not a directory")
    if args.validate and not args.log:
        raise FJRInputError("<command line>", "--validate", "needs at least one --log")
    report_backend()
    page, md = build_report(ReportInputs(robot=robot, gains=gains, study=study, qd=qd, out_dir=out,
                                         logs=tuple(args.log), validation_logs=tuple(args.validate)))
    print(f"report written: {page.resolve()}\n               {md.resolve()}")
    return 0
