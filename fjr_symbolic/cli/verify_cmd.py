"""``fjr verify``: the proof obligations of the stability argument, as a table (and JSON)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fjr_symbolic.cli.common import add_robot_args, default_setpoint, load_inputs, parse_vector
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws.common import ProxyScheme
from fjr_symbolic.verify import DEFAULT_SAMPLES, DTHETA_MAX, VerifyOptions, verify

LAW_LABEL = {LawName.PBC_LSE: "PBC-LSE (29)", LawName.PBC: "PBC (28)"}


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``verify`` subcommand."""
    p = sub.add_parser(
        "verify", help="check every proof obligation of the PBC-LSE stability argument (section 5)",
        description="Check, for the robot and the gains, every identity and inequality the "
                    "stability proof rests on ((4)-(51)): exactly (SymPy) where the identity is exact, "
                    "by a proof where an argument exists, and numerically at seeded random points; and "
                    "the discrete-time controller the firmware runs (proxy update, Newton cap, sampled-data "
                    "loop, single precision) at --dt. Exit status 0 only if every required obligation "
                    "passes; an assumption that does not hold (A3 (44)) is reported as a finding.")
    add_robot_args(p)
    p.add_argument("--law", choices=[x.value for x in (LawName.PBC_LSE, LawName.PBC)], default=LawName.PBC_LSE.value,
                   help="the law whose proof is checked (default pbc_lse); pbc runs every obligation that applies")
    p.add_argument("--dt", type=float, default=None, metavar="DT",
                   help=f"control period of the discrete-time obligations [s] (default {CONTROL_PERIOD:g})")
    p.add_argument("--newton-max-iter", type=int, default=None, metavar="N",
                   help="Newton (11) iteration cap (default: the gains file's newton_max_iter)")
    p.add_argument("--dtheta-max", type=float, default=DTHETA_MAX, metavar="W",
                   help=f"largest motor speed the Newton cap must cover [rad/s] (default {DTHETA_MAX:g})")
    p.add_argument("--scheme", choices=[x.value for x in ProxyScheme], default=ProxyScheme.EXPLICIT.value,
                   help="proxy discretisation the firmware runs (default explicit)")
    p.add_argument("--qd", metavar="Q1,Q2,...", help="set point [rad] of the sampled-data loop and of the step "
                   "for A3 (default: the paper's 0.6,0.5, then -0.1 rad per joint)")
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON to FILE ('-' for stdout)")
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, metavar="N",
                   help=f"random points per numeric check (default {DEFAULT_SAMPLES})")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random points (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the obligations, print the table, write JSON; 0 if all required ones pass, 1 otherwise."""
    if args.samples < 1:
        raise FJRInputError("<command line>", "--samples", f"must be a positive integer, got {args.samples}")
    if args.seed < 0:
        raise FJRInputError("<command line>", "--seed", f"must be >= 0, got {args.seed}")
    if args.json not in (None, "-"):
        target = Path(args.json)
        if target.is_dir() or not target.resolve().parent.is_dir():
            raise FJRInputError("<command line>", "--json", f"{args.json!r} is a directory or its directory "
                                "does not exist")
    for name, value in (("--dt", args.dt), ("--dtheta-max", args.dtheta_max)):
        if value is not None and not (value > 0 and value < float("inf")):
            raise FJRInputError("<command line>", name, f"must be a finite number > 0, got {value}")
    if args.newton_max_iter is not None and args.newton_max_iter < 1:
        raise FJRInputError("<command line>", "--newton-max-iter", f"must be >= 1, got {args.newton_max_iter}")
    robot, gains = load_inputs(args)
    law = LawName(args.law)
    qd = parse_vector(args.qd, robot.n, "--qd", default_setpoint(robot.n))
    options = VerifyOptions(samples=args.samples, seed=args.seed, law_name=law, scheme=ProxyScheme(args.scheme),
                            dt=args.dt if args.dt is not None else CONTROL_PERIOD,
                            newton_max_iter=args.newton_max_iter, dtheta_max=args.dtheta_max, qd=qd)
    report = verify(robot, gains, options)
    # with --json -, stdout carries the JSON alone and the table goes to stderr
    table_out = sys.stderr if args.json == "-" else sys.stdout
    print(f"robot {robot.name} ({robot.source}), {LAW_LABEL[law]} gains from {gains.source}, dt {options.dt:g} s, "
          f"{options.scheme.value} proxy", file=table_out)
    print(report.table(), file=table_out)
    if report.findings:
        print("\nassumptions not met (findings, not failures):", file=sys.stderr)
        print(report.findings_message(), file=sys.stderr)
    if not report.passed:
        print("\nfailed obligations:", file=sys.stderr)
        print(report.failure_message(), file=sys.stderr)
    if args.json:
        if args.json == "-":
            print(report.to_json())
        else:
            atomic_write(args.json, report.to_json() + "\n", "--json")
    return 0 if report.passed else 1
