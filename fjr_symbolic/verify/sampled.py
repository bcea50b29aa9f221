"""The sampled-data loop at the equilibrium (51): the verify branch's exact ZOH discretisation.

This is not the simulator's tick (no RK4, no substeps): the continuous plant (1) and the
law are linearised at the equilibrium (51) with CasADi Jacobians, the plant is discretised
exactly under the zero-order hold with ``scipy.linalg.expm`` of the augmented matrix, and
the proxy is updated as the firmware does it, ``e_p <- e_p + dt e_p'`` with the law's own
e_p' (explicit (25) or the implicit scheme).  The tick reads the exact state, computes
q_bar (Newton converged, see ``newton_cap``), applies tau at once and holds it for dt.

Friction is linearised with its **viscous part only**: the slope of tau_f outside the
Coulomb transition (at |v| = 50 w, where the tanh slope is below 1e-40 F/w).  The Coulomb
term F tanh(v / w), whose slope F / w at rest is stiction, not a damper, is omitted as a
bounded dissipative nonlinearity; the margins below never count on it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from fjr_symbolic.energy import J_qbar
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import LawSignals
from fjr_symbolic.model import FJRModel
from fjr_symbolic.verify.context import Context, timed
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]
FAR_SPEED = 50.0
"""Speed where the viscous slope is read, in Coulomb widths w [-]."""


@dataclass(frozen=True)
class Linearisation:
    """The loop at the equilibrium (51): plant ``x' = A x + B tau``, law ``tau = Tx x + Te e_p``."""

    A: np.ndarray
    """Plant, state (q, theta, q', theta') - equilibrium [SI]."""
    B: np.ndarray
    """Input matrix of the motor torque [SI]."""
    Tx: np.ndarray
    """Law torque per state deviation [SI]."""
    Te: np.ndarray
    """Law torque per e_p [Nm/rad]."""
    Zx: np.ndarray
    """e_p' per state deviation [SI]."""
    Ze: np.ndarray
    """e_p' per e_p [1/s]."""
    tau_eq: np.ndarray
    """Law torque at the equilibrium [Nm]."""
    viscous: np.ndarray
    """Viscous coefficients used (link, then motor) [Nm s/rad]."""


def viscous_slopes(m: FJRModel) -> tuple[np.ndarray, np.ndarray]:
    """Viscous coefficients of tau_fl and tau_fm: their slopes at |v| = FAR_SPEED w (Coulomb omitted)."""
    far = FAR_SPEED * m.coulomb_width * np.ones(m.n)
    bl = np.array(ca.evalf(ca.substitute(ca.jacobian(m.tau_fl, m.dq), m.dq, ca.DM(far))))
    bm = np.array(ca.evalf(ca.substitute(ca.jacobian(m.tau_fm, m.dtheta), m.dtheta, ca.DM(far))))
    return np.diag(bl).copy(), np.diag(bm).copy()


def linearisation(ctx: Context, qd: np.ndarray):
    """``dt -> Linearisation``: Jacobians of the plant (1) (viscous friction) and of the law at q = q_d,
    theta = theta_d (51), q_bar = q_d, e_p = 0 (one CasADi Function, evaluated per dt: the implicit
    scheme's law depends on dt)."""
    m = ctx.numeric
    n = m.n
    bl, bm = viscous_slopes(m)
    qbar = ca.SX.sym("qbar", n)
    s0 = ctx.signals(m)
    s = LawSignals(q=m.q, theta=m.theta, dq=m.dq, dtheta=m.dtheta, z=s0.z, qbar=qbar, qd=s0.qd, dt=s0.dt,
                   gains=s0.gains)
    out = ctx.law(m, s, ctx.options.scheme)
    tau, zdot = ctx.bind_gains(out.tau, s), ctx.bind_gains(out.z_dot, s)
    tau_m = ca.SX.sym("tau_m", n)
    f_link = m.tau_c(m.phi) - ca.mtimes(m.C, m.dq) - m.g - ca.DM(bl) * m.dq
    f_motor = (tau_m - ca.DM(bm) * m.dtheta - m.tau_c(m.phi)) / m.J
    x = ca.vertcat(m.q, m.theta, m.dq, m.dtheta)
    exprs = {"M": m.M, "dF": ca.jacobian(f_link, x), "dMot": ca.jacobian(f_motor, x),
             "B": ca.jacobian(f_motor, tau_m), "tau": tau,
             "Tx": ca.jacobian(tau, x), "Tq": ca.jacobian(tau, qbar), "Te": ca.jacobian(tau, s.z),
             "Zx": ca.jacobian(zdot, x), "Zq": ca.jacobian(zdot, qbar), "Ze": ca.jacobian(zdot, s.z),
             "Jq": J_qbar(m, qbar)}
    names = list(exprs)
    fn = named_function("verify_linearise", {"x": x, "tau_m": tau_m, "ep": s.z, "qbar": qbar, "qd": s.qd, "dt": s.dt},
                        exprs)
    thd = qd + np.array(ca.evalf(ca.substitute(m.g, m.q, ca.DM(qd)))).ravel() / np.array(ca.evalf(m.K)).ravel()
    x0 = np.concatenate([qd, thd, np.zeros(2 * n)])

    def at(dt: float) -> Linearisation:
        vals = {k: np.array(v) for k, v in zip(names, fn(x0, np.zeros(n), np.zeros(n), qd, qd, dt))}
        A = np.zeros((4 * n, 4 * n))
        A[:2 * n, 2 * n:] = np.eye(2 * n)
        A[2 * n:3 * n] = np.linalg.solve(vals["M"], vals["dF"])
        A[3 * n:] = vals["dMot"]
        B = np.zeros((4 * n, n))
        B[3 * n:] = vals["B"]
        chain = np.zeros((n, 4 * n))
        chain[:, n:2 * n] = vals["Jq"]  # q_bar(theta): d q_bar / d theta = J_qbar (13)
        return Linearisation(A=A, B=B, Tx=vals["Tx"] + vals["Tq"] @ chain, Te=vals["Te"],
                             Zx=vals["Zx"] + vals["Zq"] @ chain, Ze=vals["Ze"], tau_eq=vals["tau"].ravel(),
                             viscous=np.concatenate([bl, bm]))
    return at


def linearise(ctx: Context, qd: np.ndarray, dt: float) -> Linearisation:
    """:func:`linearisation` at one dt."""
    return linearisation(ctx, qd)(dt)


def exact_zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: ``expm([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, I]]``."""
    nx, nu = B.shape
    aug = np.zeros((nx + nu, nx + nu))
    aug[:nx, :nx], aug[:nx, nx:] = A, B
    e = scipy.linalg.expm(aug * dt)
    return e[:nx, :nx], e[:nx, nx:]


def sampled_loop(lin: Linearisation, dt: float) -> np.ndarray:
    """The tick map of (x, e_p): ZOH plant with tau_k = Tx x_k + Te e_p,k, then e_p += dt e_p'."""
    Phi, Gam = exact_zoh(lin.A, lin.B, dt)
    top = np.hstack([Phi + Gam @ lin.Tx, Gam @ lin.Te])
    bottom = np.hstack([dt * lin.Zx, np.eye(lin.Ze.shape[0]) + dt * lin.Ze])
    return np.vstack([top, bottom])


def spectral_radius(lin_at, dt: float) -> float:
    """Spectral radius of :func:`sampled_loop` at dt (``lin_at`` from :func:`linearisation`)."""
    return float(np.abs(np.linalg.eigvals(sampled_loop(lin_at(dt), dt))).max())


def largest_stable_dt(lin_at, hi: float = 1.0) -> float:
    """Largest dt such that the spectral radius stays below 1 on (0, dt]: a log-grid scan, then bisection."""
    prev = None
    for h in np.geomspace(1e-5, hi, 60):
        if spectral_radius(lin_at, h) >= 1:
            if prev is None:
                return 0.0
            lo, up = prev, h
            for _ in range(40):
                mid = math.sqrt(lo * up)
                lo, up = (mid, up) if spectral_radius(lin_at, mid) < 1 else (lo, mid)
            return lo
        prev = h
    return math.inf


@timed("sampled_data_stable", "discrete",
       "the loop linearised at (51), plant discretised exactly (ZOH at dt) with the firmware's proxy update, "
       "is Schur stable")
def sampled_data_stable(ctx: Context, done: Done):
    """Schur stability of the sampled-data loop at the set point (spectral radius < 1), and the largest dt.

    Linearised with the viscous friction only (see the module docstring); the torque limit
    must not bind at the equilibrium (checked).  The continuous-time loop's eigenvalues are
    reported alongside.
    """
    dt = ctx.options.dt
    qd = ctx.qd
    lin_at = linearisation(ctx, qd)
    lin = lin_at(dt)
    rho = spectral_radius(lin_at, dt)
    n = ctx.n
    cont = np.block([[lin.A + lin.B @ lin.Tx, lin.B @ lin.Te], [lin.Zx, lin.Ze]])
    re = float(np.linalg.eigvals(cont).real.max())
    dt_max = largest_stable_dt(lin_at)
    limit = np.asarray(ctx.numeric.torque_limit, float)
    unsat = bool(np.all(np.abs(lin.tau_eq) < limit))
    notes = [(f"q_d = {np.round(qd, 6).tolist()} rad, dt = {dt:g} s, scheme {ctx.options.scheme.value}, "
              f"{5 * n} states (q, theta, q', theta', e_p)"),
             "friction linearised viscous only (link " + ", ".join(f"{b:.3g}" for b in lin.viscous[:n]) +
             "; motor " + ", ".join(f"{b:.3g}" for b in lin.viscous[n:]) + " Nm s/rad); Coulomb omitted "
             "(stiction, a bounded dissipative nonlinearity, not a damper)",
             f"spectral radius {rho:.9f} (must be < 1)",
             "largest dt with spectral radius < 1 on (0, dt]: " + (f"{dt_max:.6g} s" if math.isfinite(dt_max)
                                                                    else "above 1 s"),
             f"continuous-time loop: largest real part of the eigenvalues {re:.4g} 1/s",
             f"|tau| at the equilibrium {np.abs(lin.tau_eq).max():.4g} Nm, below the torque limit: {unsat}"]
    ok = rho < 1 and unsat
    return "proof", max(0.0, rho - 1), ok, "; ".join(notes)


def static_torque_gain(lin: Linearisation) -> np.ndarray:
    """d q_static / d tau_err: the link offset a constant motor-torque error causes in the linear loop [rad/Nm]."""
    n = lin.B.shape[1]
    cont = np.block([[lin.A + lin.B @ lin.Tx, lin.B @ lin.Te], [lin.Zx, lin.Ze]])
    inp = np.vstack([lin.B, np.zeros((n, n))])
    return -np.linalg.solve(cont, inp)[:n]
