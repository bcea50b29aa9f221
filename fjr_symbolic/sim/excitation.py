"""Rehearsing an identification experiment: a motor-side PD following a position reference.

The arm's existing position loop is modelled as a decentralised PD on the motor encoders,

.. math::

    \\tau_{m,i} = \\mathrm{clip}\\big(k_{p,i}(\\theta_{ref,i} - \\theta_{m,i})
                 + k_{d,i}(\\dot\\theta_{ref,i} - \\dot\\theta_{m,i}),\\ \\pm\\tau_{max,i}\\big),

with the quantised motor position and its backward difference (:mod:`fjr_symbolic.sim.sensors`),
the torque held over each control period and the plant (1) integrated by RK4
(:func:`fjr_symbolic.model.rk4_hold`, the same plant as the law simulator,
:func:`fjr_symbolic.sim.plant.simulation_plant`).  The whole run is one ``mapaccum``
(never unrolled) whose per-tick inputs are the reference and its velocity, compiled and
cached like the law simulator's horizon (:func:`fjr_symbolic.sim.compiled.obtain`).  The arm
starts at rest in static equilibrium at the first reference: the motor at ``theta_ref(0)``,
the link where the spring holds gravity, ``K (theta_ref(0) - q_0) = g(q_0)``
(:func:`static_equilibrium`; q_0 = theta_ref(0) where g vanishes, e.g. a planar chain
hanging at 0).

:func:`rehearse` returns what a data logger on the arm would record: the encoder readings
(quantised link and motor positions), the applied torque (optionally with seeded
Gaussian measurement noise) and, for checks, the true state.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from fjr_symbolic.checks import read_csv
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.model import build_model, rk4_hold
from fjr_symbolic.robot import Robot, UrdfRobotDescription
from fjr_symbolic.sim.batch import BufferedCall
from fjr_symbolic.sim.closed_loop import plant_parameters, resolution_vector
from fjr_symbolic.sim.compiled import Backend, obtain
from fjr_symbolic.sim.plant import simulation_plant
from fjr_symbolic.sim.sensors import quantise

REHEARSAL_SUBSTEPS = 2
"""RK4 substeps per control tick of the rehearsal (as PBC-LSE's runs: <= 1e-6 rad, see scenario.py)."""


@dataclass(frozen=True)
class PDGains:
    """Gains of the motor-side PD position loop, one entry per joint."""

    kp: tuple[float, ...]
    """Proportional gains k_p [Nm/rad] (> 0)."""
    kd: tuple[float, ...]
    """Derivative gains k_d [Nm s/rad] (>= 0)."""

    def __post_init__(self) -> None:
        if len(self.kp) != len(self.kd):
            raise FJRInputError("<api>", "kd", f"needs {len(self.kp)} entries like kp, got {len(self.kd)}")
        for v in self.kp:
            if not (np.isfinite(v) and v > 0):
                raise FJRInputError("<api>", "kp", f"entries must be finite and > 0, got {v!r}")
        for v in self.kd:
            if not (np.isfinite(v) and v >= 0):
                raise FJRInputError("<api>", "kd", f"entries must be finite and >= 0, got {v!r}")

    @staticmethod
    def default(robot: Robot, bandwidth_hz: float = 5.0, damping: float = 1.0) -> PDGains:
        """``k_p = J w^2``, ``k_d = 2 zeta J w`` (w = 2 pi ``bandwidth_hz``) from the robot's motor inertias."""
        w = 2 * np.pi * bandwidth_hz
        J = robot.vector("motor_inertia")
        return PDGains(tuple(float(x) for x in J * w ** 2), tuple(float(x) for x in 2 * damping * J * w))


@dataclass(frozen=True, eq=False)
class Rehearsal:
    """One rehearsed experiment at the control ticks t_k = k dt (t = 0 included)."""

    t: np.ndarray
    """Tick times (T,) [s]."""
    q: np.ndarray
    """True link positions (n, T) [rad]."""
    theta: np.ndarray
    """True motor positions (n, T) [rad]."""
    dq: np.ndarray
    """True link velocities (n, T) [rad/s]."""
    dtheta: np.ndarray
    """True motor velocities (n, T) [rad/s]."""
    q_meas: np.ndarray
    """Link encoder readings (n, T) [rad] (exact when the robot has no sensors)."""
    theta_meas: np.ndarray
    """Motor encoder readings (n, T) [rad]."""
    tau: np.ndarray
    """Applied torque of tick k (n, T) [Nm]."""
    tau_logged: np.ndarray
    """Logged torque: ``tau`` plus the measurement noise (n, T) [Nm]."""
    saturated: np.ndarray
    """Where the PD torque was clipped (n, T)."""

    def log_table(self, velocities: bool = False) -> tuple[str, np.ndarray]:
        """Header and rows of the identification log (``t, q_i, theta_i, [dq_i, dtheta_i,] tau_i``).

        Positions are the encoder readings, the torque the logged one; ``velocities`` adds
        the true velocities (a logger that has them).
        """
        n = self.q.shape[0]
        blocks = [("q", self.q_meas), ("theta", self.theta_meas)]
        if velocities:
            blocks += [("dq", self.dq), ("dtheta", self.dtheta)]
        blocks.append(("tau", self.tau_logged))
        header = ",".join(["t"] + [f"{b}_{i + 1}" for b, _ in blocks for i in range(n)])
        return header, np.column_stack([self.t, *(v.T for _, v in blocks)])


def _build_horizon(robot: Robot, ticks: int, ideal: bool) -> ca.Function:
    n = robot.n
    plant = simulation_plant(robot)
    x = ca.SX.sym("x", 4 * n)
    mem_th = ca.SX.sym("mem_theta", n)
    ref, dref = ca.SX.sym("theta_ref", n), ca.SX.sym("dtheta_ref", n)
    kp, kd = ca.SX.sym("kp", n), ca.SX.sym("kd", n)
    p = ca.SX.sym("plant", plant.params.numel())
    dt = ca.SX.sym("dt")
    limit, res = ca.SX.sym("tau_limit", n), ca.SX.sym("resolution", 2 * n)
    q, th = x[:n], x[n:2 * n]
    th_m = th if ideal else quantise(th, res[:n])
    q_m = q if ideal else quantise(q, res[n:])
    dth_m = (th_m - mem_th) / dt
    tau_raw = kp * (ref - th_m) + kd * (dref - dth_m)
    within = ca.fabs(tau_raw) <= limit
    tau = ca.if_else(within, tau_raw, ca.sign(tau_raw) * limit)
    tm, te = ca.SX.sym("tau_m", n), ca.SX.sym("tau_ext", n)
    rhs = named_function("fjr_plant_rhs", {"x": plant.state, "tau_m": tm, "tau_ext": te, "plant": plant.params},
                         {"xdot": plant.rhs(tm, te)})
    x_next = rk4_hold(rhs, x, dt / REHEARSAL_SUBSTEPS, REHEARSAL_SUBSTEPS, tau, ca.SX.zeros(n), p)
    acc = ca.vertcat(x, mem_th)
    step = named_function(
        "fjr_pd_step", {"acc": acc, "theta_ref": ref, "dtheta_ref": dref, "kp": kp, "kd": kd, "plant": p, "dt": dt,
                        "tau_limit": limit, "resolution": res},
        {"acc_next": ca.vertcat(x_next, th_m), "y": ca.vertcat(x, q_m, th_m, tau, ca.logic_not(within))}, cse=True)
    loop = step.mapaccum("fjr_pd_loop", ticks)
    mx = {name: ca.MX.sym(name, *step.size_in(name)) for name in step.name_in()[3:]}
    x0 = ca.MX.sym("x0", 4 * n)
    rtab, drtab = ca.MX.sym("theta_ref", n, ticks), ca.MX.sym("dtheta_ref", n, ticks)
    th0 = x0[n:2 * n]
    mem0 = th0 if ideal else mx["resolution"][:n] * ca.floor(th0 / mx["resolution"][:n] + 0.5)
    out = loop.call({"acc": ca.vertcat(x0, mem0), "theta_ref": rtab, "dtheta_ref": drtab, **mx})
    return named_function("fjr_pd_horizon", {"x0": x0, "theta_ref": rtab, "dtheta_ref": drtab, **mx},
                          {"traj": out["y"]})


def static_equilibrium(robot: Robot, theta: np.ndarray, iterations: int = 200) -> np.ndarray:
    """The link angles q with ``K (theta - q) = g(q)`` for motor angles ``theta`` [rad].

    Fixed-point iteration ``q <- theta - g(q) / K``: a contraction, since ``||J_g|| <= zeta_2 < min K``
    (A1), from ``q = theta``; stops when the step is below 1e-13 rad.
    """
    model = build_model(robot)
    g = named_function("fjr_gravity", {"q": model.q}, {"g": model.g})
    K = robot.vector("stiffness")
    theta = np.asarray(theta, dtype=float)
    q = theta.copy()
    for _ in range(iterations):
        new = theta - np.asarray(g(q)).ravel() / K
        if np.max(np.abs(new - q)) < 1e-13:
            return new
        q = new
    return q


def rehearse(robot: Robot, t: np.ndarray, theta_ref: np.ndarray, gains: PDGains | None = None,
             torque_noise: float = 0.0, seed: int = 0, backend: Backend | str = Backend.AUTO,
             source: str = "<api>") -> Rehearsal:
    """Run the motor-side PD along ``theta_ref`` on ``robot`` (module docstring).

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
        The simulated arm (its sensors table sets the encoder quantisation).
    t : (T,) array
        Evenly spaced reference times starting at 0 [s]; the control period is their step.
    theta_ref : (n, T) array
        Motor-position reference [rad]; its velocity is the central difference.
    gains : PDGains, optional
        Default :meth:`PDGains.default`.
    torque_noise : float
        Standard deviation of the logged-torque noise relative to each joint's RMS torque
        (0.005 = 0.5 %) [-].
    seed : int
        Seed of that noise.
    """
    t = np.asarray(t, dtype=float)
    ref = np.atleast_2d(np.asarray(theta_ref, dtype=float))
    n = robot.n
    if ref.shape != (n, t.size):
        raise FJRInputError(source, "theta_ref", f"needs shape ({n}, {t.size}), got {ref.shape}")
    _check_time(t, source)
    dt = float(t[1] - t[0])
    if not np.all(np.isfinite(ref)):
        raise FJRInputError(source, "theta_ref", "contains non-finite values")
    if not (np.isfinite(torque_noise) and torque_noise >= 0):
        raise FJRInputError(source, "torque_noise", f"must be >= 0, got {torque_noise!r}")
    gains = gains or PDGains.default(robot)
    if len(gains.kp) != n:
        raise FJRInputError(source, "kp", f"needs {n} entries, got {len(gains.kp)}")
    ideal = robot.sensors is None
    ticks = t.size
    description: dict[str, object] = {"kind": "pd_rehearsal", "n": n, "ticks": ticks, "ideal": ideal,
                                      "substeps": REHEARSAL_SUBSTEPS, "robot": [repr(j) for j in robot.joints],
                                      "friction": repr(robot.friction)}
    if isinstance(robot, UrdfRobotDescription):  # the chain's geometry is compiled into the plant
        description["urdf"] = {"digest": robot.digest, "joints": list(robot.joint_names),
                               "gravity": list(robot.gravity_vector)}
    fn, _ = obtain("fjr_pd_horizon", description, lambda: _build_horizon(robot, ticks, ideal), Backend(backend))
    call = BufferedCall(fn)
    q0 = static_equilibrium(robot, ref[:, 0])  # at rest: the motor at the first reference, the spring holding gravity
    x0 = np.concatenate([q0, ref[:, 0], np.zeros(2 * n)])
    inputs = {"x0": x0, "theta_ref": ref, "dtheta_ref": np.gradient(ref, dt, axis=1),
              "kp": np.asarray(gains.kp), "kd": np.asarray(gains.kd), "plant": plant_parameters(robot),
              "dt": np.array([dt]), "tau_limit": robot.vector("torque_limit"), "resolution": resolution_vector(robot)}
    for name, value in inputs.items():
        call.set(name, value)
    call()
    traj = call.get("traj").copy()
    q, th, dq, dth, qm, thm, tau, sat = (traj[i * n:(i + 1) * n] for i in range(8))
    noise = np.random.default_rng(seed).standard_normal(tau.shape) * torque_noise
    rms = np.sqrt(np.mean(tau ** 2, axis=1, keepdims=True))
    return Rehearsal(t=t, q=q, theta=th, dq=dq, dtheta=dth, q_meas=qm, theta_meas=thm, tau=tau,
                     tau_logged=tau + noise * rms, saturated=sat > 0.5)


def read_reference(path: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Read a reference file ``t, theta_ref_1..theta_ref_n`` (as ``fjr excitation`` writes it).

    Raises
    ------
    FJRInputError
        Naming the file and the column (or line) for an unreadable or non-UTF-8 file, a
        missing, unknown or repeated column, a line with more or fewer values than the
        header, a non-number, NaN or inf, fewer than 3 rows, or a time axis that does not
        start at 0 or increase evenly (:func:`~fjr_symbolic.checks.read_csv` reads the numbers).
    """
    expected = ["t"] + [f"theta_ref_{i + 1}" for i in range(n)]
    names, rows = read_csv(path, ", ".join(expected))
    for col in expected:
        if col not in names:
            raise FJRInputError(path, col, f"missing column (expected {', '.join(expected)})")
    extra = [c for c in names if c not in expected]
    if extra:
        raise FJRInputError(path, extra[0] or "<header>", f"unknown column (expected {', '.join(expected)})")
    if len(rows) < 3:
        raise FJRInputError(path, "<data>", f"needs at least 3 rows of {len(names)} values, got {len(rows)}")
    data = np.array(rows, dtype=float)
    t = data[:, names.index("t")]
    _check_time(t, path)
    ref = np.vstack([data[:, names.index(f"theta_ref_{i + 1}")] for i in range(n)])
    return t, ref


def _check_time(t: np.ndarray, source: str) -> None:
    """At least 3 samples, ``t[0] = 0``, increasing with an even step (1e-6 of it)."""
    if t.size < 3 or t[0] != 0.0:
        raise FJRInputError(source, "t", "needs at least 3 samples starting at t = 0")
    dt = float(t[1] - t[0])
    if not dt > 0 or np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        raise FJRInputError(source, "t", "must be evenly spaced and increasing")
