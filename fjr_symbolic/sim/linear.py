"""The sampled closed loop linearised at its equilibrium, batched over robots and gains.

The simulator's one-tick step (:func:`fjr_symbolic.sim.closed_loop.build_tick`, ideal
sensors so that the quantiser does not cut the derivative) maps the closed-loop state
``xc`` to the next tick's.  The dynamic part of ``xc`` is kept::

    q, theta, dq, dtheta      plant                      (groups "link", "motor")
    z                         e_p or the PID integral     (group "proxy"; dropped for EGC, which ignores it)
    qbar                      Newton warm start          (group "newton"; only for the proxy laws)

(the sensor memory is a pure copy with ideal sensors and never feeds back).  For each
(plant parameters, gains, set point) column the equilibrium ``x* = F(x*)`` is found by
Newton's method on ``F(x) - x`` from ``q = q_d``, ``theta = q_d + K^{-1} g(q_d)`` (51),
``z = 0``, ``qbar = q_d`` -- the true equilibrium of the perturbed plant under the nominal
controller, which need not be ``q = q_d`` exactly -- and ``A = dF/dx`` there.  Near that
point every saturation is the identity (the ``saturated`` output is checked), so ``A``
is the matrix whose modes :mod:`fjr_symbolic.sim.modes` reports and whose common Lyapunov
function the tuner's certificate (:mod:`fjr_symbolic.tune.certificate`) searches.

Coulomb (and Stribeck) friction is a bounded dissipative nonlinearity, not a damper:
its smooth form ``F_c tanh(v / w)`` has the slope ``F_c / w`` at rest, set by the
smoothing width ``w`` alone (20 Nm s/rad on the built-in robot's motor 1, 200 times its
viscous term).  :meth:`LinearStep.linearise` therefore sets every ``*_coulomb`` entry of
the plant vectors to zero (:func:`without_coulomb`): the equilibrium is the same (the
Coulomb terms vanish at rest), and ``A`` holds the viscous friction only, so the modes and
the tuner's certificate do not depend on ``w`` (tested).  The Coulomb terms only remove
energy (A2 (15)), so they cannot destabilise what the linear part keeps stable, but the
linear decay rates are those of the viscous plant, without the help of friction.

This is the package's one linearisation of the closed loop; :func:`linear_step` caches one
:class:`LinearStep` per (robot, law, substeps, Newton cap) in a process.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fjr_symbolic.defaults import SIM_NEWTON_CAP
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import LawName
from fjr_symbolic.model import build_model, parameter_names
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim.closed_loop import StateLayout, active_blocks, build_tick
from fjr_symbolic.sim.scenario import Scenario


@dataclass(frozen=True)
class Linearisation:
    """Equilibria and closed-loop matrices of a batch of (plant, gains, q_d) columns."""

    x_eq: np.ndarray
    """Equilibrium states, shape (N, m)."""
    A: np.ndarray
    """Closed-loop matrices dF/dx at the equilibria, shape (N, m, m)."""
    ok: np.ndarray
    """Newton converged and no joint saturates at the equilibrium, shape (N,), bool."""
    groups: dict[str, list[int]]
    """State group -> indices in the reduced state (link, motor, proxy, newton)."""
    dt: float
    """Control period [s]."""


def state_blocks(law: LawName | str) -> tuple[str, ...]:
    """Closed-loop blocks kept in the linearisation for ``law`` (the simulator's active blocks, ideal sensors)."""
    return active_blocks(law, ideal=True)


def without_coulomb(plant: np.ndarray, robot: Robot) -> np.ndarray:
    """Plant parameter vectors (rows, :func:`~fjr_symbolic.model.parameter_names` order)
    with every ``motor_coulomb_i`` and ``link_coulomb_i`` set to 0 [Nm] (a copy)."""
    out = np.array(plant, dtype=float, copy=True)
    cols = [i for i, name in enumerate(parameter_names(robot)) if "_coulomb_" in name]
    out[..., cols] = 0.0
    return out


_GROUP = {"q": "link", "dq": "link", "theta": "motor", "dtheta": "motor", "z": "proxy", "qbar": "newton"}


class LinearStep:
    """The reduced one-tick map ``x -> (F(x), dF/dx, saturated)`` of a law on a robot.

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
        The controller's (nominal) robot; the plant's parameters are an input.
    law : LawName or str
    substeps, newton_cap : int
        As in :class:`~fjr_symbolic.sim.scenario.Scenario` (``substeps=None``: the simulator's default for the law).
    """

    def __init__(self, robot: Robot, law: LawName | str, substeps: int | None = None,
                 newton_cap: int = SIM_NEWTON_CAP) -> None:
        self.law = LawName(law)
        self.robot = robot
        n = self.n = robot.n
        layout = StateLayout(n)
        scenario = Scenario(qd=tuple([0.0] * n), ideal_sensors=True, substeps=substeps, newton_cap=newton_cap)
        tick = build_tick(robot, self.law, scenario)
        self.blocks = state_blocks(self.law)
        idx = np.concatenate([np.arange(layout.size)[layout.block(b)] for b in self.blocks])
        self.m = idx.size
        x = ca.SX.sym("x", self.m)
        full = ca.SX.zeros(layout.size)
        for b in ("q", "theta", "dq", "dtheta", "z", "qbar"):  # defaults: qbar <- q, z <- 0
            sl = layout.block(b)
            if b in self.blocks:
                k = self.blocks.index(b)
                full[sl] = x[k * n:(k + 1) * n]
            elif b == "qbar":
                full[sl] = x[:n]
        for b, src in (("q_meas", "q"), ("theta_meas", "theta"), ("dq_meas", "dq"), ("dtheta_meas", "dtheta")):
            full[layout.block(b)] = full[layout.block(src)]
        ins = {k: ca.SX.sym(k, *tick.size_in(k)) for k in ("qd", "gains", "plant", "dt", "tau_limit")}
        out = tick.call({"xc": full, "t": ca.SX(0), "disturbance": ca.SX.zeros(n + 5),
                         "resolution": ca.SX.ones(2 * n), "filter_tc": ca.SX(0), **ins})
        xn = out["xc_next"][idx.tolist()]
        self.fn = named_function("fjr_linear_step", {"x": x, **ins},
                                 {"x_next": xn, "A": ca.jacobian(xn, x), "saturated": ca.sum1(out["saturated"])})
        plant = build_model(robot, symbolic=True)
        q = ca.SX.sym("q", n)
        self.gravity = named_function("fjr_plant_gravity", {"q": q, "plant": plant.params},
                                      {"g": plant.at(plant.g, q=q), "K": plant.K})
        self.groups: dict[str, list[int]] = {}
        for k, b in enumerate(self.blocks):
            self.groups.setdefault(_GROUP[b], []).extend(range(k * n, (k + 1) * n))

    def initial_guess(self, qd: np.ndarray, plant: np.ndarray) -> np.ndarray:
        """Start of the equilibrium search per column: q_d, theta_d (51) of the plant, z = 0, qbar = q_d."""
        N, n = qd.shape[0], self.n
        out = self.gravity.map(N)(q=qd.T, plant=plant.T)
        g, K = np.array(out["g"]).T, np.array(out["K"]).T
        x = np.zeros((N, self.m))
        pos = {b: k for k, b in enumerate(self.blocks)}
        x[:, pos["q"] * n:(pos["q"] + 1) * n] = qd
        x[:, pos["theta"] * n:(pos["theta"] + 1) * n] = qd + g / K
        if "qbar" in pos:
            x[:, pos["qbar"] * n:(pos["qbar"] + 1) * n] = qd
        return x

    def linearise(self, qd: np.ndarray, gains: np.ndarray, plant: np.ndarray, dt: float, tau_limit: np.ndarray,
                  iterations: int = 12, tol: float = 1e-10) -> Linearisation:
        """Equilibria and ``A`` for N columns.

        Parameters
        ----------
        qd : (N, n) set points [rad]; gains : (N, G) the simulator's gain vectors;
        plant : (N, P) plant parameter vectors; dt : control period [s];
        tau_limit : (N, n) torque limits [Nm] (``inf`` allowed).
        iterations : Newton iterations on ``F(x) - x``; tol : convergence on ``|F(x) - x|``.

        The Coulomb levels of ``plant`` are set to zero first (:func:`without_coulomb`, module doc).
        """
        qd, gains, plant = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (qd, gains, plant))
        plant = without_coulomb(plant, self.robot)
        N = qd.shape[0]
        lim = np.broadcast_to(np.asarray(tau_limit, dtype=float), (N, self.n))
        lim = np.where(np.isfinite(lim), lim, 1e300)
        fmap = self.fn.map(N)
        x = self.initial_guess(qd, plant)
        eye = np.eye(self.m)
        args = {"qd": qd.T, "gains": gains.T, "plant": plant.T, "dt": dt, "tau_limit": lim.T}
        res = np.full(N, np.inf)
        for _ in range(iterations):
            out = fmap(x=x.T, **args)
            xn = np.array(out["x_next"]).T
            A = np.array(out["A"]).T.reshape(N, self.m, self.m).transpose(0, 2, 1)
            r = xn - x
            res = np.max(np.abs(r), axis=1)
            if np.all(res < tol):
                break
            step = _newton_steps(A - eye, r)
            x = x + np.where((res < tol)[:, None], 0.0, step)
        out = fmap(x=x.T, **args)
        xn = np.array(out["x_next"]).T
        A = np.array(out["A"]).T.reshape(N, self.m, self.m).transpose(0, 2, 1)
        res = np.max(np.abs(xn - x), axis=1)
        sat = np.array(out["saturated"]).ravel()
        ok = (res < 1e3 * tol) & (sat == 0) & np.all(np.isfinite(A), axis=(1, 2))
        return Linearisation(x_eq=x, A=A, ok=ok, groups=dict(self.groups), dt=float(dt))


def _newton_steps(D: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``-D_i^{-1} r_i`` per column; 0 where D_i is singular or anything is not finite."""
    step = np.zeros_like(r)
    good = np.all(np.isfinite(D), axis=(1, 2)) & np.all(np.isfinite(r), axis=1)
    with np.errstate(all="ignore"):
        try:
            step[good] = np.linalg.solve(D[good], -r[good][:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            for i in np.flatnonzero(good):
                try:
                    step[i] = np.linalg.solve(D[i], -r[i])
                except np.linalg.LinAlgError:
                    step[i] = 0.0
    return np.where(np.isfinite(step), step, 0.0)


@functools.lru_cache(maxsize=8)
def linear_step(robot: Robot, law: LawName, substeps: int, newton_cap: int) -> LinearStep:
    """The linearisable one-tick map of a law on a robot, built once per process."""
    return LinearStep(robot, law, substeps=substeps, newton_cap=newton_cap)
