"""``fjr excitation``: an optimised excitation reference (rehearse it with ``fjr simulate --reference``)."""

from __future__ import annotations

import argparse

import numpy as np

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.identify import ExcitationLimits, base_parameters, build_regressor, design_excitation, reference
from fjr_symbolic.robot import load_robot


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``excitation`` subcommand."""
    p = sub.add_parser("excitation", help=help_of("excitation"),
                       description="A finite Fourier series per joint (Swevers et al. 1997) whose coefficients are "
                                   "optimised (scipy SLSQP) for the condition number of the identification "
                                   "regressor within joint-angle, velocity and torque limits (and a URDF's joint "
                                   "limits), predicted on the prior robot; writes the motor-position reference t, "
                                   "theta_ref_i.")
    options.robot(p, prior=True)
    p.add_argument("--duration", type=float, default=30.0, action=options.Checked,
                   check=options.positive_finite(" s"), help="length of the experiment [s] (default 30)")
    options.out_file(p, "reference CSV to write (t, theta_ref_i)")
    options.dt(p, what="sample period of the reference")
    p.add_argument("--base-frequency", type=float, default=0.1, action=options.Checked,
                   check=options.positive_finite(" Hz"), help="Fourier base frequency [Hz] (default 0.1)")
    p.add_argument("--harmonics", type=int, default=5, action=options.Checked, check=options.at_least(2),
                   help="number of harmonics H (default 5)")
    p.add_argument("--q-max", type=float, default=ExcitationLimits.q_max, help="largest |q_i| [rad] (default 1.2)")
    p.add_argument("--dq-max", type=float, default=ExcitationLimits.dq_max,
                   help="largest |dq_i| [rad/s] (default 2)")
    p.add_argument("--torque-fraction", type=float, default=ExcitationLimits.torque_fraction,
                   help="largest predicted |tau_i| as a fraction of the torque limit (default 0.7)")
    p.add_argument("--max-iter", type=int, default=30, action=options.Checked, check=options.at_least(0),
                   help="optimiser iterations (default 30)")
    options.seed(p, of="the optimiser's start")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Design, print the predicted condition number and limits, write the reference."""
    prior = load_robot(args.robot)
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
