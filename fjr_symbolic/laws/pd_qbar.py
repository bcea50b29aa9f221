"""PD with gravity compensation at the static link position (``pd_qbar``) of Ott et al.

Source: C. Ott, A. Albu-Schaffer, A. Kugi, S. Stramigioli, G. Hirzinger, "A passivity based
Cartesian impedance controller for flexible joint robots - Part I: torque feedback and
gravity compensation", IEEE ICRA 2004, 2659-2665.

The gravity term is ``g(q_bar(theta))``, q_bar the link position at which the spring
balances gravity for the measured motor position, eq. (9), solved by the warm-started
Newton iteration (11) exactly as for PBC (28).  At rest q = q_bar, so the law is a PD on the
motor around an exactly compensated arm.

Stability condition: the equilibrium (q_d, theta_d) is globally asymptotically stable if
Kp > 0 and Kd > 0 with A1, ``lambda_min(K) > zeta_2`` (which makes q_bar(theta) unique and
the potential ``U_t(q, theta) - U_t(q_bar(theta), theta)`` plus the shaped motor potential
``1/2 (theta - theta_d)^T Kp (theta - theta_d) + U_t(q_bar(theta), theta)`` positive definite).
``fjr verify --law pd_qbar`` checks it on the law's own expression
(:mod:`fjr_symbolic.verify.practitioners`).
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.gains import LawName, PDQbarGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.laws.pd_cgc import pd_feedback
from fjr_symbolic.model import FJRModel


def pd_qbar_torque(model: FJRModel, s: LawSignals) -> ca.SX:
    """``Kp (theta_d - theta) - Kd theta' + g(q_bar)`` [Nm] (q_bar from the signals)."""
    return pd_feedback(model, s) + model.at(model.g, q=s.qbar)


def pd_qbar(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """Ott et al.'s law.

    .. math::

        \\tau_m = K_p(\\theta_d - \\theta) - K_d\\dot\\theta + g(\\bar q(\\theta))
    """
    return LawOutput(tau=pd_qbar_torque(model, s), z_dot=ca.SX.zeros(model.n), terms={})


SPEC = LawSpec(LawName.PD_QBAR, "Ott 2004", pd_qbar, uses_qbar=True, gains_class=PDQbarGains,
               title="Ott, Albu-Schaffer, Kugi, Stramigioli, Hirzinger (2004): PD with gravity at q_bar(theta)",
               substeps=8)
