
"""The common-Lyapunov certificate of the sampled closed loop (an LMI).

Near the equilibrium (51) every saturation of the laws is the identity, so the sampled
closed loop ``x+ = F(x)`` is, to first order, ``dx+ = A dx`` with ``A`` the tick map at the
equilibrium (:func:`fjr_symbolic.linear.linearise`; its modes: :mod:`fjr_symbolic.sim.modes`).
:func:`certify` looks for one quadratic Lyapunov function ``V = dx^T P dx`` common to a set
of such matrices ``A_i`` (the tuning robots), found by cvxpy::

      P > 0,   A_i^T P A_i <= r^2 P   for every i,

i.e. ``V`` shrinks by at least ``r^2`` per tick on every robot.  The smallest feasible
``r`` is found by bisection (the problem is quasi-convex in ``r``) and reported as the
certified continuous decay rate ``-ln(r) / dt`` [1/s] of ``||dx||_P``.

Numerics: at 1 kHz ``A = I + dt B`` and ``r^2 = 1 - c dt`` with ``c`` of order 1, so the
LMI is posed as ``(A^T P A - P) / dt + c P <= -eps I``, i.e.
``B^T P + P B + dt B^T P B + c P <= -eps I`` with ``B = (A - I) / dt`` formed in numpy;
this keeps its entries of the size of ``B`` instead of cancelling against 1.  The states
are rescaled by one common diagonal balancing of the ``B_i`` (a similarity, which does
not change the certificate).  ``P`` is normalised by ``P >= I``.

What it covers and what it does not (:data:`CERTIFICATE_SCOPE`, printed by ``fjr tune``):
it is *local* (the linearisation at the equilibrium, small deviations only), for the
*sampled* plants of the tuning set only (not the held-out robots, not every plant in the
uncertainty box), with every saturation *inactive* (sat = identity, so no statement about
large errors where the sliding-mode and torque bounds act), for the *viscous* plant (the
Coulomb and Stribeck terms are not linearised, :mod:`fjr_symbolic.linear`: the certificate
says nothing about them -- a falling Stribeck slope with an integrating controller can
sustain a limit cycle that no linear analysis sees), with *ideal sensors* (the encoders'
differences, filter and quantiser are not in ``A``), and it is *blind to K_H and rho* of
(29): the energy terms are third order at the equilibrium, so ``A`` and the certificate do
not change with them (``tests/tune/test_tune_linear.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from fjr_symbolic.sim import check_matrices, spectral_decay_rate

CERTIFICATE_SCOPE = ("scope of the certificate: local (linearised at the equilibrium), for the sampled tuning "
                     "plants only, with every saturation inactive, viscous friction only (nothing said about the "
                     "Coulomb and Stribeck terms), ideal sensors; "
                     "blind to K_H and rho of (29) (third order at the equilibrium)")
"""One line saying what the certificate covers and what it does not (module docstring)."""


@dataclass(frozen=True)
class Certificate:
    """Result of :func:`certify`."""

    certified: bool
    """A common quadratic Lyapunov function with ``r < 1`` was found."""
    r: float
    """Certified contraction factor of ``||dx||_P`` per tick (1.0 when not certified) [-]."""
    decay_rate: float
    """Certified continuous decay rate -ln(r) / dt [1/s] (0 when not certified)."""
    spectral_decay_rate: float
    """Upper bound from the eigenvalues, min_i -ln(max|eig A_i|) / dt [1/s]."""
    P: np.ndarray | None
    """The Lyapunov matrix in the original coordinates (``None`` when not certified)."""
    dt: float
    """Control period [s]."""
    solves: int
    """SDP solves spent in the bisection [-]."""


def _lmi_feasible(Bs: list[np.ndarray], dt: float, c: float, eps: float) -> np.ndarray | None:
    """A ``P >= I`` with ``B^T P + P B + dt B^T P B + c P <= -eps I`` for every B, or ``None``."""
    import cvxpy as cp  # 2 s to import: paid by the commands that certify, not by every user of tune

    m = Bs[0].shape[0]
    P = cp.Variable((m, m), symmetric=True)
    cons = [P >> np.eye(m)]
    for B in Bs:
        L = B.T @ P + P @ B + dt * (B.T @ P @ B) + c * P
        cons.append(0.5 * (L + L.T) << -eps * np.eye(m))
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return None
    if prob.status not in (cp.OPTIMAL,) or P.value is None:
        return None
    Pv = 0.5 * (P.value + P.value.T)
    # Verify in exact arithmetic of numpy, in the original discrete form, with a margin.
    if np.linalg.eigvalsh(Pv)[0] <= 0:
        return None
    return Pv


def _verify(A: list[np.ndarray], P: np.ndarray, r: float) -> bool:
    """Check ``A_i^T P A_i - r^2 P < 0`` numerically (largest eigenvalue of the normalised residual)."""
    L = np.linalg.cholesky(P)
    Li = np.linalg.inv(L)
    for a in A:
        M = Li @ a.T @ P @ a @ Li.T  # = L^-1 A^T P A L^-T, compare with r^2 I
        if np.linalg.eigvalsh(0.5 * (M + M.T))[-1] >= r * r:
            return False
    return True


def certify(A: Sequence[np.ndarray], dt: float, tol: float = 1e-3, max_solves: int = 30) -> Certificate:
    """Common quadratic Lyapunov function of ``dx+ = A_i dx`` for all i, with the best decay rate.

    .. math::

        P \\succ 0, \\qquad A_i^T P A_i \\preceq r^2 P \\quad (i = 1..N),
        \\qquad \\text{decay rate} = -\\ln(r) / dt

    Parameters
    ----------
    A : sequence of numpy.ndarray
        Closed-loop matrices (one per robot), same size.
    dt : float
        Control period [s].
    tol : float
        Relative accuracy of the bisection on the decay rate [-].
    max_solves : int
        Largest number of SDP solves.

    Returns
    -------
    Certificate
        ``certified=False`` (decay rate 0) when no common P exists with ``r < 1``, in
        particular whenever some ``A_i`` has an eigenvalue on or outside the unit circle.
    """
    mats = check_matrices(A, dt)
    m = mats[0].shape[0]
    spec = min(spectral_decay_rate(a, dt) for a in mats)
    fail = Certificate(False, 1.0, 0.0, spec, None, dt, 0)
    if not spec > 0:
        return fail
    Bs = [(a - np.eye(m)) / dt for a in mats]
    _, D = scipy.linalg.matrix_balance(sum(np.abs(b) for b in Bs), permute=False, separate=True)
    d = D[0] if isinstance(D, tuple) else np.diag(D)
    Bs = [b * d[None, :] / d[:, None] for b in Bs]  # D^-1 B D with D = diag(d)
    As = [np.eye(m) + dt * b for b in Bs]
    scale = max(float(np.max(np.abs(b))) for b in Bs)
    eps = 1e-7 * scale

    def c_of(rate: float) -> float:  # r = exp(-rate dt), c = (1 - r^2) / dt
        return -math.expm1(-2.0 * rate * dt) / dt

    solves = 0
    lo, hi = 0.0, spec  # certified rate lies in [0, spec]
    best_P: np.ndarray | None = None
    best_rate = 0.0
    # Is any decay certified at all?  Try a tiny rate first.
    trial = 1e-6 * spec
    P = _lmi_feasible(Bs, dt, c_of(trial), eps)
    solves += 1
    if P is None or not _verify(As, P, math.exp(-trial * dt)):
        return Certificate(False, 1.0, 0.0, spec, None, dt, solves)
    best_P, best_rate, lo = P, trial, trial
    while solves < max_solves and hi - lo > tol * max(lo, 1e-9):
        mid = 0.5 * (lo + hi)
        P = _lmi_feasible(Bs, dt, c_of(mid), eps)
        solves += 1
        if P is not None and _verify(As, P, math.exp(-mid * dt)):
            best_P, best_rate, lo = P, mid, mid
        else:
            hi = mid
    r = math.exp(-best_rate * dt)
    Dinv = np.diag(1.0 / d)
    P_orig = Dinv @ best_P @ Dinv  # dx = D y, V = y^T P y = dx^T D^-1 P D^-1 dx
    return Certificate(True, r, best_rate, spec, P_orig, dt, solves)
