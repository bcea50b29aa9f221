"""The one-tick closed loop of the firmware (SX) and the whole horizon by ``mapaccum``.

At tick k (time t_k = k dt) the step does, in this order::

    measure      encoders (quantise, backward-difference, low-pass) or the exact state
    law          tau = law(measured state, z, q_bar warm start, q_d, gains)   (Newton (11) inside)
    saturate     tau_m = clip(tau, -torque_limit, torque_limit)
    plant        RK4, `substeps` fixed steps of (1) over [t_k, t_k + dt), tau_m and the
                 external torque held constant (zero-order hold)
    law state    z <- z + dt z_dot  (e_p of the proxy laws, the PID integral),
                 q_bar warm start <- the Newton iterate

Who builds what:

* the **plant** is :func:`~fjr_symbolic.model.build_model` with ``symbolic=True`` (in the
  identical, faster form of :func:`fjr_symbolic.sim.plant.simulation_plant`): its
  physical parameters (``model.params``, order :func:`~fjr_symbolic.model.parameter_names`) are an
  *input* ``plant`` of the step, so one compiled function simulates every perturbed robot;
* the **controller** uses the nominal numeric model ``build_model(robot)`` (it knows the
  robot file's parameters, not the perturbed plant's);
* gains, set point, control period, disturbance, torque limits, encoder resolutions and
  the filter constant are inputs too.

EGC (52) needs q'' and q''' of the link, i.e. exact model knowledge and the full state;
with ``Scenario.egc_exact_state`` (the default) it reads the true plant state, not the
encoders, and computes q'' from the controller's model (which neglects tau_fl, like the paper).

Closed-loop state ``xc`` (length 10 n, see :class:`StateLayout`)::

    q, theta, dq, dtheta        true plant state                         [rad], [rad/s]
    z                           law state (e_p, or int (q_d - q) dt)     [rad], [rad s]
    qbar                        Newton warm start = last tick's q_bar    [rad]
    q_meas, theta_meas          last quantised positions (sensor memory) [rad]
    dq_meas, dtheta_meas        last filtered velocities (sensor memory) [rad/s]
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import LawLike, LawSpec, build_law_function, law_spec, param_sizes, split_params
from fjr_symbolic.model import FJRModel, build_model, parameter_vector, rk4_hold
from fjr_symbolic.robot import Robot, UrdfRobotDescription
from fjr_symbolic.sim.plant import push_torque, simulation_plant
from fjr_symbolic.sim.scenario import Case, Disturbance, Scenario
from fjr_symbolic.sim.sensors import encoder, initial_memory

STATE_BLOCKS = ("q", "theta", "dq", "dtheta", "z", "qbar", "q_meas", "theta_meas", "dq_meas", "dtheta_meas")
"""Blocks of the closed-loop state, n entries each, in this order."""

TICK_INPUTS = ("xc", "t", "qd", "gains", "plant", "disturbance", "dt", "tau_limit", "resolution", "filter_tc")
"""Inputs of the tick Function, in order."""


@dataclass(frozen=True)
class StateLayout:
    """Index map of the closed-loop state ``xc`` (10 blocks of n, :data:`STATE_BLOCKS`)."""

    n: int
    """Number of joints."""

    @property
    def size(self) -> int:
        """Length of ``xc``."""
        return len(STATE_BLOCKS) * self.n

    def block(self, name: str) -> slice:
        """Slice of one block, e.g. ``layout.block("z")``."""
        i = STATE_BLOCKS.index(name)
        return slice(i * self.n, (i + 1) * self.n)


plant_parameters = parameter_vector
"""The ``plant`` input of a robot: :func:`fjr_symbolic.model.parameter_vector` (names
:func:`fjr_symbolic.model.parameter_names`, the order of ``build_model(robot, symbolic=True).params``)."""


def resolution_vector(robot: Robot) -> np.ndarray:
    """The ``resolution`` input: motor then link encoder steps of theta and q [rad/count] (1 when no sensors);
    the motor step is ``2 pi / (counts per motor revolution x gear_ratio)``
    (:meth:`~fjr_symbolic.robot.SensorSpec.resolution`)."""
    if robot.sensors is None:
        return np.ones(2 * robot.n)
    motor, link = robot.sensors.resolution(robot.vector("gear_ratio"))
    return np.concatenate([motor, link])


def reads_exact_state(law: LawLike, scenario: Scenario) -> bool:
    """Whether the law reads the exact plant state whatever the sensors (EGC (52) with
    ``Scenario.egc_exact_state``: it needs the link acceleration and jerk from the full state)."""
    spec: LawSpec = law_spec(law)
    return spec.exact_state and scenario.egc_exact_state


def uses_ideal_sensors(robot: Robot, scenario: Scenario) -> bool:
    """Whether the controller sees the exact state (``--ideal`` or no ``[sensors]`` table)."""
    return scenario.ideal_sensors or robot.sensors is None


def velocity_filter(robot: Robot, scenario: Scenario) -> float:
    """The velocity low-pass time constant in use [s]: the scenario's, else the robot's ``[sensors]``, else 0."""
    if scenario.velocity_filter is not None:
        return float(scenario.velocity_filter)
    return robot.sensors.velocity_filter if robot.sensors is not None else 0.0


def _push(robot: Robot, plant: FJRModel, force: ca.SX, point: ca.SX) -> ca.SX:
    """The joint torques of a push on the last link; zero for a URDF arm (a push is planar-only)."""
    if isinstance(robot, UrdfRobotDescription):
        return ca.SX.zeros(plant.n)
    return push_torque(plant, force, point)


def plant_step(robot: Robot, plant: FJRModel, law: LawLike, scenario: Scenario, x: ca.SX, tau: ca.SX,
               t: ca.SX, dist: ca.SX | ca.DM, dt: ca.SX | float, p: ca.SX | ca.DM) -> ca.SX:
    """The plant state one control period after ``x`` under the held torque ``tau`` and the
    disturbance input ``dist`` (:meth:`~fjr_symbolic.sim.scenario.Scenario.disturbance_input`:
    joint torques and a push on the last link, on for the ticks with
    ``start <= t_k < start + duration``): fixed-step RK4 of (1) with the law's substeps.
    The simulator's tick and the processor-in-the-loop host (:mod:`fjr_symbolic.target.pil`) both use it."""
    n = robot.n
    tau_m, tau_e = ca.SX.sym("tau_m", n), ca.SX.sym("tau_ext", n)
    force, point = ca.SX.sym("force", 2), ca.SX.sym("point")
    rhs = named_function("fjr_plant_rhs", {"x": plant.state, "tau_m": tau_m, "tau_ext": tau_e, "force": force,
                                           "point": point, "plant": plant.params},
                         {"xdot": plant.rhs(tau_m, tau_e + _push(robot, plant, force, point))})
    # ticks with start <= t_k < start + duration (t_k = k dt), compared with a margin of 1e-9 of a
    # period against round-off in k dt, so that the first tick on is the first at or after start
    eps = 1e-9 * dt
    on = ca.logic_and(t >= dist[n] - eps, t < dist[n] + dist[n + 1] - eps)
    tau_ext = ca.if_else(on, dist[:n], ca.SX.zeros(n))
    push = ca.if_else(on, dist[n + 2:n + 4], ca.SX.zeros(2))
    substeps = scenario.substeps_for(law)
    return rk4_hold(rhs, x, dt / substeps, substeps, tau, tau_ext, push, dist[n + 4], p)


def build_tick(robot: Robot, law: LawLike, scenario: Scenario,
               quantised: bool = True) -> ca.Function:
    """The one-tick closed-loop step as a named SX Function ``fjr_tick_<law>``.

    Inputs (:data:`TICK_INPUTS`): ``xc`` (10 n, :class:`StateLayout`), ``t`` [s], ``qd``
    (n) [rad], ``gains`` (the law Function's parameters, :func:`fjr_symbolic.laws.param_names`: the
    gains, or LQR's designed L), ``plant`` (:func:`~fjr_symbolic.model.parameter_names`),
    ``disturbance`` (n + 5: per-joint external torque [Nm], start [s], duration [s], push
    F_x, F_y [N] on the last link and its point [fraction of the link], see
    :meth:`~fjr_symbolic.sim.scenario.Scenario.disturbance_input`),
    ``dt`` [s], ``tau_limit`` (n) [Nm], ``resolution`` (2 n: motor, link) [rad],
    ``filter_tc`` [s].

    Outputs: ``xc_next``, ``tau`` (applied, saturated), ``tau_raw`` (the law's),
    ``saturated`` (1 where ``|tau_raw| > tau_limit``), ``qbar``, ``converged``, ``H``.

    The structure (law, scheme, substeps, ideal sensors, Newton cap, EGC state source)
    comes from ``scenario``; everything numeric is an input.  ``quantised=False`` keeps the
    differenced (filtered) velocities but drops the quantiser (for linearisation).
    """
    spec = law_spec(law)
    n = robot.n
    if scenario.n != n:
        raise ValueError(f"scenario has {scenario.n} joints, robot {n}")
    if isinstance(robot, UrdfRobotDescription) and scenario.case is Case.DISTURBANCE \
            and scenario.disturbance in (Disturbance.FORCE, Disturbance.COUPLE):
        what = "a push on the last link (force)" if scenario.disturbance is Disturbance.FORCE else \
            "a couple on a link (couple)"
        raise FJRInputError(scenario.source, "disturbance", f"{what} needs a planar chain; "
                                                            "use the joint disturbance for a URDF arm")
    ideal = uses_ideal_sensors(robot, scenario)
    layout = StateLayout(n)
    controller = build_model(robot)
    plant = simulation_plant(robot)
    law_fn = build_law_function(controller, spec, scenario.scheme, scenario.newton_cap)

    xc = ca.SX.sym("xc", layout.size)
    t, dt, filter_tc = ca.SX.sym("t"), ca.SX.sym("dt"), ca.SX.sym("filter_tc")
    qd = ca.SX.sym("qd", n)
    sizes = param_sizes(spec, n)
    gains = ca.SX.sym("gains", sum(sizes.values()))
    p = ca.SX.sym("plant", plant.params.numel())
    dist = ca.SX.sym("disturbance", n + 5)
    limit = ca.SX.sym("tau_limit", n)
    res = ca.SX.sym("resolution", 2 * n)
    blk = {name: xc[layout.block(name)] for name in STATE_BLOCKS}

    # measure
    if ideal:
        qm, thm, dqm, dthm = blk["q"], blk["theta"], blk["dq"], blk["dtheta"]
        mem = [qm, thm, dqm, dthm]
    else:
        link = encoder(blk["q"], res[n:], blk["q_meas"], blk["dq_meas"], dt, filter_tc, quantised)
        motor = encoder(blk["theta"], res[:n], blk["theta_meas"], blk["dtheta_meas"], dt, filter_tc, quantised)
        qm, thm, dqm, dthm = link.position, motor.position, link.velocity, motor.velocity
        mem = [link.memory_position, motor.memory_position, link.memory_velocity, motor.memory_velocity]
    if reads_exact_state(spec, scenario):
        qm, thm, dqm, dthm = blk["q"], blk["theta"], blk["dq"], blk["dtheta"]

    # law
    args = {"q": qm, "theta": thm, "dq": dqm, "dtheta": dthm, "z": blk["z"], "qbar0": blk["qbar"],
            "qd": qd, "dt": dt, **split_params(spec, gains, n)}
    out = law_fn.call(args)
    tau_raw = out["tau"]
    # written so that a non-finite law output stays non-finite (fmin/fmax would turn NaN into
    # -limit and hide a diverged run) and counts as saturated
    within = ca.fabs(tau_raw) <= limit
    tau = ca.if_else(within, tau_raw, ca.sign(tau_raw) * limit)
    saturated = ca.logic_not(within)

    # plant, zero-order hold
    x = ca.vertcat(blk["q"], blk["theta"], blk["dq"], blk["dtheta"])
    x = plant_step(robot, plant, spec, scenario, x, tau, t, dist, dt, p)

    z_next = blk["z"] + dt * out["z_dot"]
    xc_next = ca.vertcat(x, z_next, out["qbar"], *mem)
    inputs = dict(zip(TICK_INPUTS, (xc, t, qd, gains, p, dist, dt, limit, res, filter_tc)))
    return named_function(f"fjr_tick_{spec.name}", inputs,
                          {"xc_next": xc_next, "tau": tau, "tau_raw": tau_raw, "saturated": saturated,
                           "qbar": out["qbar"], "converged": out["converged"], "H": out["H"]}, cse=True)


HORIZON_INPUTS = ("x0", "qd", "gains", "plant", "disturbance", "dt", "tau_limit", "resolution", "filter_tc")
"""Inputs of the horizon Function, in order (``x0`` = q, theta, dq, dtheta at t = 0)."""


def build_horizon(tick: ca.Function, n: int, ticks: int, ideal: bool) -> ca.Function:
    """The whole run as one Function ``fjr_horizon``: ``mapaccum`` of the tick, never unrolled.

    Inputs :data:`HORIZON_INPUTS`; outputs ``traj`` (6 n x ticks: rows q, theta, dq, dtheta
    at t_k, then the applied tau_m and the saturation flag of tick k) and ``xc_final``.
    The initial closed-loop state is built inside: z = 0, q_bar warm start = q(0), sensor
    memory = quantised initial positions and zero velocities.
    """
    layout = StateLayout(n)
    acc = ca.SX.sym("acc", layout.size + 1)
    ins = {name: ca.SX.sym(name, *tick.size_in(name)) for name in TICK_INPUTS[2:]}
    xc, k = acc[:layout.size], acc[layout.size]
    res = tick.call({"xc": xc, "t": k * ins["dt"], **ins})
    y = ca.vertcat(xc[:4 * n], res["tau"], res["saturated"])
    step = named_function("fjr_step", {"acc": acc, **ins}, {"acc_next": ca.vertcat(res["xc_next"], k + 1), "y": y})
    loop = step.mapaccum("fjr_loop", ticks)

    mx = {name: ca.MX.sym(name, *tick.size_in(name)) for name in TICK_INPUTS[2:]}
    x0 = ca.MX.sym("x0", 4 * n)
    q0, th0 = x0[:n], x0[n:2 * n]
    mq, mdq = initial_memory(q0, mx["resolution"][n:], ideal)
    mth, mdth = initial_memory(th0, mx["resolution"][:n], ideal)
    xc0 = ca.vertcat(x0, ca.MX.zeros(n), q0, mq, mth, mdq, mdth, ca.MX(0))
    out = loop.call({"acc": xc0, **mx})
    final = out["acc_next"][:layout.size, -1]
    return named_function("fjr_horizon", {"x0": x0, **mx}, {"traj": out["y"], "xc_final": final})


def equilibrium_state(qd: np.ndarray, theta_d: np.ndarray) -> np.ndarray:
    """``xc`` at the equilibrium (51): q = q_d, theta = theta_d, at rest, z = 0, q_bar = q_d,
    sensor memory holding the same positions (exact, unquantised) and zero velocities."""
    qd, theta_d = np.asarray(qd, dtype=float), np.asarray(theta_d, dtype=float)
    n = qd.size
    layout = StateLayout(n)
    xc = np.zeros(layout.size)
    for name, value in (("q", qd), ("theta", theta_d), ("qbar", qd), ("q_meas", qd), ("theta_meas", theta_d)):
        xc[layout.block(name)] = value
    return xc
