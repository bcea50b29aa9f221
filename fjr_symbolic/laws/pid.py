"""PID on the link position with gravity feed-forward, eq. (53)."""

from __future__ import annotations

from fjr_symbolic.energy import theta_d
from fjr_symbolic.gains import LawName, PIDGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.model import FJRModel


def pid(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """PID control law, eq. (53); the law state ``z`` is ``int_0^t (q_d - q) dt``.

    .. math::

        \\tau_m = K_p(\\theta_d - \\theta) - K_d\\dot\\theta + g(q_d) + K_i \\int_0^t (q_d - q)\\,dt
    """
    tau = (s.gains["Kp"] * (theta_d(model, s.qd) - s.theta) - s.gains["Kd"] * s.dtheta
           + model.at(model.g, q=s.qd) + s.gains["Ki"] * s.z)
    return LawOutput(tau=tau, z_dot=s.qd - s.q, terms={})


SPEC = LawSpec(LawName.PID, "(53)", pid, uses_qbar=False, gains_class=PIDGains,
               title="PID on the link position with gravity feed-forward, eq. (53)", has_state=True, substeps=8)
