"""The Python API of the simulation: :class:`Simulator`, :class:`SimResult`, :class:`BatchResult`.

One :class:`Simulator` is one compiled horizon (robot file x law x structural scenario
fields).  Every numeric value is an input, so the same object runs any gain set, any
perturbed plant, any set point, initial position, control period, disturbance::

    sim = Simulator(robot, LawName.PBC_LSE, Scenario(qd=(0.6, 0.5)))
    result = sim.run(gains.pbc_lse)                        # SimResult
    batch = sim.run_batch([g1, g2, ...], [p1, p2, ...])    # BatchResult, one C call

``plant`` vectors are in the order of :func:`~fjr_symbolic.model.parameter_names`
(:func:`~fjr_symbolic.sim.closed_loop.plant_parameters` of a RobotDescription gives one);
gains may be the law's gain dataclass or a raw vector in the order of
:func:`~fjr_symbolic.sim.closed_loop.gain_names` (no validation: for optimisers).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import cast

import casadi as ca
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawGains, LawName
from fjr_symbolic.laws import LawLike, gain_names, gain_sizes, gain_vector, is_designed, law_key, law_spec
from fjr_symbolic.linear import law_parameters
from fjr_symbolic.metrics import MetricConfig, RunMetrics, index_arrays, run_metrics
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import Robot, RobotDescription, UrdfRobotDescription
from fjr_symbolic.sim.batch import DEFAULT_THREADS, BufferedCall, mapped
from fjr_symbolic.sim.closed_loop import (
    HORIZON_INPUTS,
    StateLayout,
    build_horizon,
    build_tick,
    plant_parameters,
    resolution_vector,
    uses_ideal_sensors,
    velocity_filter,
)
from fjr_symbolic.sim.compiled import Backend, LoadInfo, obtain
from fjr_symbolic.sim.scenario import Scenario

GainsLike = LawGains | GainSet | Sequence[float] | np.ndarray
"""A law's gain dataclass, a :class:`~fjr_symbolic.gains.GainSet`, or a raw gain vector."""


@dataclass(frozen=True, eq=False)
class SimResult:
    """One run: true states and applied torque at every control tick (t = 0 included)."""

    law: LawName | str
    """The control law (a :class:`LawName`, or a user law's name)."""
    scenario: Scenario
    """The run's scenario."""
    t: np.ndarray
    """Tick times t_k = k dt, shape (T,) [s]."""
    q: np.ndarray
    """Link positions, shape (n, T) [rad]."""
    theta: np.ndarray
    """Motor positions, shape (n, T) [rad]."""
    dq: np.ndarray
    """Link velocities, shape (n, T) [rad/s]."""
    dtheta: np.ndarray
    """Motor velocities, shape (n, T) [rad/s]."""
    tau: np.ndarray
    """Applied (saturated) torque of tick k, held over [t_k, t_k + dt), shape (n, T) [Nm]."""
    saturated: np.ndarray
    """True where the law's torque was clipped at the torque limit, shape (n, T)."""
    qd: np.ndarray
    """Set point [rad]."""
    q0: np.ndarray
    """Initial link position [rad]."""

    def metrics(self, config: MetricConfig = MetricConfig()) -> RunMetrics:
        """The paper's indexes of this run (:mod:`fjr_symbolic.metrics`)."""
        return run_metrics(self.t, self.q, self.q0, self.qd, self.tau, self.saturated, config)

    def table(self) -> np.ndarray:
        """Rows ``t, q_1..q_n, theta_1..theta_n, dq_1..dq_n, dtheta_1..dtheta_n, tau_1..tau_n``."""
        return np.column_stack([self.t, self.q.T, self.theta.T, self.dq.T, self.dtheta.T, self.tau.T])

    def csv_header(self) -> str:
        """The CSV header matching :meth:`table`."""
        n = self.q.shape[0]
        cols = ["t"] + [f"{b}_{i + 1}" for b in ("q", "theta", "dq", "dtheta", "tau") for i in range(n)]
        return ",".join(cols)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """B runs side by side; arrays have shape (B, n, T)."""

    law: LawName | str
    """The control law (a :class:`LawName`, or a user law's name)."""
    scenario: Scenario
    """The common scenario (structure and defaults)."""
    t: np.ndarray
    """Tick times, shape (T,) [s]."""
    q: np.ndarray
    """Link positions (B, n, T) [rad]."""
    theta: np.ndarray
    """Motor positions (B, n, T) [rad]."""
    dq: np.ndarray
    """Link velocities (B, n, T) [rad/s]."""
    dtheta: np.ndarray
    """Motor velocities (B, n, T) [rad/s]."""
    tau: np.ndarray
    """Applied torque (B, n, T) [Nm]."""
    saturated: np.ndarray
    """Clipping flags (B, n, T)."""
    qd: np.ndarray
    """Set points (B, n) [rad]."""
    q0: np.ndarray
    """Initial positions (B, n) [rad]."""

    def __len__(self) -> int:
        return self.q.shape[0]

    def indexes(self, config: MetricConfig = MetricConfig()) -> dict[str, np.ndarray]:
        """All indexes as arrays: per joint (B, n), per run (B,) (:func:`~fjr_symbolic.metrics.index_arrays`)."""
        return index_arrays(self.t, self.q, self.q0, self.qd, self.tau, self.saturated, config)

    def result(self, b: int) -> SimResult:
        """Run ``b`` as a :class:`SimResult`."""
        return SimResult(self.law, self.scenario, self.t, self.q[b], self.theta[b], self.dq[b], self.dtheta[b],
                         self.tau[b], self.saturated[b], self.qd[b], self.q0[b])


class Simulator:
    """Firmware-rate closed loop of one robot, law and scenario structure (compiled once).

    Parameters
    ----------
    robot : RobotDescription
        The controller's (nominal) robot; also the default plant.
    law : LawSpec, LawName or str
        A built-in law by name, or any law's spec (a user's law file: :func:`fjr_symbolic.laws.load_law_file`).
    scenario : Scenario
        Structural fields fix the compiled code; numeric fields are the defaults of :meth:`run`.
    backend : Backend
        ``AUTO`` (compiled if a C compiler exists), ``COMPILED`` or ``INTERPRETED``.
    threads : int
        Threads of :meth:`run_batch`.

    Notes
    -----
    One object owns preallocated input/output buffers: do not call :meth:`run` or
    :meth:`run_batch` of the *same* object from several Python threads at once (use one
    Simulator per thread; they share the compiled library through the disk cache).
    """

    def __init__(self, robot: Robot, law: LawLike, scenario: Scenario,
                 backend: Backend | str = Backend.AUTO, threads: int = DEFAULT_THREADS) -> None:
        self.robot = robot
        self.spec = law_spec(law)
        self.law = law_key(self.spec)
        if scenario.n != robot.n:
            raise FJRInputError(scenario.source, "qd", f"needs {robot.n} entries (one per joint), got {scenario.n}")
        self.scenario = scenario
        self.threads = threads
        self.layout = StateLayout(robot.n)
        self.ideal = uses_ideal_sensors(robot, scenario)
        self.gain_names = gain_names(self.spec)
        self.gain_size = sum(gain_sizes(self.spec, robot.n).values())
        self._controller = build_model(robot) if is_designed(self.spec) else None
        self._tick: ca.Function | None = None
        self._batch: dict[int, BufferedCall] = {}
        description = {
            "robot": {"gravity": robot.gravity, "joints": [repr(j) for j in robot.joints],
                      "sensors": repr(robot.sensors), "friction": repr(robot.friction)},
            "law": self.spec.name, "law_file": self.spec.digest, "scheme": scenario.scheme.value,
            "ticks": scenario.ticks, "substeps": scenario.substeps_for(self.spec), "ideal": self.ideal,
            "newton_cap": scenario.newton_cap, "egc_exact_state": scenario.egc_exact_state}
        if isinstance(robot, UrdfRobotDescription):
            description["urdf"] = {"digest": robot.digest, "joints": list(robot.joint_names),
                                   "gravity": list(robot.gravity_vector)}
        self.horizon, self.load_info = obtain("fjr_horizon", description, self._build_horizon, Backend(backend))
        self._single = BufferedCall(self.horizon)

    # ----------------------------------------------------------------- building
    def tick_function(self) -> ca.Function:
        """The one-tick step ``fjr_tick_<law>`` (SX, named I/O, see :func:`~fjr_symbolic.sim.closed_loop.build_tick`).

        State layout: :class:`~fjr_symbolic.sim.closed_loop.StateLayout` (q, theta, dq,
        dtheta, z, qbar, q_meas, theta_meas, dq_meas, dtheta_meas).  The sampled closed loop
        linearised at its equilibrium is :func:`fjr_symbolic.linear.linearise`.
        """
        if self._tick is None:
            self._tick = build_tick(self.robot, self.spec, self.scenario)
        return self._tick

    def tick_inputs(self, gains: GainsLike, plant: Robot | np.ndarray | None = None,
                    t: float = 0.0) -> dict[str, np.ndarray]:
        """Numeric inputs of :meth:`tick_function` except ``xc`` (from the scenario and the robot)."""
        inputs = {**self.default_inputs(), "plant": self.plant_vector(plant)}
        inputs["gains"] = self.parameters(self.gains_vector(gains), inputs["qd"])
        inputs.pop("x0")
        return {"t": np.array([t]), **inputs}

    def _build_horizon(self) -> ca.Function:
        return build_horizon(self.tick_function(), self.robot.n, self.scenario.ticks, self.ideal)

    @property
    def t(self) -> np.ndarray:
        """Tick times [s]."""
        return np.arange(self.scenario.ticks) * self.scenario.dt

    # ----------------------------------------------------------------- inputs
    def gains_vector(self, gains: GainsLike) -> np.ndarray:
        """The gains vector (:func:`fjr_symbolic.laws.gain_names` order) of gains, a GainSet or a raw vector."""
        if isinstance(gains, GainSet):
            gains = gains.for_law(self.spec.name, self.robot.n)
        if self.spec.gains_class is not None and isinstance(gains, self.spec.gains_class):
            return gain_vector(self.spec, gains, self.robot.n)
        if isinstance(gains, LawGains):
            raise FJRInputError("<api>", "gains", f"{self.spec.name} needs its own gains, got those of {gains.law}")
        vec = np.asarray(gains, dtype=float).ravel()
        if vec.size != self.gain_size:
            raise FJRInputError("<api>", "gains", f"{self.spec.name} needs {self.gain_size} values "
                                f"({', '.join(self.gain_names)}), got {vec.size}")
        return vec

    def parameters(self, gains: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The horizon's ``gains`` input (the law Function's parameters) for gains vectors (G,) or (G, B)
        at set points (n,) or (n, B): the identity, or LQR's design (:func:`fjr_symbolic.linear.law_parameters`
        on the nominal model at each column's set point and the scenario's dt)."""
        if self._controller is None:
            return gains
        G = np.asarray(gains, dtype=float)
        cols = G.reshape(G.shape[0], -1).T
        qds = np.asarray(qd, dtype=float).reshape(self.robot.n, -1).T
        qds = np.broadcast_to(qds, (max(cols.shape[0], qds.shape[0]), self.robot.n))
        cols = np.broadcast_to(cols, (qds.shape[0], cols.shape[1]))
        P = law_parameters(self.spec, self._controller, cols, qds, self.scenario.dt).T
        return P[:, 0] if G.ndim == 1 and P.shape[1] == 1 else P

    def plant_vector(self, plant: Robot | np.ndarray | None) -> np.ndarray:
        """The ``plant`` input: the robot's parameters, another robot's, or a raw vector."""
        if plant is None:
            return plant_parameters(self.robot)
        if isinstance(plant, (RobotDescription, UrdfRobotDescription)):
            if type(plant) is not type(self.robot):
                raise FJRInputError(plant.source, "urdf", "plant and controller must both be planar or both URDF")
            if plant.n != self.robot.n:
                raise FJRInputError(plant.source, "joint", f"plant has {plant.n} joints, the controller {self.robot.n}")
            return plant_parameters(plant)
        vec = np.asarray(plant, dtype=float).ravel()
        if vec.size != self.horizon.nnz_in("plant"):
            raise FJRInputError("<api>", "plant", f"needs {self.horizon.nnz_in('plant')} values, got {vec.size}")
        return vec

    def default_inputs(self) -> dict[str, np.ndarray]:
        """Every horizon input except ``gains`` from the robot and the scenario."""
        sc, n = self.scenario, self.robot.n
        q0 = sc.q0_array()
        return {"x0": np.concatenate([q0, q0, np.zeros(2 * n)]), "qd": np.asarray(sc.qd),
                "plant": plant_parameters(self.robot),
                "disturbance": sc.disturbance_input(),
                "dt": np.array([sc.dt]), "tau_limit": self.robot.vector("torque_limit"),
                "resolution": resolution_vector(self.robot), "filter_tc": np.array([self.velocity_filter])}

    @property
    def velocity_filter(self) -> float:
        """The velocity low-pass time constant in use [s]: the scenario's, else the robot's sensors'."""
        return velocity_filter(self.robot, self.scenario)

    # ----------------------------------------------------------------- running
    def _check_overrides(self, overrides: Mapping[str, object]) -> None:
        """The time axis and the RK4 substeps are built from ``scenario.dt``: refuse another dt."""
        unknown = sorted(set(overrides) - set(HORIZON_INPUTS))
        if unknown:
            raise FJRInputError("<api>", unknown[0], f"is not an input of the horizon ({', '.join(HORIZON_INPUTS)})")
        if "dt" in overrides and not np.allclose(np.asarray(overrides["dt"], dtype=float), self.scenario.dt,
                                                 rtol=0, atol=1e-15):
            raise FJRInputError("<api>", "dt", f"the simulator was built for dt = {self.scenario.dt} s; "
                                "use a Simulator with scenario.with_(dt=...) for another period")

    def run(self, gains: GainsLike, plant: Robot | np.ndarray | None = None,
            **overrides: np.ndarray) -> SimResult:
        """One run.  ``overrides`` replace horizon inputs by name (e.g. ``tau_limit=...``, ``x0=...``)."""
        self._check_overrides(overrides)
        call = self._single
        inputs = {**self.default_inputs(), "plant": self.plant_vector(plant), **overrides}
        inputs["gains"] = self.parameters(self.gains_vector(gains), inputs["qd"])
        for name in HORIZON_INPUTS:
            call.set(name, inputs[name])
        call()
        traj = call.get("traj")
        return self._result(traj, inputs["qd"], inputs["x0"][: self.robot.n])

    def run_batch(self, gains: Sequence[GainsLike] | GainsLike,
                  plants: Sequence[Robot | np.ndarray | None] | None = None,
                  **overrides: np.ndarray) -> BatchResult:
        """B runs in one call of the mapped horizon (threads inside CasADi).

        ``gains`` is a list of B gain sets (or one, shared); ``plants`` a list of B plant
        vectors / robots (or ``None``: the nominal robot); ``overrides`` are (rows,) or
        (rows, B) arrays for other inputs (e.g. ``qd``).  B is the longest of the lists.
        """
        self._check_overrides(overrides)
        glist: list[GainsLike] = list(gains) if isinstance(gains, (list, tuple)) else [cast(GainsLike, gains)]
        plist = list(plants) if plants is not None else [None]
        B = max(len(glist), len(plist))
        for label, lst in (("gains", glist), ("plants", plist)):
            if len(lst) not in (1, B):
                raise FJRInputError("<api>", label, f"has {len(lst)} entries, expected 1 or {B}")
        if B not in self._batch:
            self._batch[B] = BufferedCall(mapped(self.horizon, B, self.threads))
        call = self._batch[B]
        base = self.default_inputs()
        base.update(overrides)
        base["gains"] = self.parameters(np.column_stack([self.gains_vector(g) for g in glist]), base["qd"])
        base["plant"] = np.column_stack([self.plant_vector(p) for p in plist])
        for name in HORIZON_INPUTS:
            call.set(name, base[name])
        call()
        T, n = self.scenario.ticks, self.robot.n
        traj = call.get("traj").reshape(6 * n, B, T).transpose(1, 0, 2)
        qd = np.broadcast_to(np.asarray(base["qd"], dtype=float).reshape(n, -1).T, (B, n)).copy()
        q0 = np.broadcast_to(np.asarray(base["x0"], dtype=float).reshape(4 * n, -1)[:n].T, (B, n)).copy()
        q, theta, dq, dtheta, tau, sat = self._split(traj)
        return BatchResult(self.law, self.scenario, self.t, q, theta, dq, dtheta, tau, sat, qd, q0)

    def _split(self, traj: np.ndarray) -> tuple[np.ndarray, ...]:
        n = self.robot.n
        blocks = [traj[..., i * n:(i + 1) * n, :].copy() for i in range(6)]
        blocks[5] = blocks[5] > 0.5
        return tuple(blocks)

    def _result(self, traj: np.ndarray, qd: np.ndarray, q0: np.ndarray) -> SimResult:
        q, theta, dq, dtheta, tau, sat = self._split(traj)
        return SimResult(self.law, self.scenario, self.t, q, theta, dq, dtheta, tau, sat,
                         np.asarray(qd, dtype=float).copy(), np.asarray(q0, dtype=float).copy())


def simulate(robot: Robot, law: LawLike, gains: GainsLike, scenario: Scenario,
             backend: Backend | str = Backend.AUTO) -> SimResult:
    """Convenience: build (or load) the simulator and run once."""
    return Simulator(robot, law, scenario, backend).run(gains)


__all__ = ["BatchResult", "LoadInfo", "SimResult", "Simulator", "simulate"]
