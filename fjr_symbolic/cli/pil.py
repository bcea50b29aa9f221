"""``fjr simulate --pil BOARD``: the closed loop with the generated controller on an emulated board.

Not a subcommand of its own: ``simulate_cmd`` and ``compare_cmd`` add the options
(:func:`add_pil_args`) and hand over to :func:`run_pil_cli` / :func:`compare_pil` when ``--pil``
is given.  The loop itself is :func:`fjr_symbolic.target.run_pil`.  Before anything is built or
written, the gains go through ``fjr verify``'s verdict for the scenario's dt, ``--pil-precision`` and
sensors (:mod:`fjr_symbolic.cli.gate`; ``--allow-unverified`` to go on); the run's match is judged by
the precision criterion (N link-encoder counts per joint).
"""

from __future__ import annotations

import argparse
import sys
import warnings

from fjr_symbolic.cli import options
from fjr_symbolic.cli.outputs import format_metrics, metrics_json, write_csv, write_json, write_plot
from fjr_symbolic.conditions import Sensors
from fjr_symbolic.gains import GainSet
from fjr_symbolic.laws import LawLike, LawSpec, law_name, law_spec
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim import Scenario, uses_ideal_sensors
from fjr_symbolic.target import (
    PIL_LAWS,
    TARGETS,
    Board,
    Transport,
    check_tolerance,
    require_tools,
    run_pil,
)


def add_pil_args(p: argparse.ArgumentParser) -> None:
    """``--pil BOARD``, ``--pil-precision``, ``--clamp-tolerance``."""
    p.add_argument("--pil", choices=[b.value for b in Board], metavar="BOARD",
                   help="processor in the loop: run the generated controller on an emulated board "
                        "(cortex-m4: MPS2-AN386, FPU; cortex-m3: MPS2-AN385, soft float; needs qemu-system-arm and "
                        "arm-none-eabi-gcc) against the host plant, and compare with the host simulation")
    p.add_argument("--pil-precision", choices=("single", "double"), default="single",
                   help="fjr_real of the controller on the target (default single)")
    p.add_argument("--pil-transport", choices=[t.value for t in Transport], default=Transport.SEMIHOSTING.value,
                   help="host link of the target: the semihosting console (default, one call per frame) or the "
                        "board's UART (byte by byte, about 100x slower)")
    options.clamp_tolerance(p)
    options.allow_unverified(p)


def _sensors(robot: Robot, scenario: Scenario) -> Sensors:
    """What the target's controller reads in this scenario (as the simulator decides it)."""
    return Sensors.EXACT if uses_ideal_sensors(robot, scenario) else Sensors.ENCODERS


def run_pil_cli(args: argparse.Namespace, robot: Robot, gains: GainSet, law: LawLike,
                scenario: Scenario) -> int:
    """Run, print the indexes and the comparison, write CSV/JSON/plot; 0 if it matches, else 1."""
    from fjr_symbolic.cli.gate import consult  # fjr verify (and SymPy) only for a PIL run

    board = Board(args.pil)
    policy = "clamp" if args.clamp_tolerance else "refuse"
    if policy == "refuse":  # refuse an unreachable tolerance before needing any tool
        check_tolerance(robot, gains, law, args.pil_precision, policy)
    _, stamp = consult("simulate", robot, gains, law, scenario.dt, args.pil_precision,
                       _sensors(robot, scenario), tuple(scenario.qd), args.allow_unverified, scenario.scheme)
    require_tools()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_pil(robot, gains, law, scenario, board, args.pil_precision, tolerance_policy=policy,
                         transport=args.pil_transport, stamp=stamp)
    for w in caught:
        print(f"fjr simulate: warning: {w.message}", file=sys.stderr)
    spec = TARGETS[board]
    print(f"{robot.name}: {law_name(law)}, case {scenario.case.value}, q_d = {list(scenario.qd)} rad, "
          f"{scenario.duration} s at dt = {scenario.dt} s, {'exact state' if args.ideal else 'encoders'}; "
          f"controller on {board.value} ({spec.machine}, QEMU, {args.pil_transport}), "
          f"fjr_real = {result.precision.c_type}")
    print(format_metrics(result.target.metrics()))
    diff = ", ".join(f"{d:.3g}" for d in result.max_q_difference)
    counts = ", ".join(f"{c:.3g}" for c in result.counts)
    summary = result.to_dict()
    print(f"PIL vs host simulation: max |q_PIL - q_host| = [{diff}] rad = [{counts}] link counts per joint "
          f"(the precision criterion: < {result.criterion.n_counts:g}): {'match' if result.matches() else 'MISMATCH'}; "
          f"return codes {summary['return_codes']}, mean Newton iterations {summary['mean_newton_iterations']:.2f}")
    if args.csv:
        write_csv(result.target, args.csv)
    if args.json:
        doc = {**metrics_json(law, scenario.case, result.target.metrics()), "pil": summary}
        write_json(doc, args.json)
    if args.plot:
        write_plot(result.target, args.plot)
    if not result.matches():
        print(f"fjr simulate: the PIL run left the host simulation by {result.counts.max():.3g} link counts "
              f"(more than {result.criterion.n_counts:g}); fjr verify --precision {result.precision.value} judges the "
              "same criterion", file=sys.stderr)
        return 1
    return 0


def compare_pil(args: argparse.Namespace, robot: Robot, gains: GainSet, scenarios: dict,
                laws: tuple[LawSpec, ...] | None = None) -> dict:
    """``fjr compare --pil``: the PIL run of each compared law per case, printed.

    Returns ``{case: {law: PILResult.to_dict()}}``.
    """
    from fjr_symbolic.cli.gate import consult  # fjr verify (and SymPy) only for a PIL run

    board = Board(args.pil)
    policy = "clamp" if args.clamp_tolerance else "refuse"
    stamps = {}
    specs = laws if laws is not None else tuple(law_spec(x) for x in PIL_LAWS[:2])
    for law in specs:
        check_tolerance(robot, gains, law, args.pil_precision, policy)
        for case, scenario in scenarios.items():
            _, stamps[(law, case)] = consult("compare", robot, gains, law, scenario.dt, args.pil_precision,
                                             _sensors(robot, scenario), tuple(scenario.qd), args.allow_unverified,
                                             scenario.scheme)
    require_tools()
    print(f"Processor in the loop on {board.value} ({TARGETS[board].machine}, QEMU), fjr_real = "
          f"{'float' if args.pil_precision == 'single' else 'double'}: max |q_PIL - q_host| per joint [rad]")
    out: dict = {}
    for case, scenario in scenarios.items():
        for law in specs:
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                result = run_pil(robot, gains, law, scenario, board, args.pil_precision, tolerance_policy=policy,
                                 transport=args.pil_transport, stamp=stamps[(law, case)])
            out.setdefault(case.value, {})[law.name] = result.to_dict()
            diff = ", ".join(f"{d:.3g}" for d in result.max_q_difference)
            print(f"  {case.value:<12} {law.name:<9} [{diff}] "
                  f"{'match' if result.matches() else 'MISMATCH'} (< {result.criterion.n_counts:g} link count)")
    return out


__all__ = ["add_pil_args", "compare_pil", "run_pil_cli"]
