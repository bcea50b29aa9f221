"""Discrete-time LQR on the linearised plant (``lqr``): what every control engineer tries first.

The plant (1) is linearised at the equilibrium (q_d, theta_d) (51) with its viscous friction
only (:mod:`fjr_symbolic.linear`: the Coulomb term's slope at rest is the smoothing of a
discontinuity, not a damper), ``x' = A_c x + B_c tau_m`` with ``x = (q, theta, q', theta')``,
and discretised exactly under the zero-order hold of the law's period dt,
``[Phi, Gamma] = expm([[A_c, B_c], [0, 0]] dt)``.  The feedback

.. math::

    \\tau_m = g(q_d) - L (x - x_d), \\quad x_d = (q_d, \\theta_d, 0, 0), \\quad
    L = (R + \\Gamma^T P \\Gamma)^{-1} \\Gamma^T P \\Phi,

with P the stabilising solution of the discrete algebraic Riccati equation
``P = Phi^T P Phi - Phi^T P Gamma (R + Gamma^T P Gamma)^{-1} Gamma^T P Phi + Q``
(``scipy.linalg.solve_discrete_are``), ``Q = diag(Q)`` (4 n weights: q, theta, q', theta') and
``R = diag(R)`` from the gains file.  The law's parameter is L (n x 4 n); the design
(:func:`fjr_symbolic.linear.lqr_gain`) runs where the gains meet a set point and a period:
the simulator, the linearisation, the C generator (at its default q_d and dt).

Guarantee: the *linearised* sampled loop is stable (``Phi - Gamma L`` is Schur), a local
statement about small deviations from (q_d, theta_d) on the nominal model; it says nothing
about the nonlinear arm far from it, the torque limit, or the Coulomb friction.
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.energy import theta_d
from fjr_symbolic.gains import LawName, LQRGains, Size
from fjr_symbolic.laws.common import Design, LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.model import FJRModel


def lqr(model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
    """The LQR state feedback around the equilibrium (51).

    .. math::

        \\tau_m = g(q_d) - L\\,(x - x_d), \\qquad x = (q, \\theta, \\dot q, \\dot\\theta), \\quad
        x_d = (q_d, \\theta_d, 0, 0)
    """
    n = model.n
    x = ca.vertcat(s.q, s.theta, s.dq, s.dtheta)
    xd = ca.vertcat(s.qd, theta_d(model, s.qd), ca.SX.zeros(2 * n))
    tau = model.at(model.g, q=s.qd) - ca.mtimes(s.gains["L"], x - xd)
    return LawOutput(tau=tau, z_dot=ca.SX.zeros(n), terms={})


SPEC = LawSpec(LawName.LQR, "LQR", lqr, uses_qbar=False, gains_class=LQRGains,
               title="LQR: discrete-time LQR on the plant linearised at (q_d, theta_d), exact ZOH", substeps=8,
               design=Design.LQR, parameters=(("L", Size.FEEDBACK),))
