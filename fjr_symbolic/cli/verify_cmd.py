"""``fjr verify``: the proof obligations of the stability argument, as a table (and JSON)."""

from __future__ import annotations

import argparse
import sys

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import chosen_law, load_all, setpoint
from fjr_symbolic.conditions import Precision, sensors_of
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import ProxyScheme
from fjr_symbolic.progress import stage
from fjr_symbolic.verify import DEFAULT_SAMPLES, DTHETA_MAX, VerifyOptions, verdict, verify

LAW_LABEL = {LawName.PBC_LSE.value: "PBC-LSE (29)", LawName.PBC.value: "PBC (28)"}
"""How the table's first line names the paper's proxy laws (any other law: its name and source)."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``verify`` subcommand."""
    p = sub.add_parser(
        "verify", help=help_of("verify"),
        description="Check, for the robot and the gains, every identity and inequality the "
                    "stability proof rests on ((4)-(51)): exactly (SymPy) where the identity is exact, "
                    "by a proof where an argument exists, and numerically at seeded random points; and "
                    "the discrete-time controller the firmware runs (proxy update, Newton cap, sampled-data "
                    "loop, single precision) at --dt. Any other law (--law, --law-file) gets what applies to "
                    "any law (the plant, the equilibrium at q_d, the discrete-time loop, precision, the "
                    "actuator) and its source's stability condition; what cannot be checked is listed. Exit "
                    "status 0 only if every required obligation passes; an assumption that does not hold "
                    "(A3 (44), the actuator bound) is reported as a finding. The verdict is recorded (robot, "
                    "gains and law file SHA-256, law, dt, precision, sensors) for fjr codegen, simulate --pil "
                    "and report, which refuse gains it rejects.")
    options.robot(p)
    options.gains(p)
    options.law(p, what="the law verified (pbc_lse and pbc: the whole proof)")
    options.law_file(p)
    options.dt(p, what="control period of the discrete-time obligations")
    p.add_argument("--newton-max-iter", type=int, default=None, metavar="N", action=options.Checked,
                   check=options.at_least(1), help="Newton (11) iteration cap (default: the gains file's "
                                                   "newton_max_iter)")
    p.add_argument("--dtheta-max", type=float, default=DTHETA_MAX, metavar="W", action=options.Checked,
                   check=options.positive_finite(" rad/s"),
                   help=f"largest motor speed the Newton cap must cover [rad/s] (default {DTHETA_MAX:g})")
    options.scheme(p)
    options.qd(p)
    options.precision(p)
    options.ideal(p)
    options.json_file(p, "the report", stdout=True)
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, metavar="N", action=options.Checked,
                   check=options.at_least(1), help=f"random points per numeric check (default {DEFAULT_SAMPLES})")
    options.seed(p, of="the random points")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the obligations, print the table, write JSON; 0 if all required ones pass, 1 otherwise."""
    robot, gains, registry = load_all(args)
    law = chosen_law(args, registry)
    qd = setpoint(args, robot.n)
    sensors = sensors_of(robot, args.ideal)
    opts = VerifyOptions(samples=args.samples, seed=args.seed, law_name=law, scheme=ProxyScheme(args.scheme),
                         dt=args.dt, newton_max_iter=args.newton_max_iter, dtheta_max=args.dtheta_max,
                         qd=qd, precision=Precision(args.precision), sensors=sensors)
    with stage(f"checking the obligations of {law.name} on {robot.name} ({args.samples} samples per numeric check)"):
        report = verify(robot, gains, opts)
    # the record every command that needs it reads (fjr codegen, simulate --pil, report): the same answer
    record = verdict(robot, gains, law=law, dt=args.dt, precision=args.precision, sensors=sensors,
                     scheme=args.scheme, qd=qd, samples=args.samples, seed=args.seed,
                     newton_max_iter=args.newton_max_iter, dtheta_max=args.dtheta_max, report=report)
    # with --json -, stdout carries the JSON alone and the table goes to stderr
    table_out = sys.stderr if args.json == "-" else sys.stdout
    print(f"robot {robot.name} ({robot.source}), {LAW_LABEL.get(law.name, law.label)} gains from "
          f"{getattr(gains.for_law(law.name), 'source', gains.source)}, dt {opts.dt:g} s, "
          f"{opts.scheme.value} proxy, {opts.precision.value} precision, sensors {sensors.value}", file=table_out)
    print(report.table(), file=table_out)
    print(f"verdict: {record.result}; robot file SHA-256 {record.robot_sha256}, gains file SHA-256 "
          f"{record.gains_sha256} (the record fjr codegen, simulate --pil and report consult)", file=table_out)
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
