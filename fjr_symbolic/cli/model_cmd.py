"""``fjr model``: the robot summary; with ``--against B`` the comparison of the robot with robot file B
(:func:`fjr_symbolic.model.compare.compare_robots`), also as JSON with ``--json``."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import setpoint
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.energy import energy_functions
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.functions import named_function
from fjr_symbolic.model import DEFAULT_SAMPLES, DEFAULT_SEED, build_model, compare_robots
from fjr_symbolic.robot import Robot, RobotDescription, load_robot


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``model`` subcommand."""
    p = sub.add_parser("model", help=help_of("model"),
                       description="Print n, M(q) and g(q) at q = 0 and at q_d, the A1 margin and the "
                                   "equilibrium motor position theta_d (51) for q_d. With --against B: how far the "
                                   "robot is from robot file B (max relative error of M(q), g(q) over sampled q; "
                                   "K, J, each friction, torque limit and gear ratio per joint).")
    options.robot(p)
    options.qd(p)
    options.against(p)
    options.samples(p, "configurations q sampled by --against", DEFAULT_SAMPLES)
    options.seed(p, "the configurations sampled by --against", default=DEFAULT_SEED)
    options.json_file(p, "the comparison of --against", stdout=True)
    p.set_defaults(func=run)


def _fmt(a: np.ndarray) -> str:
    return np.array2string(np.asarray(a), precision=5, suppress_small=True, separator=", ")


def run(args: argparse.Namespace) -> int:
    """Print the summary; returns the exit status."""
    robot = load_robot(args.robot)
    if args.against is not None:
        return run_against(args, robot)
    if args.json:
        raise FJRInputError(CLI, "--json", "needs --against (the summary is text only)")
    qd = np.array(setpoint(args, robot.n))
    model = build_model(robot)
    fn = named_function("summary", {"q": model.q}, {"M": model.M, "g": model.g})
    th = energy_functions(model)["theta_d"]
    print(f"robot        {robot.name}  ({robot.source})")
    print(f"joints       n = {robot.n}, gravity {robot.gravity} m/s^2")
    print(f"stiffness    K = {_fmt(robot.vector('stiffness'))} Nm/rad")
    print(f"motor        J = {_fmt(robot.vector('motor_inertia'))} kg m^2")
    margin = float(robot.vector("stiffness").min() - model.jg_bound)
    if isinstance(robot, RobotDescription):
        print(f"gravity      U_g = -sum_k c_k cos(q_1+..+q_k), c = {_fmt(robot.gravity_coefficients())} Nm")
        print(f"A1 (7)       max_q ||J_g(q)|| = {model.jg_bound:.5g} Nm/rad (exact vertex certificate); "
              f"min K_i - that = {margin:.5g} Nm/rad > 0: holds")
    else:
        print(f"urdf         {robot.urdf}, chain {robot.base_link} .. {robot.tip_link}, joints "
              f"{', '.join(robot.joint_names)}; locked at 0: {', '.join(robot.locked_joints) or 'none'}")
        print(f"gravity      {_fmt(np.array(robot.gravity_vector))} m/s^2 in {robot.base_link}; M(q), U_g(q) from "
              "adam (CasADi)")
        print(f"A1 (7)       max_q ||J_g(q)|| <= {model.jg_bound:.5g} Nm/rad (rigorous trigonometric bound), "
              f">= {model.jg_sampled:.5g} Nm/rad (sampled); min K_i - upper bound = {margin:.5g} Nm/rad > 0: holds")
    for label, q in (("q = 0", np.zeros(robot.n)), (f"q_d = {_fmt(qd)}", qd)):
        out = fn(q=q)
        print(f"at {label}:")
        print("  M(q) [kg m^2] =\n    " + _fmt(np.array(out["M"])).replace("\n", "\n    "))
        print(f"  g(q) [Nm]     = {_fmt(np.array(out['g']).ravel())}")
    print(f"equilibrium  theta_d (51) = {_fmt(np.array(th(qd=qd)['theta_d']).ravel())} rad for q_d = {_fmt(qd)}")
    fr = robot.friction
    if fr.model.value == "stribeck":
        peak, at = fr.breakaway_peak()
        print(f"friction     stribeck: breakaway peak {peak:.3g} F_c at {at:.3g} rad/s (breakaway_ratio "
              f"{fr.breakaway_ratio:g}, reached only for coulomb_width << stribeck_velocity: here "
              f"{fr.coulomb_width:g} / {fr.stribeck_velocity:g} rad/s)")
    else:
        print(f"friction     coulomb: b v + F_c tanh(v / {fr.coulomb_width:g} rad/s)")
    limits = robot.vector("torque_limit")
    print(f"torque limit {_fmt(limits)} Nm")
    if robot.sensors is None:
        print("sensors      exact measurement")
    else:
        print(f"sensors      motor {list(robot.sensors.motor_counts_per_rev)}, "
              f"link {list(robot.sensors.link_counts_per_rev)} counts/rev")
    return 0


def run_against(args: argparse.Namespace, robot: Robot) -> int:
    """Print (and with ``--json`` write) the comparison of the robot with ``--against``."""
    reference = load_robot(args.against)
    result = compare_robots(robot, reference, args.samples, args.seed)
    text = "\n".join(result.lines())
    payload = json.dumps(result.to_dict(), indent=2)
    if args.json == "-":
        print(text, file=sys.stderr)
        print(payload)
        return 0
    print(text)
    if args.json:
        atomic_write(args.json, payload + "\n", "--json")
        print(f"wrote {args.json}")
    return 0
