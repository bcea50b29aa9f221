"""Plant (1) with viscous friction only, the piece the closed loop and the LQR design share.

Friction is linearised **viscous only**: the slope of ``tau_fl``, ``tau_fm`` at a speed far
outside the Coulomb and Stribeck transitions, ``|v| = FAR_SPEED max(w, v_s)`` (module
docstring of :mod:`fjr_symbolic.linear.loop`).
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.model import FJRModel

FAR_SPEED = 50.0
"""Where the viscous slope is read, in units of the wider of the Coulomb width w and v_s [-]."""

def viscous_matrices(plant: FJRModel) -> tuple[ca.SX, ca.SX]:
    """``d tau_fl / d q'`` and ``d tau_fm / d theta'`` at ``|v| = FAR_SPEED max(w, v_s)`` [Nm s/rad] (module doc)."""
    far = FAR_SPEED * max(plant.friction.coulomb_width, plant.friction.stribeck_velocity) * ca.DM.ones(plant.n)
    link = plant.at(ca.jacobian(plant.tau_fl, plant.dq), dq=far, dtheta=far)
    motor = plant.at(ca.jacobian(plant.tau_fm, plant.dtheta), dq=far, dtheta=far)
    return link, motor


def plant_forces(plant: FJRModel, tau_m: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
    """Plant (1) with viscous friction only, in the plant's own state symbols: ``M q'' = F_l``,
    ``J theta'' = F_m``; returns ``x = (q, theta, q', theta')``, ``F_l``, ``F_m`` and the viscous
    matrices ``D_l``, ``D_m`` (:func:`viscous_matrices`)."""
    D_l, D_m = viscous_matrices(plant)
    x = ca.vertcat(plant.q, plant.theta, plant.dq, plant.dtheta)
    f_link = plant.tau_c(plant.phi) - ca.mtimes(plant.C, plant.dq) - plant.g - ca.mtimes(D_l, plant.dq)
    f_motor = tau_m - ca.mtimes(D_m, plant.dtheta) - plant.tau_c(plant.phi)
    return x, f_link, f_motor, D_l, D_m
