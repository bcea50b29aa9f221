"""Proxy-based sliding mode control (PBC), eq. (28) with (25)."""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.energy import J_qbar
from fjr_symbolic.gains import LawName, PBCGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme, proxy
from fjr_symbolic.model import FJRModel


def pbc(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """PBC control law, eq. (28).

    .. math::

        \\tau_m = J_{\\bar q}^T \\Gamma\\,\\mathrm{sat}[\\Gamma^{-1}(K_d S^{-1}\\psi + K_p e_p)]
                  + g(\\bar q) - K_m \\dot\\theta
    """
    y, ep_dot, p = proxy(model, s, scheme)
    proxy_torque = ca.mtimes(J_qbar(model, s.qbar).T, s.gains["Gamma"] * y)
    tau = proxy_torque + model.at(model.g, q=s.qbar) - s.gains["Km"] * s.dtheta
    return LawOutput(tau=tau, z_dot=ep_dot, terms={"sat": y, "psi": p, "proxy_torque": proxy_torque})


SPEC = LawSpec(LawName.PBC, "(28)", pbc, uses_qbar=True, gains_class=PBCGains,
               title="PBC: proxy-based sliding mode control, eq. (28)", has_state=True, substeps=4)
