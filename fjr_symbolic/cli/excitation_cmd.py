"""``fjr excitation``: an optimised excitation reference; ``fjr simulate --reference``: rehearse it."""

from __future__ import annotations

import argparse
import math

import numpy as np

from fjr_symbolic.cli.common import parse_vector
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.identify import ExcitationLimits, base_parameters, build_regressor, design_excitation, reference
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import Backend, PDGains, read_reference, rehearse

CLI = "<command line>"


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``excitation`` subcommand."""
    p = sub.add_parser("excitation", help="design an excitation trajectory for identification",
                       description="A finite Fourier series per joint (Swevers et al. 1997) whose coefficients are "
                                   "optimised (scipy SLSQP) for the condition number of the identification "
                                   "regressor within joint-angle, velocity and torque limits (and a URDF's joint "
                                   "limits), predicted on the prior robot; writes the motor-position reference t, "
                                   "theta_ref_i.")
    p.add_argument("--robot", metavar="PRIOR", required=True, help="prior robot file (TOML)")
    p.add_argument("--duration", type=float, default=30.0, help="length of the experiment [s] (default 30)")
    p.add_argument("--out", metavar="FILE", required=True, help="reference CSV to write (t, theta_ref_i)")
    p.add_argument("--dt", type=float, default=CONTROL_PERIOD, help="sample period of the reference [s]")
    p.add_argument("--base-frequency", type=float, default=0.1, help="Fourier base frequency [Hz] (default 0.1)")
    p.add_argument("--harmonics", type=int, default=5, help="number of harmonics H (default 5)")
    p.add_argument("--q-max", type=float, default=ExcitationLimits.q_max, help="largest |q_i| [rad] (default 1.2)")
    p.add_argument("--dq-max", type=float, default=ExcitationLimits.dq_max,
                   help="largest |dq_i| [rad/s] (default 2)")
    p.add_argument("--torque-fraction", type=float, default=ExcitationLimits.torque_fraction,
                   help="largest predicted |tau_i| as a fraction of the torque limit (default 0.7)")
    p.add_argument("--max-iter", type=int, default=30, help="optimiser iterations (default 30)")
    p.add_argument("--seed", type=int, default=0, help="seed of the optimiser's start (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Design, print the predicted condition number and limits, write the reference."""
    prior = load_robot(args.robot)
    for flag, value in (("--duration", args.duration), ("--dt", args.dt), ("--base-frequency", args.base_frequency)):
        if not (math.isfinite(value) and value > 0):
            raise FJRInputError(CLI, flag, f"must be a finite number > 0, got {value!r}")
    if args.harmonics < 2:
        raise FJRInputError(CLI, "--harmonics", f"must be >= 2, got {args.harmonics}")
    if args.max_iter < 0:
        raise FJRInputError(CLI, "--max-iter", f"must be >= 0, got {args.max_iter}")
    try:
        limits = ExcitationLimits(args.q_max, args.dq_max, args.torque_fraction)
    except FJRInputError as exc:
        raise FJRInputError(CLI, "--" + exc.field.replace("_", "-"), exc.reason) from None
    reg = build_regressor(prior)
    base = base_parameters(reg)
    design = design_excitation(prior, reg, base, base_frequency=args.base_frequency, harmonics=args.harmonics,
                               limits=limits, max_iter=args.max_iter, seed=args.seed)
    t, ref = reference(design.series, reg, prior, args.duration, args.dt)
    header = ",".join(["t"] + [f"theta_ref_{i + 1}" for i in range(prior.n)])
    body = "\n".join(",".join(f"{x:.12g}" for x in row) for row in np.column_stack([t, ref.T]))
    atomic_write(args.out, header + "\n" + body + "\n", "--out")
    print(f"{prior.name}: Fourier excitation, {args.harmonics} harmonics of {args.base_frequency:g} Hz, "
          f"{args.duration:g} s at dt = {args.dt:g} s -> {args.out}")
    print(f"predicted condition number of the base regressor: {design.condition:.4g} "
          f"(start {design.initial_condition:.4g}; {base.r} base parameters)")
    b, qr = design.bounds, design.q_range
    assert b is not None and qr is not None  # design_excitation records them
    for i in range(prior.n):
        print(f"  joint {i + 1}: q in [{qr[i, 0]:.3f}, {qr[i, 1]:.3f}] rad (bounds [{b.q_lower[i]:.3g}, "
              f"{b.q_upper[i]:.3g}], periods start and end at {b.center[i]:.3g}), max |dq| "
              f"{design.max_dq[i]:.3f} rad/s (<= {b.dq_max[i]:.3g}), max |tau| {design.max_tau[i]:.3f} Nm "
              f"(<= {b.tau_max[i]:.3g})")
    return 0


def add_reference_args(p: argparse.ArgumentParser) -> None:
    """Options of ``fjr simulate`` for the rehearsal mode."""
    g = p.add_argument_group("rehearsal of an identification experiment (--reference)")
    g.add_argument("--reference", metavar="FILE", help="motor-position reference (t, theta_ref_i, e.g. from fjr "
                   "excitation): run a motor-side PD along it instead of a control law; --csv writes the log "
                   "(t, q_i, theta_i, tau_i: encoder readings and logged torque)")
    g.add_argument("--kp", metavar="K1,K2,...", help="PD proportional gains [Nm/rad]; default J w^2, w = 2 pi 5 Hz")
    g.add_argument("--kd", metavar="D1,D2,...", help="PD derivative gains [Nm s/rad]; default 2 J w")
    g.add_argument("--torque-noise", type=float, default=0.0, metavar="FRACTION",
                   help="logged-torque noise, std relative to each joint's RMS torque (e.g. 0.005)")
    g.add_argument("--seed", type=int, default=0, help="seed of the torque noise")
    g.add_argument("--log-velocities", action="store_true", help="also log the (true) velocities dq_i, dtheta_i")


def run_reference(args: argparse.Namespace) -> int:
    """``fjr simulate --reference``: rehearse the experiment and write its log."""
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
