"""``fjr verify``: the proof obligations of the stability argument, as a table (and JSON)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fjr_symbolic.cli.common import add_robot_args, load_inputs
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.verify import DEFAULT_SAMPLES, VerifyOptions, verify


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``verify`` subcommand."""
    p = sub.add_parser(
        "verify", help="check every proof obligation of the PBC-LSE stability argument (section 5)",
        description="Check, for the robot and the PBC-LSE gains, every identity and inequality the "
                    "stability proof rests on ((4)-(51)): exactly (SymPy) where the identity is exact, "
                    "by a proof where an argument exists, and numerically at seeded random points. "
                    "Exit status 0 only if all pass.")
    add_robot_args(p)
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON to FILE ('-' for stdout)")
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, metavar="N",
                   help=f"random points per numeric check (default {DEFAULT_SAMPLES})")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random points (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the obligations, print the table, write JSON; 0 if all pass, 1 otherwise."""
    if args.samples < 1:
        raise FJRInputError("<command line>", "--samples", f"must be a positive integer, got {args.samples}")
    if args.seed < 0:
        raise FJRInputError("<command line>", "--seed", f"must be >= 0, got {args.seed}")
    if args.json not in (None, "-"):
        target = Path(args.json)
        if target.is_dir() or not target.resolve().parent.is_dir():
            raise FJRInputError("<command line>", "--json", f"{args.json!r} is a directory or its directory "
                                "does not exist")
    robot, gains = load_inputs(args)
    options = VerifyOptions(samples=args.samples, seed=args.seed)
    report = verify(robot, gains, options)
    # with --json -, stdout carries the JSON alone and the table goes to stderr
    table_out = sys.stderr if args.json == "-" else sys.stdout
    print(f"robot {robot.name} ({robot.source}), PBC-LSE (29) gains from {gains.source}", file=table_out)
    print(report.table(), file=table_out)
    if not report.passed:
        print("\nfailed obligations:", file=sys.stderr)
        print(report.failure_message(), file=sys.stderr)
    if args.json:
        if args.json == "-":
            print(report.to_json())
        else:
            atomic_write(args.json, report.to_json() + "\n", "--json")
    return 0 if report.passed else 1
