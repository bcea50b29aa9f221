"""PD with on-line gravity compensation (``pd_ogc``) of De Luca, Siciliano and Zollo.

Source: A. De Luca, B. Siciliano, L. Zollo, "PD control with on-line gravity compensation for
robots with elastic joints: theory and experiments", Automatica 41 (2005) 1809-1819.

The gravity term is evaluated at ``theta_tilde = theta - K^{-1} g(q_d)``, a motor-side
signal that equals q_d at the equilibrium theta = theta_d (51): the compensation follows
the arm on line but needs no link measurement.

Stability condition (their Theorem 1): the equilibrium (q_d, theta_d) is globally
asymptotically stable if

.. math::

    \\lambda_{\\min}(K) > \\zeta_2, \\qquad K_p > 0, \\qquad K_d > 0

(the first is A1 of the workbench), zeta_2 the bound (6) on ||dg/dq||, for any positive
diagonal Kp.  ``fjr verify --law pd_ogc`` checks it on the law's own expression
(:mod:`fjr_symbolic.verify.practitioners`).
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.gains import LawName, PDOGCGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.laws.pd_cgc import pd_feedback
from fjr_symbolic.model import FJRModel


def theta_tilde(model: FJRModel, s: LawSignals) -> ca.SX:
    """``theta - K^{-1} g(q_d)`` [rad], where the gravity term is evaluated."""
    return s.theta - model.at(model.g, q=s.qd) / model.K


def pd_ogc(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """De Luca, Siciliano and Zollo's law.

    .. math::

        \\tau_m = K_p(\\theta_d - \\theta) - K_d\\dot\\theta + g(\\theta - K^{-1} g(q_d))
    """
    tau = pd_feedback(model, s) + model.at(model.g, q=theta_tilde(model, s))
    return LawOutput(tau=tau, z_dot=ca.SX.zeros(model.n), terms={})


SPEC = LawSpec(LawName.PD_OGC, "De Luca 2005", pd_ogc, uses_qbar=False, gains_class=PDOGCGains,
               title="De Luca, Siciliano, Zollo (2005): PD with on-line gravity compensation", substeps=8)
