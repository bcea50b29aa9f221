"""The LQR's design step: from the weights Q, R to the feedback L, on the plant linearised at (q_d, theta_d).

The controller's model (1) with viscous friction only (:mod:`fjr_symbolic.linear.plant`) is
linearised at rest at the equilibrium (51), ``q = q_d``, ``theta = theta_d = q_d + K^{-1} g(q_d)``:
``x' = A_c x + B_c tau_m`` with ``x = (q, theta, q', theta')``,

.. math::

    A_c = \\begin{bmatrix} 0 & I \\\\ M^{-1} \\partial F_l/\\partial x \\\\ J^{-1} \\partial F_m/\\partial x
    \\end{bmatrix}, \\qquad B_c = \\begin{bmatrix} 0 \\\\ 0 \\\\ 0 \\\\ J^{-1} \\end{bmatrix},

discretised exactly under the zero-order hold of dt, ``[Phi, Gamma] = expm([[A_c, B_c], [0, 0]] dt)``
(:func:`fjr_symbolic.linear.exact_zoh`), and L solves the discrete-time LQR

.. math::

    P = \\Phi^T P \\Phi - \\Phi^T P \\Gamma (R + \\Gamma^T P \\Gamma)^{-1} \\Gamma^T P \\Phi + Q, \\qquad
    L = (R + \\Gamma^T P \\Gamma)^{-1} \\Gamma^T P \\Phi

with ``scipy.linalg.solve_discrete_are`` (``Q = diag(Q)``, ``R = diag(R)``).
:func:`law_parameters` maps a law's gains vectors to the parameters its Function takes (the
identity for every law without a design step); the simulator, the linearisation and the C
generator call it.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import scipy.linalg

from fjr_symbolic.energy import theta_d
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import Design, LawLike, gain_sizes, law_spec
from fjr_symbolic.linear.plant import plant_forces
from fjr_symbolic.linear.zoh import exact_zoh
from fjr_symbolic.model import FJRModel


@functools.lru_cache(maxsize=16)
def plant_matrices(model: FJRModel) -> ca.Function:
    """``fjr_lqr_plant(qd) -> (A_c, B_c)``: the model (1), viscous friction only, linearised at (q_d, theta_d)."""
    n = model.n
    qd, tau_m = ca.SX.sym("qd", n), ca.SX.sym("tau_m", n)
    x, f_link, f_motor, _, _ = plant_forces(model, tau_m)
    F_x = ca.jacobian(ca.vertcat(f_link, f_motor), x)
    rest = {"q": qd, "theta": theta_d(model, qd), "dq": ca.SX.zeros(n), "dtheta": ca.SX.zeros(n)}
    F_x, M = (model.at(model.numeric(e), **rest) for e in (F_x, model.M))
    J = model.numeric(model.J)
    A = ca.vertcat(ca.horzcat(ca.SX.zeros(2 * n, 2 * n), ca.SX.eye(2 * n)), ca.solve(M, F_x[:n, :]),
                   F_x[n:, :] / ca.repmat(J, 1, 4 * n))
    B = ca.vertcat(ca.SX.zeros(3 * n, n), ca.diag(1 / J))
    return named_function("fjr_lqr_plant", {"qd": qd}, {"A_c": A, "B_c": B})


def discrete_plant(model: FJRModel, qd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)``: the linearised plant at (q_d, theta_d) under the exact zero-order hold of ``dt``."""
    out = plant_matrices(model)(qd=np.asarray(qd, dtype=float))
    return exact_zoh(np.array(out["A_c"]), np.array(out["B_c"]), float(dt))


def lqr_gain(model: FJRModel, qd: np.ndarray, dt: float, Q: np.ndarray, R: np.ndarray,
             source: str = "<api>") -> np.ndarray:
    """The LQR feedback ``L`` (n x 4 n) for set point ``qd``, period ``dt`` and diagonal weights (module docstring).

    Raises
    ------
    FJRInputError
        When the Riccati equation has no stabilising solution (or the weights are not positive).
    """
    n = model.n
    Q, R = np.asarray(Q, dtype=float).ravel(), np.asarray(R, dtype=float).ravel()
    if Q.size != 4 * n or R.size != n or not (np.all(Q > 0) and np.all(R > 0)):
        raise FJRInputError(source, "lqr", f"needs Q > 0 with {4 * n} entries and R > 0 with {n}, "
                                           f"got {Q.size} and {R.size}")
    Phi, Gam = discrete_plant(model, qd, dt)
    try:
        P = scipy.linalg.solve_discrete_are(Phi, Gam, np.diag(Q), np.diag(R))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise FJRInputError(source, "lqr", f"no stabilising solution of the Riccati equation at q_d = "
                                           f"{np.round(qd, 6).tolist()}, dt = {dt:g} s: {exc}") from None
    return np.linalg.solve(np.diag(R) + Gam.T @ P @ Gam, Gam.T @ P @ Phi)


def law_parameters(law: LawLike, model: FJRModel, gains: np.ndarray, qd: np.ndarray, dt: float) -> np.ndarray:
    """The law Function's parameter vectors for gains vectors ``gains`` (N, G) at set points ``qd`` (N, n) or (n,).

    The identity for a law without a design step; for the LQR, ``L`` (n x 4 n, column-major)
    from ``Q``, ``R`` by :func:`lqr_gain` at each column's set point (each distinct column
    designed once), on ``model`` (the controller's: the nominal robot, never a perturbed plant).
    """
    spec = law_spec(law)
    gains = np.asarray(gains, dtype=float)
    if spec.design is Design.NONE:
        return gains
    one = gains.ndim == 1
    G = np.atleast_2d(gains)
    n = model.n
    Qd = np.broadcast_to(np.atleast_2d(np.asarray(qd, dtype=float)), (G.shape[0], n))
    sizes = gain_sizes(spec, n)
    q_len = sizes["Q"]
    out = np.empty((G.shape[0], 4 * n * n))
    done: dict[bytes, np.ndarray] = {}
    for i, (g, q) in enumerate(zip(G, Qd)):
        key = np.concatenate([g, q]).tobytes()
        if key not in done:
            done[key] = lqr_gain(model, q, dt, g[:q_len], g[q_len:q_len + sizes["R"]]).ravel(order="F")
        out[i] = done[key]
    return out[0] if one else out
