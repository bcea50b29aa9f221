"""``fjr codegen``: write the C controller (header, wrapper, Makefile, README) for a robot.

Before anything is generated or written, the gains are put through ``fjr verify``'s verdict for
this robot, law, ``--dt``, ``--precision`` and sensors (:mod:`fjr_symbolic.cli.gate`): refused
with exit status 2 when it fails (``--allow-unverified`` writes, marked UNVERIFIED); the header
carries the record either way.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import warnings
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import chosen_law, load_all, setpoint
from fjr_symbolic.cli.gate import consult
from fjr_symbolic.codegen import CodegenOptions, check_inputs, generate, write_files
from fjr_symbolic.conditions import sensors_of
from fjr_symbolic.defaults import NEWTON_CAP
from fjr_symbolic.target import Board, build_firmware, format_cost, measure_cost, require_tools


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``codegen`` subcommand."""
    p = sub.add_parser("codegen", help=help_of("codegen"),
                       description="Write DIR/fjr_controller.h, DIR/fjr_controller.c, a Makefile and a README: "
                                   "the robot's model baked in, the gains as run-time parameters with the "
                                   "--gains values as defaults. The gains must pass fjr verify for this robot, law, "
                                   "--dt, --precision and sensors (else exit status 2 and nothing is written, unless "
                                   "--allow-unverified).")
    options.robot(p)
    options.gains(p)
    options.out_dir(p, "the controller's files", default=None, default_text="codegen/<robot name>")
    options.precision(p)
    options.law(p)
    options.law_file(p)
    p.add_argument("--newton-cap", type=int, default=None, metavar="N",
                   help=f"FJR_NEWTON_CAP, the generation-time worst case of Newton (11) iterations per solve "
                        f"(bounds the tick time; the run-time newton_max_iter must not exceed it). Default: "
                        f"max({NEWTON_CAP}, the gains file's newton_max_iter). A gains file asking for more "
                        f"than an explicit N is refused")
    options.qd(p)
    options.dt(p, what="default control period baked into the C (the firmware may pass another)")
    options.clamp_tolerance(p)
    options.ideal(p)
    options.allow_unverified(p)
    p.add_argument("--measure", action="store_true",
                   help="also build the controller for the emulated Cortex-M4F (MPS2-AN386) and Cortex-M3 "
                        "(MPS2-AN385) and print instructions per fjr_step, a cycle estimate, stack, flash and RAM "
                        "(needs qemu-system-arm and arm-none-eabi-gcc)")
    p.set_defaults(func=run)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "robot"


def run(args: argparse.Namespace) -> int:
    """Generate and write the files; returns the exit status."""
    robot, gains, registry = load_all(args)
    qd = setpoint(args, robot.n)
    opts = CodegenOptions(precision=args.precision, law=chosen_law(args, registry), newton_cap=args.newton_cap,
                          dt=args.dt,
                          qd=qd, tolerance_policy="clamp" if args.clamp_tolerance else "refuse",
                          source="<command line>")
    if args.measure:
        require_tools("--measure")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # generate() below warns (a clamped tolerance) once, for real
        check_inputs(robot, gains, opts)  # bad input is refused before fjr verify runs
    _, stamp = consult("codegen", robot, gains, opts.law, args.dt, args.precision, sensors_of(robot, args.ideal), qd,
                       args.allow_unverified)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        generated = generate(robot, gains, opts, stamp=stamp)
    for w in caught:
        print(f"fjr codegen: warning: {w.message}", file=sys.stderr)
    out = args.out or f"codegen/{_slug(robot.name)}"
    for path in write_files(generated, out):
        print(f"wrote {path}")
    info = generated.info
    newton = f"Newton cap {info.newton_cap}" if info.newton_cap else "no Newton (11)"
    print(f"{info.law} for {info.robot_name}: {info.n} joints, fjr_real = {info.c_type}, "
          f"{newton}; build with `make -C {out}` or CMake (CMakeLists.txt; "
          f"-DCMAKE_TOOLCHAIN_FILE=arm-none-eabi-gcc.cmake for a Cortex-M: see {out}/README.md)")
    if args.measure:
        with tempfile.TemporaryDirectory(prefix="fjr_measure_") as work:
            for board in Board:
                firmware = build_firmware(out, Path(work) / board.value, board)
                print(format_cost(measure_cost(firmware)))
    return 0
