"""PBC with link-side energy feedback (PBC-LSE), eq. (29) with (25), (30), (32)."""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.energy import J_qbar, link_energy
from fjr_symbolic.gains import LawName, PBCLSEGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme, proxy
from fjr_symbolic.model import FJRModel


def energy_rate_term(s: LawSignals) -> ca.SX:
    """``u_i = -rho_i theta'_i sum_j q'_j^2``, eq. (32) [Nm]; ``theta'^T u <= 0`` (33)."""
    return -s.gains["rho"] * s.dtheta * ca.sumsqr(s.dq)


def pbc_lse(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """PBC-LSE control law, eq. (29).

    .. math::

        \\tau_m = -K_H H \\tau_c(\\phi) + K_H H g(\\bar q) + \\tau_c(\\phi) + u
                  + J_{\\bar q}^T \\Gamma\\,\\mathrm{sat}[\\Gamma^{-1}(K_d S^{-1}\\psi + K_p e_p)]
                  - K_m \\dot\\theta
    """
    y, ep_dot, p = proxy(model, s, scheme)
    H = link_energy(model, s.q, s.dq, s.theta, s.qbar)
    KH = s.gains["KH"]
    tau_c = model.tau_c(s.theta - s.q)
    u = energy_rate_term(s)
    proxy_torque = ca.mtimes(J_qbar(model, s.qbar).T, s.gains["Gamma"] * y)
    tau = (-KH * H * tau_c + KH * H * model.at(model.g, q=s.qbar) + tau_c + u
           + proxy_torque - s.gains["Km"] * s.dtheta)
    return LawOutput(tau=tau, z_dot=ep_dot, terms={"H": H, "u": u, "sat": y, "psi": p,
                                                    "proxy_torque": proxy_torque})


SPEC = LawSpec(LawName.PBC_LSE, "(29)", pbc_lse, uses_qbar=True, gains_class=PBCLSEGains,
               title="PBC-LSE: proxy-based sliding mode control with link-side energy feedback, eq. (29)",
               has_state=True, substeps=2)
