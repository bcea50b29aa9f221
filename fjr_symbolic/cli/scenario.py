"""The scenario of ``fjr simulate`` and ``fjr compare`` from the command line, and the backend line."""

from __future__ import annotations

import argparse
import math
import sys

from fjr_symbolic.cli import options
from fjr_symbolic.cli.common import parse_vector, setpoint
from fjr_symbolic.cli.options import CLI
from fjr_symbolic.laws import ProxyScheme
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim import Backend, Case, Disturbance, Scenario, backend_status


def add_scenario_args(p: argparse.ArgumentParser, case_choices: tuple[str, ...]) -> None:
    """Options shared by ``simulate`` and ``compare``: the case, set point, timing, sensors, disturbance."""
    p.add_argument("--case", choices=case_choices, default=case_choices[0],
                   help="nominal step or step with the disturbance (see --disturbance)")
    options.qd(p)
    p.add_argument("--q0", metavar="Q1,Q2,...", help="initial link and motor position [rad], one value per joint; "
                                                     "default 0")
    p.add_argument("--duration", type=float, default=4.0, action=options.Checked,
                   check=options.positive_finite(" s"), help="simulated time [s] (default 4)")
    options.dt(p)
    options.ideal(p)
    options.scheme(p)
    p.add_argument("--velocity-filter", type=float, default=None, metavar="SECONDS", action=options.Checked,
                   check=lambda v: None if math.isfinite(v) and v >= 0 else f"must be >= 0 s, got {v!r}",
                   help="time constant of the low-pass on differenced velocities [s] (default: the robot file's "
                        "[sensors] velocity_filter, 0 if absent)")
    p.add_argument("--disturbance", choices=[d.value for d in Disturbance], default=Disturbance.JOINT.value,
                   help="disturbance case: joint (the default) = a torque across the last joint, between the last "
                        "two links (generalised force (0, .., T)); couple = an external couple on the last link "
                        "(T on every joint, relative angles); force = a push on the end of the last link, J^T F "
                        "(the docs' comparison page says which reproduces the paper's Table 3 best)")
    p.add_argument("--disturbance-force", metavar="FX,FY", default=None,
                   help="force kind: the push [N], x horizontal, y up (default 5,0)")
    p.add_argument("--disturbance-torque", type=float, default=1.0, metavar="NM",
                   help="joint and couple kinds: the torque across the last joint, or the couple on the last link "
                        "[Nm] (default 1.0)")
    backend(p)


def backend(p: argparse.ArgumentParser) -> None:
    """``--backend``: the simulator's compiled C or CasADi's interpreter."""
    p.add_argument("--backend", choices=[b.value for b in Backend], default=Backend.AUTO.value,
                   help="compiled C (cached) or CasADi's interpreter; auto = compiled if a C compiler exists")


def scenario_from_args(args: argparse.Namespace, robot: Robot, case: str) -> Scenario:
    """The :class:`Scenario` the options describe (errors name the option)."""
    n = robot.n
    q0 = parse_vector(args.q0, n, "--q0", tuple([0.0] * n)) if args.q0 is not None else None
    force = parse_vector(args.disturbance_force, 2, "--disturbance-force", (5.0, 0.0))
    return Scenario(qd=setpoint(args, n), q0=q0, case=Case(case), duration=args.duration, dt=args.dt,
                    ideal_sensors=args.ideal, scheme=ProxyScheme(args.scheme), velocity_filter=args.velocity_filter,
                    disturbance=Disturbance(args.disturbance), disturbance_force=force,
                    disturbance_torque=args.disturbance_torque, source=CLI)


def report_backend(backend: Backend | str = Backend.AUTO) -> None:
    """Say once, on stderr, which simulator backend the command runs on and why (no silent fallback)."""
    print(backend_status(Backend(backend)).message(), file=sys.stderr)
