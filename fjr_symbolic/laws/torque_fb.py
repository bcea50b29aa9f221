"""Motor-inertia shaping by joint-torque feedback around ``pd_qbar`` (``torque_fb``).

Source: A. Albu-Schaffer, C. Ott, G. Hirzinger, "A unified passivity-based control
framework for position, torque and impedance control of flexible joint robots", The
International Journal of Robotics Research 26(1), 23-39, 2007.

With the joint torque ``tau_j = K (theta - q)`` and its rate ``tau_j' = K (theta' - q')``
(from the link and motor encoders), and ``u`` the ``pd_qbar`` torque
(:mod:`fjr_symbolic.laws.pd_qbar`) computed from the same signals, the law is

.. math::

    \\tau_m = J B^{-1} u + (I - J B^{-1})(\\tau_j + D K^{-1} \\dot\\tau_j).

Substituted into the motor line of (1) without friction, ``J theta'' + tau_j = tau_m``, it gives
``B theta'' + tau_j + (I - B J^{-1}) D K^{-1} tau_j' = u``: the motor behaves as one of inertia
B (smaller than J: a faster, lighter-looking motor) with a joint-torque damping.

Stability condition: with ``B > 0`` and ``(I - B J^{-1}) D >= 0`` (the torque damping
dissipates; it holds for ``B <= J`` with ``D >= 0``) the shaped motor is passive, and the
``pd_qbar`` argument applies to it: Kp > 0, Kd > 0 with A1, ``lambda_min(K) > zeta_2``.
``fjr verify --law torque_fb`` checks these on the law's own expression
(:mod:`fjr_symbolic.verify.practitioners`).
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.gains import LawName, TorqueFBGains
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.laws.pd_qbar import pd_qbar_torque
from fjr_symbolic.model import FJRModel


def torque_fb(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """Albu-Schaffer, Ott and Hirzinger's joint-torque feedback.

    .. math::

        \\tau_m = J B^{-1} u + (I - J B^{-1})(\\tau_j + D K^{-1}\\dot\\tau_j), \\quad
        \\tau_j = K(\\theta - q), \\quad \\dot\\tau_j = K(\\dot\\theta - \\dot q)
    """
    u = pd_qbar_torque(model, s)
    K, J, B, D = model.K, model.J, s.gains["B"], s.gains["D"]
    tau_j = K * (s.theta - s.q)
    dtau_j = K * (s.dtheta - s.dq)
    shape = J / B
    tau = shape * u + (1 - shape) * (tau_j + D * dtau_j / K)
    return LawOutput(tau=tau, z_dot=ca.SX.zeros(model.n), terms={"u": u, "tau_j": tau_j})


SPEC = LawSpec(LawName.TORQUE_FB, "Albu-Schaffer 2007", torque_fb, uses_qbar=True, gains_class=TorqueFBGains,
               title="Albu-Schaffer, Ott, Hirzinger (2007): joint-torque feedback (inertia shaping) around pd_qbar",
               substeps=8)
