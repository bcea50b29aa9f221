"""Processor in the loop: the generated controller on an emulated Cortex-M, the plant on the host.

Data flow (this module sits on top of two branches, like ``cli/`` and ``report/``; neither
``sim`` nor ``codegen`` imports it, and they do not import each other)::

    robot, gains, Scenario --> codegen.generate (single precision, the scenario's q_d and dt
                               as defaults) --> codegen.target.build_firmware --> TargetSession
                                                                                   |  frames (semihosting / UART)
    sim.plant_step (the simulator's own plant (1), RK4 and disturbance, joint or  |
    push) + sim.sensors.encoder (quantisation, differences) <-------------------------+
          |  each tick: measure on the host -> fjr_step on the target -> tau -> plant
          v
    PILResult: the PIL trajectory (a sim.SimResult) beside the host simulation (sim.Simulator)

Each tick t_k the host measures the plant state (the encoder model of the simulator, or the
exact state with ``--ideal``), rounds it to ``fjr_real`` and sends it; the target runs
``fjr_step`` and returns the (saturated) torque, held over [t_k, t_k + dt) while the host
integrates the plant with the simulator's RK4 substeps and disturbance.  The comparison
is with :class:`~fjr_symbolic.sim.Simulator` on the same scenario (double precision, its
own Newton cap), so the difference measures the target's arithmetic and code, not the model;
it is judged by the one precision criterion (:mod:`fjr_symbolic.conditions`): a match is a
largest ``|q_PIL - q_host|`` below N = 1 link-encoder count on every joint, the criterion that
``fjr verify``'s ``single_precision`` applies to its float32 replay of the same step.
"""

from __future__ import annotations

import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.codegen import CodegenOptions, Precision, VerdictStamp, check_newton_tol, generate, write_files
from fjr_symbolic.conditions import PrecisionCriterion, precision_criterion
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import GainSet, LawName
from fjr_symbolic.laws import LAWS, LawLike, law_spec
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim import (
    Scenario,
    SimResult,
    Simulator,
    encoder,
    plant_parameters,
    plant_step,
    reads_exact_state,
    resolution_vector,
    simulation_plant,
    uses_ideal_sensors,
    velocity_filter,
)
from fjr_symbolic.target.firmware import Board, Transport, build_firmware
from fjr_symbolic.target.session import TargetSession

PIL_LAWS = tuple(LawName(k) for k in LAWS)
"""The built-in laws the PIL target runs: every one (the C generator supports every law, a user's too)."""


def match_tolerance(robot: Robot) -> np.ndarray:
    """Largest ``|q_PIL - q_host|`` per joint for a PIL run to match: N link counts of the precision criterion [rad]."""
    return precision_criterion(robot).tolerance


@dataclass(frozen=True, eq=False)
class PILResult:
    """A PIL run beside the host simulation of the same scenario."""

    board: Board
    """The emulated board."""
    precision: Precision
    """``fjr_real`` of the controller on the target."""
    target: SimResult
    """The closed loop with the controller on the target (true plant states, applied torque)."""
    host: SimResult
    """The host simulation (:class:`~fjr_symbolic.sim.Simulator`)."""
    codes: np.ndarray
    """``fjr_step``'s return code at each tick, shape (T,) [-]."""
    newton_iterations: np.ndarray
    """Newton iterations of each ``fjr_step`` on the target, shape (T,) [-]."""
    criterion: PrecisionCriterion
    """The precision criterion the match is judged by (the robot's link encoders, N counts)."""

    @property
    def max_q_difference(self) -> np.ndarray:
        """max over ticks of ``|q_PIL - q_host|`` per joint [rad] (NaN if either run is non-finite)."""
        diff = np.abs(self.target.q - self.host.q)
        return np.where(np.isfinite(diff).all(axis=1), diff.max(axis=1, initial=0.0), np.nan)

    @property
    def tolerance(self) -> np.ndarray:
        """The largest admissible difference per joint: N link counts [rad]."""
        return self.criterion.tolerance

    @property
    def counts(self) -> np.ndarray:
        """:attr:`max_q_difference` in link-encoder counts per joint [-]."""
        return self.criterion.in_counts(self.max_q_difference)

    def matches(self) -> bool:
        """Whether every joint stayed within N link counts of the host simulation (the precision criterion)."""
        return self.criterion.accepts(self.max_q_difference)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary of the comparison."""
        codes, counts = np.unique(self.codes, return_counts=True)
        return {"board": self.board.value, "precision": self.precision.value,
                "max_abs_q_difference": [float(x) for x in self.max_q_difference],
                "link_counts": [float(x) for x in self.counts], "criterion": self.criterion.statement(),
                "tolerance": [float(x) for x in self.tolerance], "matches": self.matches(),
                "return_codes": {int(c): int(k) for c, k in zip(codes, counts)},
                "mean_newton_iterations": float(self.newton_iterations.mean())}


def _plant_step(robot: Robot, scenario: Scenario, law: LawLike) -> ca.Function:
    """x(t_k + dt) from x(t_k), the held torque and t_k: the simulator's own plant step
    (:func:`fjr_symbolic.sim.plant_step`: RK4, joint torque or push disturbance)."""
    n = robot.n
    x, tau, t = ca.SX.sym("x", 4 * n), ca.SX.sym("tau", n), ca.SX.sym("t")
    x_next = plant_step(robot, simulation_plant(robot), law, scenario, x, tau, t,
                        ca.DM(scenario.disturbance_input()), scenario.dt, ca.DM(plant_parameters(robot)))
    return named_function("fjr_pil_plant", {"x": x, "tau": tau, "t": t}, {"x_next": x_next})


def _sensor(robot: Robot, scenario: Scenario) -> ca.Function:
    """The simulator's encoder model: (x, memory) -> (measured q, theta, dq, dtheta; memory)."""
    n = robot.n
    x, mem = ca.SX.sym("x", 4 * n), ca.SX.sym("mem", 4 * n)
    res = ca.DM(resolution_vector(robot))
    dt, tc = scenario.dt, velocity_filter(robot, scenario)
    link = encoder(x[:n], res[n:], mem[:n], mem[2 * n:3 * n], dt, tc)
    motor = encoder(x[n:2 * n], res[:n], mem[n:2 * n], mem[3 * n:], dt, tc)
    meas = ca.vertcat(link.position, motor.position, link.velocity, motor.velocity)
    mem_next = ca.vertcat(link.memory_position, motor.memory_position, link.memory_velocity, motor.memory_velocity)
    return named_function("fjr_pil_sensor", {"x": x, "mem": mem}, {"meas": meas, "mem_next": mem_next})


def check_tolerance(robot: Robot, gains: GainSet, law: LawLike, precision: Precision | str,
                    policy: str) -> float:
    """The ``newton_tol`` the target runs for ``law`` (:func:`~fjr_symbolic.codegen.check_newton_tol`:
    refused, or clamped with a warning, when ``precision`` cannot reach it); 0 for a law without (11)."""
    spec = law_spec(law)
    if not spec.uses_qbar:
        return 0.0
    g = gains.for_law(spec.name, robot.n)
    return check_newton_tol(robot, g.newton_tol, precision, policy, g.source)  # type: ignore[attr-defined]


def run_pil(robot: Robot, gains: GainSet, law: LawLike, scenario: Scenario,
            board: Board | str = Board.CORTEX_M4, precision: Precision | str = Precision.SINGLE,
            target_gains: GainSet | None = None, work: str | Path | None = None,
            tolerance_policy: str = "refuse", transport: Transport | str = Transport.SEMIHOSTING,
            stamp: VerdictStamp | None = None) -> PILResult:
    """Run ``scenario`` with the generated controller on the emulated ``board`` and on the host.

    Parameters
    ----------
    robot, gains, law, scenario
        As for :class:`~fjr_symbolic.sim.Simulator`; ``law`` any law (a user law's spec too).
    board : Board
        ``cortex-m4`` (MPS2-AN386, FPU) or ``cortex-m3`` (MPS2-AN385, soft float).
    precision : Precision
        ``fjr_real`` of the generated controller (single: the Cortex-M4F's FPU type).
    target_gains : GainSet, optional
        Gains compiled into the target instead of ``gains`` (the host simulation keeps
        ``gains``): a deliberately wrong target, for checking that the comparison sees it.
    work : path, optional
        Build directory (default: a temporary one, removed afterwards).
    tolerance_policy : {"refuse", "clamp"}
        For a ``newton_tol`` below what ``precision`` reaches (as ``fjr codegen``).
    transport : Transport
        Semihosting console (default; one call per frame) or the board's UART (byte-wise).
    stamp : VerdictStamp, optional
        ``fjr verify``'s verdict, printed into the generated controller's header (``fjr simulate --pil``
        consults it first).

    Raises
    ------
    FJRInputError
        For a Newton tolerance the precision cannot reach
        (:func:`~fjr_symbolic.codegen.tolerance.check_newton_tol`), or missing tools.
    """
    spec, board, precision = law_spec(law), Board(board), Precision(precision)
    compiled = target_gains if target_gains is not None else gains
    check_tolerance(robot, compiled, spec, precision, tolerance_policy)
    host = Simulator(robot, spec, scenario).run(gains.for_law(spec.name, robot.n))
    with tempfile.TemporaryDirectory(prefix="fjr_pil_") as tmp:
        base = Path(work) if work is not None else Path(tmp)
        options = CodegenOptions(precision=precision, law=spec, qd=tuple(scenario.qd), dt=scenario.dt,
                                 tolerance_policy=tolerance_policy, source=scenario.source)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # check_newton_tol above has warned once
            generated = generate(robot, compiled, options, stamp=stamp)
        write_files(generated, base / "controller")
        firmware = build_firmware(base / "controller", base / "firmware", board, transport, law=spec)
        with TargetSession(firmware) as target:
            run = _closed_loop(robot, spec, scenario, target)
    traj, tau, codes, iters = run
    n, T = robot.n, scenario.ticks
    sat = np.abs(tau) >= robot.vector("torque_limit")[:, None]
    result = SimResult(host.law, scenario, np.arange(T) * scenario.dt, traj[:n], traj[n:2 * n], traj[2 * n:3 * n],
                       traj[3 * n:], tau, sat, np.asarray(scenario.qd, dtype=float), scenario.q0_array())
    return PILResult(board, precision, result, host, codes, iters, precision_criterion(robot))


def _closed_loop(robot: Robot, law: LawLike, scenario: Scenario, target: TargetSession
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n, T = robot.n, scenario.ticks
    plant, sensor = _plant_step(robot, scenario, law), _sensor(robot, scenario)
    ideal = uses_ideal_sensors(robot, scenario) or reads_exact_state(law, scenario)  # EGC: as the host simulation
    q0 = scenario.q0_array()
    x = np.concatenate([q0, q0, np.zeros(2 * n)])
    res = resolution_vector(robot)
    mem = np.concatenate([res[n:] * np.floor(q0 / res[n:] + 0.5), res[:n] * np.floor(q0 / res[:n] + 0.5),
                          np.zeros(2 * n)])
    traj, tau = np.zeros((4 * n, T)), np.zeros((n, T))
    codes, iters = np.zeros(T, dtype=int), np.zeros(T, dtype=int)
    first = x if ideal else mem
    rc = target.reset(first[:n], first[n:2 * n])
    if rc not in (0, 4):
        raise FJRInputError(scenario.source, "q0", f"fjr_reset on the target returned {rc}")
    for k in range(T):
        traj[:, k] = x
        if ideal:
            meas = x
        else:
            out = sensor(x=x, mem=mem)
            meas, mem = np.asarray(out["meas"]).ravel(), np.asarray(out["mem_next"]).ravel()
        codes[k], iters[k], tau[:, k] = target.step(meas[:n], meas[n:2 * n], meas[2 * n:3 * n], meas[3 * n:])
        x = np.asarray(plant(x=x, tau=tau[:, k], t=k * scenario.dt)["x_next"]).ravel()
    return traj, tau, codes, iters
