"""``fjr report``: run the whole workflow on a robot and write ``DIR/index.html`` and ``DIR/report.md``."""

from __future__ import annotations

import argparse
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import load_inputs, setpoint
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.cli.scenario import report_backend
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.report import ReportInputs, build_report
from fjr_symbolic.tune import load_study


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = sub.add_parser("report", help=help_of("report"),
                       description="Robot and assumptions, the proof obligations, the paper's comparison, "
                                   "the gain tuning and the generated C, with timings, into DIR/index.html "
                                   "(self-contained) and DIR/report.md.")
    options.robot(p)
    options.gains(p)
    options.study(p)
    options.out_dir(p, "index.html, report.md and their figures", default="report")
    options.budget(p)
    options.qd(p)
    options.logs(p)
    options.allow_unverified(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the report; returns the exit status."""
    robot, gains = load_inputs(args)
    qd = setpoint(args, robot.n)
    study = load_study(args.study)
    if args.budget is not None:
        study = study.with_overrides(budget=args.budget)
    out = Path(args.out)
    if args.validate and not args.log:
        raise FJRInputError(CLI, "--validate", "needs at least one --log")
    report_backend()
    page, md = build_report(ReportInputs(robot=robot, gains=gains, study=study, qd=qd, out_dir=out,
                                         logs=tuple(args.log), validation_logs=tuple(args.validate),
                                         allow_unverified=args.allow_unverified))
    print(f"report written: {page.resolve()}\n               {md.resolve()}")
    return 0
