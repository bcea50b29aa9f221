"""PD with exact gravity cancellation (EGC), eq. (52).

EGC needs q'' and q''' (through g'(q), g''(q)): it takes them from the controller's model,
i.e. it assumes exact model knowledge and the full state, as the paper says; like the
paper it neglects the link friction tau_fl in that model.
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.gains import EGCGains, LawName
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.model import FJRModel


def gravity_derivatives(model: FJRModel) -> tuple[ca.SX, ca.SX]:
    """``g'(q) = J_g q'`` and ``g''(q) = d/dt(J_g q')`` along (1) without friction.

    Expressions in the model's state symbols; ``q''`` is the frictionless first line of (1).
    """
    g1 = ca.mtimes(model.J_g, model.dq)
    ddq = model.link_acceleration(friction=False)
    g2 = ca.mtimes(ca.jacobian(g1, model.q), model.dq) + ca.mtimes(ca.jacobian(g1, model.dq), ddq)
    return g1, g2


def egc(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """EGC control law, eq. (52).

    .. math::

        \\tau_m = g(q) + J K^{-1} \\ddot g(q) + K_p[q_d - \\theta + K^{-1} g(q)]
                  - K_d[\\dot\\theta - K^{-1} \\dot g(q)]
    """
    g1, g2 = gravity_derivatives(model)
    g, g1, g2 = (model.at(e, q=s.q, dq=s.dq, theta=s.theta, dtheta=s.dtheta) for e in (model.g, g1, g2))
    K = model.K
    tau_g = g + model.J / K * g2
    tau_0 = s.gains["Kp"] * (s.qd - s.theta + g / K) - s.gains["Kd"] * (s.dtheta - g1 / K)
    return LawOutput(tau=tau_g + tau_0, z_dot=ca.SX.zeros(model.n), terms={"tau_g": tau_g, "tau_0": tau_0})


SPEC = LawSpec(LawName.EGC, "(52)", egc, uses_qbar=False, gains_class=EGCGains,
               title="EGC: PD with exact gravity cancellation, eq. (52)", substeps=8, exact_state=True)
