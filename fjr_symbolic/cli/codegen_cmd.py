"""``fjr codegen``: write the C controller (header, wrapper, Makefile, README) for a robot."""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import warnings
from pathlib import Path

from fjr_symbolic.cli.common import add_robot_args, default_setpoint, load_inputs, parse_vector
from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.defaults import CONTROL_PERIOD, NEWTON_CAP
from fjr_symbolic.target import Board, build_firmware, format_cost, measure_cost, require_tools


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``codegen`` subcommand."""
    p = sub.add_parser("codegen", help="generate the C controller for firmware (PBC-LSE (29) or PBC (28))",
                       description="Write DIR/fjr_controller.h, DIR/fjr_controller.c, a Makefile and a README: "
                                   "the robot's model baked in, the gains as run-time parameters with the "
                                   "--gains values as defaults.")
    add_robot_args(p)
    p.add_argument("--out", metavar="DIR", help="output directory; default codegen/<robot name>")
    p.add_argument("--precision", choices=("double", "single"), default="double",
                   help="fjr_real type: double (default) or single (float math only, e.g. Cortex-M4F)")
    p.add_argument("--law", choices=("pbc_lse", "pbc"), default="pbc_lse", help="control law (default pbc_lse)")
    p.add_argument("--newton-cap", type=int, default=None, metavar="N",
                   help=f"FJR_NEWTON_CAP, the generation-time worst case of Newton (11) iterations per solve "
                        f"(bounds the tick time; the run-time newton_max_iter must not exceed it). Default: "
                        f"max({NEWTON_CAP}, the gains file's newton_max_iter). A gains file asking for more "
                        f"than an explicit N is refused")
    p.add_argument("--qd", metavar="Q1,Q2,...", help="default set point [rad]; default 0.6,0.5 (the paper's)")
    p.add_argument("--dt", type=float, default=CONTROL_PERIOD,
                   help=f"default control period [s] (default {CONTROL_PERIOD:g})")
    p.add_argument("--clamp-tolerance", action="store_true",
                   help="raise a newton_tol below what the precision can reach to the reachable value (with a "
                        "warning) instead of refusing it")
    p.add_argument("--measure", action="store_true",
                   help="also build the controller for the emulated Cortex-M4F (MPS2-AN386) and Cortex-M3 "
                        "(MPS2-AN385) and print instructions per fjr_step, a cycle estimate, stack, flash and RAM "
                        "(needs qemu-system-arm and arm-none-eabi-gcc)")
    p.set_defaults(func=run)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "robot"


def run(args: argparse.Namespace) -> int:
    """Generate and write the files; returns the exit status."""
    robot, gains = load_inputs(args)
    qd = parse_vector(args.qd, robot.n, "--qd", default_setpoint(robot.n))
    options = CodegenOptions(precision=args.precision, law=args.law, newton_cap=args.newton_cap, dt=args.dt,
                             qd=qd, tolerance_policy="clamp" if args.clamp_tolerance else "refuse",
                             source="<command line>")
    if args.measure:
        require_tools("--measure")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        generated = generate(robot, gains, options)
    for w in caught:
        print(f"fjr codegen: warning: {w.message}", file=sys.stderr)
    out = args.out or f"codegen/{_slug(robot.name)}"
    for path in write_files(generated, out):
        print(f"wrote {path}")
    info = generated.info
    print(f"{info.law} for {info.robot_name}: {info.n} joints, fjr_real = {info.c_type}, "
          f"Newton cap {info.newton_cap}; build with `make -C {out}` or CMake (CMakeLists.txt)")
    if args.measure:
        with tempfile.TemporaryDirectory(prefix="fjr_measure_") as work:
            for board in Board:
                firmware = build_firmware(out, Path(work) / board.value, board)
                print(format_cost(measure_cost(firmware)))
    return 0
