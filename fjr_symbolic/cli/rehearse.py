"""``fjr simulate --reference FILE``: rehearse an identification experiment and write its log.

Not a subcommand of its own: ``simulate_cmd`` adds the options (:func:`add_reference_args`)
and hands over to :func:`run_reference` when ``--reference`` is given.  The reference comes
from ``fjr excitation``; the rehearsal itself is :func:`fjr_symbolic.sim.rehearse`.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from fjr_symbolic.cli import options
from fjr_symbolic.cli.common import parse_vector
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import Backend, PDGains, read_reference, rehearse


def add_reference_args(p: argparse.ArgumentParser) -> None:
    """Options of ``fjr simulate`` for the rehearsal mode."""
    g = p.add_argument_group("rehearsal of an identification experiment (--reference)")
    g.add_argument("--reference", metavar="FILE", help="motor-position reference (t, theta_ref_i, e.g. from fjr "
                   "excitation): run a motor-side PD along it instead of a control law; --csv writes the log "
                   "(t, q_i, theta_i, tau_i: encoder readings and logged torque)")
    g.add_argument("--kp", metavar="K1,K2,...", help="PD proportional gains [Nm/rad], one per joint; default J w^2, "
                                                     "w = 2 pi 5 Hz")
    g.add_argument("--kd", metavar="D1,D2,...", help="PD derivative gains [Nm s/rad], one per joint; default 2 J w")
    g.add_argument("--torque-noise", type=float, default=0.0, metavar="FRACTION",
                   help="logged-torque noise, std relative to each joint's RMS torque (e.g. 0.005)")
    options.seed(g, of="the torque noise", default=0)
    g.add_argument("--log-velocities", action="store_true", help="also log the (true) velocities dq_i, dtheta_i")


def run_reference(args: argparse.Namespace) -> int:
    """Rehearse the experiment, print each joint's range and write its log (``--csv``)."""
    robot = load_robot(args.robot)
    if not (math.isfinite(args.torque_noise) and args.torque_noise >= 0):
        raise FJRInputError(CLI, "--torque-noise", f"must be >= 0, got {args.torque_noise!r}")
    default = PDGains.default(robot)
    gains = PDGains(parse_vector(args.kp, robot.n, "--kp", default.kp),
                    parse_vector(args.kd, robot.n, "--kd", default.kd))
    t, ref = read_reference(args.reference, robot.n)
    run = rehearse(robot, t, ref, gains, torque_noise=args.torque_noise, seed=args.seed, backend=Backend(args.backend),
                   source=args.reference)
    if args.csv:
        header, table = run.log_table(velocities=args.log_velocities)
        body = "\n".join(",".join(f"{x:.10g}" for x in row) for row in table)
        atomic_write(args.csv, header + "\n" + body + "\n", "--csv")
    print(f"{robot.name}: motor-side PD along {args.reference}, {t[-1]:g} s at dt = {t[1] - t[0]:g} s, "
          f"{'encoders' if robot.sensors is not None else 'exact positions'}, torque noise {args.torque_noise:g}")
    for i in range(robot.n):
        print(f"  joint {i + 1}: max |q| {np.max(np.abs(run.q[i])):.3f} rad, "
              f"max |tau| {np.max(np.abs(run.tau[i])):.3f} Nm, "
              f"saturated {100 * np.mean(run.saturated[i]):.2f} % of the ticks")
    if not np.all(np.isfinite(run.q)):
        print("fjr simulate: the rehearsal diverged (non-finite state)")
        return 1
    return 0
