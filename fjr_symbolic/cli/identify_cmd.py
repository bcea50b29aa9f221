"""``fjr identify``: logs in, a validated robot file out (with a report, JSON and a torque plot)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.identify import Bound, IdentifyOptions, bound_error, build_regressor, identify, read_log, validate
from fjr_symbolic.identify.report import report_data, report_text, write_torque_plot
from fjr_symbolic.identify.robot_file import check_files, identified_files, output_paths
from fjr_symbolic.robot import UrdfRobotDescription, load_robot


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``identify`` subcommand."""
    p = sub.add_parser("identify", help=help_of("identify"),
                       description="Estimates each link's inertial parameters (planar: mass, first moment, "
                                   "inertia; URDF: mass, first moments, inertia tensor of each moving body), the "
                                   "stiffnesses, motor inertias and frictions from logs (t, q_i, theta_i, [dq_i, "
                                   "dtheta_i,] tau_i) by weighted least squares on the base parameters with "
                                   "physical consistency as constraints (cvxpy); the prior supplies gravity, link "
                                   "lengths or the URDF's geometry, torque limits and sensors. Writes a validated "
                                   "robot file (and, for a URDF prior, a copy of its URDF with the identified "
                                   "inertials beside it).")
    options.robot(p, prior=True)
    options.logs(p, required=True)
    options.out_file(p, "identified robot file to write (TOML; a URDF prior also writes FILE's name with .urdf)")
    options.json_file(p, "the report")
    options.plot_file(p, "measured vs predicted torques")
    p.add_argument("--cutoff", type=float, metavar="HZ", action=options.Checked, check=options.positive_finite(" Hz"),
                   help="derivative filter cut-off [Hz]; default: from the log")
    p.add_argument("--max-condition", type=float, default=IdentifyOptions.max_condition, action=options.Checked,
                   check=lambda v: None if math.isfinite(v) and v > 1 else f"must be > 1, got {v!r}",
                   help="largest accepted condition number of the normalised base regressor (default 50)")
    p.add_argument("--bound", metavar="NAME=LO:HI", action="append", default=[],
                   help="extra bound on a parameter named <field>_<joint> (repeatable; either side may be empty): "
                        "a robot-file field of a joint, e.g. link_com_2=0.1:0.15 [m], link_mass_3=0.5:1.5 [kg], "
                        "link_inertia_2=0.001: (from below only), stiffness_1=20:30, or a lumped parameter of the "
                        "report (link_first_moment_2 = link_mass_2 link_com_2, link_joint_inertia_2 = link_inertia_2 "
                        "+ link_mass_2 link_com_2^2; URDF: link_mx_2, ...)")
    p.add_argument("--name", help="name of the identified robot (default: PRIOR's name + '-identified')")
    p.set_defaults(func=run)


def parse_bound(text: str) -> Bound:
    """``NAME=LO:HI`` -> :class:`Bound` (errors name ``--bound``)."""
    name, sep, rng = text.partition("=")
    lo, sep2, hi = rng.partition(":")
    try:
        lower = float(lo) if lo.strip() else -math.inf
        upper = float(hi) if hi.strip() else math.inf
    except ValueError:
        lower = upper = math.nan
    if not sep or not sep2 or not name.strip() or math.isnan(lower) or math.isnan(upper) or lower > upper:
        raise FJRInputError(CLI, "--bound", f"must be NAME=LO:HI with LO <= HI, got {text!r}")
    return Bound(name.strip(), lower, upper)


def run(args: argparse.Namespace) -> int:
    """Identify, print the report, write the robot file(s) (and JSON, plot); nothing is written on an error."""
    prior = load_robot(args.robot)
    bounds = tuple(parse_bound(b) for b in args.bound)
    prior_files = {Path(args.robot).resolve()}
    if isinstance(prior, UrdfRobotDescription):
        prior_files.add(Path(prior.urdf).resolve())
    for path in output_paths(prior, args.out):
        reason = options.writable_file()(str(path))
        if reason is not None:
            raise FJRInputError(CLI, "--out", reason)
        if path.resolve() in prior_files:
            raise FJRInputError(CLI, "--out", f"{path} is a file of the prior; write the identified robot elsewhere")
    logs = [read_log(path, prior.n) for path in args.log]
    checks = [read_log(path, prior.n) for path in args.validate]
    reg = build_regressor(prior)
    for b in bounds:
        reason = bound_error(b, reg)
        if reason is not None:
            raise FJRInputError(CLI, "--bound", reason)
    opts = IdentifyOptions(cutoff=args.cutoff, max_condition=args.max_condition, bounds=bounds, name=args.name)
    result = identify(prior, logs, opts, reg)
    validation = validate(result, checks, opts, reg) if checks else ()
    text = report_text(result, validation)
    header = (f"identified by fjr identify from {', '.join(args.log)} with the prior {args.robot}\n"
              + "\n".join(text.splitlines()[:1]))
    files = identified_files(result, args.out, validation, args.robot, header)
    # the files must reload to the same robot (validation, A1 included) before anything is written
    err = check_files(result, files)
    if not err <= 1e-10:
        raise RuntimeError(f"the written robot file reproduces the identified base parameters only to {err:.3g}")
    for path, content in files:
        atomic_write(path, content, "--out")
    if args.json:
        atomic_write(args.json, json.dumps(report_data(result, validation), indent=2) + "\n", "--json")
    if args.plot:
        write_torque_plot(list(result.fit_traces) + list(validation), args.plot,
                          ["fit"] * len(result.fit_traces) + ["validation"] * len(validation))
    print(text)
    print("robot file written: " + ", ".join(str(path) for path, _ in reversed(files)))
    return 0
