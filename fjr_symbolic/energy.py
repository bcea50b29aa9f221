"""Static link position, energies and equilibrium: eqs. (9)-(14), (30), (35), (51).

Expression builders take SX arguments and return SX expressions, so that the proof
obligations can feed them free symbols (e.g. ``q_bar`` as a symbol constrained by (9))
while the control laws feed them the Newton iterate.  :func:`energy_functions` wraps them
as named ``casadi.Function`` objects.
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.defaults import NEWTON_CAP
from fjr_symbolic.functions import named_function
from fjr_symbolic.model import FJRModel


def static_residual(model: FJRModel, qbar: ca.SX, theta: ca.SX) -> ca.SX:
    """Residual of (9): ``g(q_bar) - tau_c(theta - q_bar)`` [Nm] (= dU_t/dq at q_bar, (10))."""
    return model.at(model.g, q=qbar) - model.tau_c(theta - qbar)


def newton_qbar(model: FJRModel, theta: ca.SX, qbar0: ca.SX, tol: ca.SX, max_iter: ca.SX,
                cap: int = NEWTON_CAP) -> tuple[ca.SX, ca.SX, ca.SX]:
    """q_bar(theta) by the Newton iteration (11), warm-started, with a fixed worst case.

    ``cap`` iterations are unrolled (no data-dependent loop, so it generates to C).
    Iteration ``j`` is applied only while ``j <= max_iter`` and the previous step was not
    below ``tol`` (the paper's stopping rule ``||q_j - q_{j-1}|| < e``).

    Parameters
    ----------
    model : FJRModel
    theta : SX
        Motor positions [rad].
    qbar0 : SX
        Warm start (previous tick's q_bar) [rad].
    tol : SX
        Step-norm tolerance e [rad].
    max_iter : SX
        Largest number of iterations to apply (at most ``cap``).
    cap : int
        Unrolled iterations.

    Returns
    -------
    qbar, converged, iterations : SX
        The iterate, 1 if a step below ``tol`` was taken (else 0), iterations applied.
    """
    qbar = qbar0
    done = ca.SX(0)
    iters = ca.SX(0)
    for j in range(1, cap + 1):
        step = -ca.solve(model.J_t(qbar), static_residual(model, qbar, theta))
        active = ca.logic_and(j <= max_iter, ca.logic_not(done))
        qbar = qbar + ca.if_else(active, step, ca.SX.zeros(model.n))
        iters = iters + active
        done = ca.logic_or(done, ca.logic_and(active, ca.norm_2(step) < tol))
    return qbar, done, iters


def J_qbar(model: FJRModel, qbar: ca.SX) -> ca.SX:
    """``J_qbar = J_t(q_bar)^{-1} J_c``, eq. (14), so that ``q_bar' = J_qbar theta'`` (13)."""
    return ca.solve(model.J_t(qbar), model.J_c)


def link_energy(model: FJRModel, q: ca.SX, dq: ca.SX, theta: ca.SX, qbar: ca.SX) -> ca.SX:
    """Link-side energy H, eq. (30): ``1/2 q'^T M q' + U_t(q, theta) - U_t(q_bar, theta)`` [J]."""
    kinetic = 0.5 * ca.dot(dq, ca.mtimes(model.at(model.M, q=q), dq))
    return kinetic + model.U_t(q, theta) - model.U_t(qbar, theta)


def proxy_errors(qd: ca.SX, qbar: ca.SX, ep: ca.SX) -> ca.SX:
    """``e_sigma = q_d - p = e_qbar - e_p``, eq. (19), with ``p = q_bar + e_p`` [rad]."""
    return qd - qbar - ep


def lyapunov(model: FJRModel, q: ca.SX, dq: ca.SX, theta: ca.SX, dtheta: ca.SX, qbar: ca.SX,
             ep: ca.SX, qd: ca.SX, Kp: ca.SX, Gamma: ca.SX, KH: ca.SX) -> ca.SX:
    """Lyapunov candidate V, eq. (35) [J].

    ``V = 1/2 K_H H^2 + 1/2 theta'^T J theta' + 1/2 e_p^T Kp e_p + ||Gamma e_sigma||_1``.
    """
    H = link_energy(model, q, dq, theta, qbar)
    e_sigma = proxy_errors(qd, qbar, ep)
    return (0.5 * KH * H ** 2 + 0.5 * ca.dot(dtheta, model.J * dtheta)
            + 0.5 * ca.dot(ep, Kp * ep) + ca.sum1(ca.fabs(Gamma * e_sigma)))


def theta_d(model: FJRModel, qd: ca.SX) -> ca.SX:
    """Motor position at the equilibrium, eq. (51): ``theta_d = q_d + K^{-1} g(q_d)`` [rad]."""
    return qd + model.at(model.g, q=qd) / model.K


def energy_functions(model: FJRModel, cap: int = NEWTON_CAP) -> dict[str, ca.Function]:
    """Named Functions ``qbar`` (11), ``J_qbar`` (14), ``H`` (30), ``V`` (35), ``theta_d`` (51)."""
    n = model.n
    q, dq, theta, dtheta = model.q, model.dq, model.theta, model.dtheta
    qbar, qbar0, ep, qd = (ca.SX.sym(s, n) for s in ("qbar", "qbar0", "ep", "qd"))
    tol, max_iter, KH = ca.SX.sym("newton_tol"), ca.SX.sym("newton_max_iter"), ca.SX.sym("KH")
    Kp, Gamma = ca.SX.sym("Kp", n), ca.SX.sym("Gamma", n)
    sol, ok, iters = newton_qbar(model, theta, qbar0, tol, max_iter, cap)
    return {
        "qbar": named_function("qbar", {"theta": theta, "qbar0": qbar0, "newton_tol": tol,
                                        "newton_max_iter": max_iter},
                               {"qbar": sol, "converged": ok, "iterations": iters}),
        "J_qbar": named_function("J_qbar", {"qbar": qbar}, {"J_qbar": J_qbar(model, qbar)}),
        "H": named_function("H", {"q": q, "dq": dq, "theta": theta, "qbar": qbar},
                            {"H": link_energy(model, q, dq, theta, qbar)}),
        "V": named_function("V", {"q": q, "dq": dq, "theta": theta, "dtheta": dtheta, "qbar": qbar,
                                  "ep": ep, "qd": qd, "Kp": Kp, "Gamma": Gamma, "KH": KH},
                            {"V": lyapunov(model, q, dq, theta, dtheta, qbar, ep, qd, Kp, Gamma, KH)}),
        "theta_d": named_function("theta_d", {"qd": qd}, {"theta_d": theta_d(model, qd)}),
    }
