"""The sampled closed loop at its equilibrium: the package's one linearisation.

:func:`linearise` takes N columns of (set point, gains vector, plant parameters), finds each
column's equilibrium by Newton's method on the equations of :func:`~fjr_symbolic.linear.build_loop`
(started at ``q = q_d``, ``theta = theta_d`` (51) of the plant, ``z = 0``, ``q_bar = q_d``;
the equilibrium of a perturbed plant under the nominal controller need not be ``q = q_d``),
and returns the tick map to first order, ``dx_{k+1} = A dx_k``.  The firmware's tick reads
the state, computes tau (q_bar converged), holds tau for dt, and updates the law state
explicitly, ``z <- z + dt z'``; plant (1) is discretised **exactly** under that zero-order hold,

.. math::

    \\exp\\left(\\begin{bmatrix} A_c & B_c \\\\ 0 & 0 \\end{bmatrix} dt\\right)
    = \\begin{bmatrix} \\Phi & \\Gamma \\\\ 0 & I \\end{bmatrix}, \\qquad
    A = \\begin{bmatrix} \\Phi + \\Gamma T_x & \\Gamma T_z \\\\ dt\\, Z_x & I + dt\\, Z_z \\end{bmatrix}

(the simulator's RK4 substeps are its approximation).  With ``velocity_filter`` set, the law
reads the encoders' velocities as the firmware computes them (:mod:`fjr_symbolic.sim.sensors`,
without the quantiser): ``v_k = (1 - a) v_{k-1} + (a / dt)(x_k - x_{k-1})``,
``a = dt / (T_f + dt)``, so the previous positions and the filtered velocities are states too.

Scope: the modes and margins of ``A`` are those of the loop *linearised* at one equilibrium
(small deviations only), with every saturation inactive (checked: ``ok``), friction
**viscous only** (the Coulomb and Stribeck terms are not linearised, see
:mod:`fjr_symbolic.linear.loop`; what they do -- dissipate, or, with a falling Stribeck
slope, feed a limit cycle -- is outside this analysis), and ideal or unquantised sensors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fjr_symbolic.linear.loop import LinearLoop
from fjr_symbolic.linear.zoh import exact_zoh, expm  # noqa: F401 - expm is part of this module's interface


@dataclass(frozen=True)
class Linearisation:
    """Equilibria and sampled closed-loop matrices of N columns (:func:`linearise`)."""

    A: np.ndarray
    """Closed-loop tick maps at the equilibria, (N, m, m) [-, SI per state]."""
    x_eq: np.ndarray
    """Equilibria in the layout of ``A`` (q, theta, q', theta'[, z][, sensor memory]), (N, m) [SI]."""
    qbar_eq: np.ndarray
    """q_bar at the equilibria (the controller's (9); 0 for laws without it), (N, n) [rad]."""
    tau_eq: np.ndarray
    """The law's torque at the equilibria, (N, n) [Nm]."""
    ok: np.ndarray
    """Equilibrium found, torque within its limit there, every entry finite, (N,) [bool]."""
    converged: np.ndarray
    """Newton's residual met the tolerance, (N,) [bool]."""
    groups: dict[str, list[int]]
    """State group (link, motor, proxy, sensor) -> indices of ``A`` (for participation factors)."""
    dt: float
    """Control period [s]."""
    velocity_filter: float | None
    """Filter time constant T_f of the measured velocities [s] (``None``: ideal sensors)."""
    plant_A: np.ndarray
    """Continuous plant (1) with viscous friction, x = (q, theta, q', theta'), (N, 4n, 4n) [SI]."""
    plant_B: np.ndarray
    """Input matrix of the motor torque, (N, 4n, n) [SI]."""
    T_x: np.ndarray
    """Torque per measured state (q_bar(theta) chain included), (N, n, 4n) [SI]."""
    T_z: np.ndarray
    """Torque per law state, (N, n, nz) [SI] (nz = n, or 0 when z is not a state)."""
    Z_x: np.ndarray
    """Law-state rate per measured state, (N, nz, 4n) [SI]."""
    Z_z: np.ndarray
    """Law-state rate per law state, (N, nz, nz) [1/s]."""
    viscous: np.ndarray
    """Viscous coefficients used, link then motor, (N, 2n) [Nm s/rad]."""


def _columns(a: np.ndarray | float | None, N: int, width: int, name: str) -> np.ndarray:
    """``a`` as N rows of ``width`` (one row, or a scalar, is repeated; ``None`` is zeros)."""
    arr = np.zeros((N, width)) if a is None else np.asarray(a, dtype=float)
    arr = np.broadcast_to(arr, (width,)) if arr.ndim == 0 else arr
    arr = arr[None] if arr.ndim == 1 else arr
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] not in (1, N):
        raise ValueError(f"{name} must have {width} entries per column for {N} columns, got shape {arr.shape}")
    return np.broadcast_to(arr, (N, width))


def linearise(loop: LinearLoop, qd: np.ndarray, gains: np.ndarray, plant: np.ndarray | None, dt: float,
              tau_limit: np.ndarray | float = math.inf, velocity_filter: float | None = None,
              iterations: int = 20, tol: float = 1e-10) -> Linearisation:
    """Equilibria and tick maps ``A`` of N columns (module docstring).

    Parameters
    ----------
    loop : LinearLoop
        From :func:`~fjr_symbolic.linear.build_loop` or :func:`~fjr_symbolic.linear.robot_loop`.
    qd : (N, n) set points [rad]; gains : (N, G) gains vectors (:func:`fjr_symbolic.laws.gain_names`; a law
        with a design step is linearised at the parameters designed for each column's set point and dt);
    plant : (N, P) plant parameter vectors (``None`` for a numeric plant); dt : control period [s].
    tau_limit : (N, n) or (n,) torque limits [Nm] (``inf`` allowed).
    velocity_filter : float, optional
        ``None``: the law reads the exact state.  A time constant T_f >= 0 [s]: it reads the
        differenced, low-pass-filtered velocities of unquantised encoders.
    iterations, tol : Newton iterations, and the tolerance on the largest residual relative to
        ``1 + max |tau|`` [-] (the residuals are in Nm and rad/s).
    """
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
    if velocity_filter is not None and not (math.isfinite(velocity_filter) and velocity_filter >= 0):
        raise ValueError(f"velocity_filter must be a finite number >= 0 s, got {velocity_filter!r}")
    n = loop.n
    qd = np.atleast_2d(np.asarray(qd, dtype=float))
    N = qd.shape[0]
    qd = _columns(qd, N, n, "qd")
    gains = _columns(gains, N, loop.gain_size, "gains")
    if loop.design is not None:           # a law with a design step (LQR): its parameters at each set point
        gains = loop.design(gains, qd, float(dt))
    plant = _columns(plant, N, loop.plant_size, "plant")
    lim = _columns(tau_limit, N, n, "tau_limit")
    fmap = loop.fn.map(N)
    args = {"qd": qd.T, "gains": gains.T, "plant": plant.T, "dt": float(dt)}
    theta = np.array(loop.start.map(N)(qd=qd.T, plant=plant.T)["theta_d"]).T
    y = np.hstack([qd, theta] + ([np.zeros((N, n))] if loop.law_state else []) + ([qd] if loop.uses_qbar else []))
    ny = y.shape[1]
    for it in range(iterations + 1):
        out = fmap(y=y.T, **args)
        r = np.array(out["residual"]).T
        scale = 1 + np.max(np.abs(np.array(out["tau"])), axis=0)
        todo = ~(np.max(np.abs(r), axis=1) < tol * scale)
        if it == iterations or not np.any(todo):
            break
        y = y + np.where(todo[:, None], _newton_steps(_batch(out, "dresidual", N, ny, ny), r), 0.0)
    return _assemble(loop, out, y, ~todo, lim, float(dt), velocity_filter)


def _batch(out: dict, key: str, N: int, rows: int, cols: int) -> np.ndarray:
    """An (rows x cols) output of a mapped Function as (N, rows, cols) (CasADi stacks columns side by side)."""
    return np.array(out[key]).reshape(rows, N, cols).transpose(1, 0, 2) if rows * cols else np.zeros((N, rows, cols))


def _assemble(loop: LinearLoop, out: dict, y: np.ndarray, converged: np.ndarray, lim: np.ndarray, dt: float,
              velocity_filter: float | None) -> Linearisation:
    n, N = loop.n, y.shape[0]
    nz = n if loop.law_state else 0
    M, F_x = _batch(out, "M", N, n, n), _batch(out, "F_x", N, 2 * n, 4 * n)
    J = np.array(out["J"]).T
    with np.errstate(all="ignore"):
        Ac = np.zeros((N, 4 * n, 4 * n))
        Ac[:, :2 * n, 2 * n:] = np.eye(2 * n)
        Ac[:, 2 * n:3 * n] = _solve(M, F_x[:, :n])
        Ac[:, 3 * n:] = F_x[:, n:] / J[:, :, None]
        Bc = np.zeros((N, 4 * n, n))
        Bc[:, 3 * n:] = np.eye(n)[None] / J[:, :, None]
    T_x, Z_x = _batch(out, "T_x", N, n, 4 * n), _batch(out, "Z_x", N, n, 4 * n)[:, :nz]
    T_z, Z_z = _batch(out, "T_z", N, n, n)[:, :, :nz], _batch(out, "Z_z", N, n, n)[:, :nz, :nz]
    tau = np.array(out["tau"]).T
    finite = np.all(np.isfinite(Ac), axis=(1, 2)) & np.all(np.isfinite(Bc), axis=(1, 2))
    Phi, Gam = exact_zoh(np.where(finite[:, None, None], Ac, 0.0), np.where(finite[:, None, None], Bc, 0.0), dt)
    A, x_eq, groups = _tick_map(n, nz, Phi, Gam, T_x, T_z, Z_x, Z_z, dt, velocity_filter, y)
    A = np.where(finite[:, None, None], A, np.nan)
    ok = converged & np.all(np.abs(tau) <= lim, axis=1) & np.all(np.isfinite(A), axis=(1, 2))
    qbar = y[:, (2 * n + nz):(3 * n + nz)] if loop.uses_qbar else np.zeros((N, n))
    return Linearisation(A=A, x_eq=x_eq, qbar_eq=qbar, tau_eq=tau, ok=ok, converged=converged, groups=groups,
                         dt=dt, velocity_filter=velocity_filter, plant_A=Ac, plant_B=Bc, T_x=T_x, T_z=T_z, Z_x=Z_x,
                         Z_z=Z_z, viscous=np.array(out["viscous"]).T)


def _tick_map(n: int, nz: int, Phi: np.ndarray, Gam: np.ndarray, T_x: np.ndarray, T_z: np.ndarray,
              Z_x: np.ndarray, Z_z: np.ndarray, dt: float, velocity_filter: float | None,
              y: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, list[int]]]:
    """The tick map in the state (x, z[, s]) with its equilibrium and groups; s = (previous positions, velocities).

    The law reads ``m = Mx x + Ms s``: ``Mx = I`` and no s with ideal sensors; with the encoders
    the positions are exact and ``v = (a / dt)(P x - p) + (1 - a) v_prev``, and the memory
    becomes ``s+ = m`` (the positions and velocities the law read)."""
    N = Phi.shape[0]
    if velocity_filter is None:
        Mx, Ms = np.eye(4 * n), np.zeros((4 * n, 0))
    else:
        a = dt / (velocity_filter + dt)
        P = np.eye(2 * n, 4 * n)
        Mx = np.vstack([P, a / dt * P])
        Ms = np.block([[np.zeros((2 * n, 4 * n))], [-a / dt * np.eye(2 * n), (1 - a) * np.eye(2 * n)]])
    ns = Ms.shape[1]
    m = 4 * n + nz + ns
    A = np.zeros((N, m, m))
    GT = Gam @ T_x                                                        # (N, 4n, 4n)
    A[:, :4 * n, :4 * n] = Phi + GT @ Mx
    A[:, :4 * n, 4 * n:4 * n + nz] = Gam @ T_z
    A[:, :4 * n, 4 * n + nz:] = GT @ Ms
    A[:, 4 * n:4 * n + nz, :4 * n] = dt * Z_x @ Mx
    A[:, 4 * n:4 * n + nz, 4 * n:4 * n + nz] = np.eye(nz) + dt * Z_z
    A[:, 4 * n:4 * n + nz, 4 * n + nz:] = dt * Z_x @ Ms
    A[:, 4 * n + nz:, :4 * n] = Mx[:ns]            # the memory keeps what the law read: positions, velocities
    A[:, 4 * n + nz:, 4 * n + nz:] = Ms[:ns]
    x_eq = np.zeros((N, m))
    x_eq[:, :2 * n] = y[:, :2 * n]
    x_eq[:, 4 * n:4 * n + nz] = y[:, 2 * n:2 * n + nz]
    if ns:
        x_eq[:, 4 * n + nz:6 * n + nz] = y[:, :2 * n]
    blocks = [("link", 0), ("motor", n), ("link", 2 * n), ("motor", 3 * n)]
    blocks += [("proxy", 4 * n)] if nz else []
    blocks += [("sensor", 4 * n + nz + k * n) for k in range(4)] if ns else []
    groups: dict[str, list[int]] = {}
    for name, lo in blocks:
        groups.setdefault(name, []).extend(range(lo, lo + n))
    return A, x_eq, groups


def _solve(D: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``D_i^{-1} b_i`` per column, NaN where D_i is singular or not finite."""
    out = np.full(b.shape, np.nan)
    good = np.all(np.isfinite(D), axis=(1, 2)) & np.all(np.isfinite(b), axis=(1, 2))
    with np.errstate(all="ignore"):
        try:
            out[good] = np.linalg.solve(D[good], b[good])
        except np.linalg.LinAlgError:                                   # one singular column: one by one
            for i in np.flatnonzero(good):
                try:
                    out[i] = np.linalg.solve(D[i], b[i])
                except np.linalg.LinAlgError:
                    pass
    return out


def _newton_steps(D: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``-D_i^{-1} r_i`` per column; 0 where D_i is singular or anything is not finite."""
    step = _solve(D, -r[:, :, None])[:, :, 0]
    return np.where(np.isfinite(step), step, 0.0)


def continuous_matrix(lin: Linearisation) -> np.ndarray:
    """The continuous-time loop ``[[A_c + B_c T_x, B_c T_z], [Z_x, Z_z]]`` (ideal sensors), (N, 4n + nz, 4n + nz).

    Its eigenvalues are the loop's without sampling (the limit dt -> 0 of ``ln(eig A) / dt``)."""
    top = np.concatenate([lin.plant_A + lin.plant_B @ lin.T_x, lin.plant_B @ lin.T_z], axis=2)
    bottom = np.concatenate([lin.Z_x, lin.Z_z], axis=2)
    return np.concatenate([top, bottom], axis=1)


def static_torque_gain(lin: Linearisation) -> np.ndarray:
    """``d q_static / d tau_err``: the link offset a constant motor-torque error causes in the continuous loop,
    ``-[I 0] C^{-1} [B_c; 0]`` with C of :func:`continuous_matrix`, (N, n, n) [rad/Nm].

    ``inf`` where C is singular (a pure integrator in the loop: no static offset bounds the error)."""
    C = continuous_matrix(lin)
    n = lin.plant_B.shape[2]
    inp = np.concatenate([lin.plant_B, np.zeros((C.shape[0], C.shape[1] - lin.plant_B.shape[1], n))], axis=1)
    G = -_solve(C, inp)[:, :n]
    return np.where(np.isnan(G), np.inf, G)


def spectral_radius(A: np.ndarray) -> np.ndarray:
    """``max |eig A_i|`` per matrix (batched over leading axes) [-]."""
    return np.max(np.abs(np.linalg.eigvals(np.asarray(A, dtype=float))), axis=-1)


def largest_stable_dt(radius: Callable[[float], float], hi: float = 1.0) -> float:
    """Largest dt such that ``radius(h) < 1`` on (0, dt] (scanned on a log grid from 1e-5 s to ``hi``,
    then bisected geometrically, 40 steps); 0 if unstable at 1e-5 s, ``inf`` if stable up to ``hi`` [s]."""
    prev = None
    for h in np.geomspace(1e-5, hi, 60):
        if radius(float(h)) >= 1:
            if prev is None:
                return 0.0
            lo, up = prev, float(h)
            for _ in range(40):
                mid = math.sqrt(lo * up)
                lo, up = (mid, up) if radius(mid) < 1 else (lo, mid)
            return lo
        prev = float(h)
    return math.inf
