"""Tomei's PD with constant gravity compensation (``pd_cgc``).

Source: P. Tomei, "A simple PD controller for robots with elastic joints", IEEE Transactions
on Automatic Control 36(10), 1208-1213, 1991.

Stability condition (Tomei's Theorem, as restated by A. De Luca, B. Siciliano, L. Zollo,
"PD control with on-line gravity compensation for robots with elastic joints: theory and
experiments", Automatica 41 (2005) 1809-1819, section 3): the equilibrium (q_d, theta_d) of
(1) under the law is globally asymptotically stable if

.. math::

    \\lambda_{\\min}\\begin{bmatrix} K & -K \\\\ -K & K + K_p \\end{bmatrix} > \\zeta_2, \\qquad K_d > 0,

with zeta_2 the bound (6) on ||dg/dq|| (then the potential
``U_g(q) + 1/2 (theta - q)^T K (theta - q) + 1/2 (theta_d - theta)^T Kp (theta_d - theta) - q^T g(q_d)``
is strictly convex with its only minimum at (q_d, theta_d), and the motor damping dissipates).
``fjr verify --law pd_cgc`` checks it on the law's own expression
(:mod:`fjr_symbolic.verify.practitioners`).
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.energy import theta_d
from fjr_symbolic.gains import LawName, PDCGCGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.model import FJRModel


def pd_feedback(model: FJRModel, s: LawSignals) -> ca.SX:
    """``Kp (theta_d - theta) - Kd theta'`` with theta_d = q_d + K^{-1} g(q_d) (51) [Nm]."""
    return s.gains["Kp"] * (theta_d(model, s.qd) - s.theta) - s.gains["Kd"] * s.dtheta


def pd_cgc(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """Tomei's law.

    .. math::

        \\tau_m = K_p(\\theta_d - \\theta) - K_d\\dot\\theta + g(q_d), \\qquad \\theta_d = q_d + K^{-1} g(q_d)
    """
    tau = pd_feedback(model, s) + model.at(model.g, q=s.qd)
    return LawOutput(tau=tau, z_dot=ca.SX.zeros(model.n), terms={})


SPEC = LawSpec(LawName.PD_CGC, "Tomei 1991", pd_cgc, uses_qbar=False, gains_class=PDCGCGains,
               title="Tomei (1991): PD with constant gravity compensation g(q_d)", substeps=8)
