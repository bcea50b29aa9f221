"""Plain-numpy transcriptions of the paper's 2-DOF equations, written independently of the library.

Used by the tests as the reference the symbolic model and laws are compared against.
"""

from __future__ import annotations

import numpy as np


def params(robot):
    keys = ("link_mass", "link_length", "link_com", "link_inertia")
    return {k: robot.vector(k) for k in keys} | {"g": robot.gravity, "K": robot.vector("stiffness"),
                                                 "J": robot.vector("motor_inertia")}


def mass_coriolis_gravity(robot, q, dq):
    """M(q), C(q, dq), g(q), U_g(q) of the 2-link arm, angles relative, q = 0 hanging down."""
    p = params(robot)
    (m1, m2), (l1, _), (c1, c2), (i1, i2), grav = p["link_mass"], p["link_length"], p["link_com"], p["link_inertia"], p["g"]
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[m1 * c1**2 + i1 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + i2, m2 * (c2**2 + l1 * c2 * cos2) + i2],
                  [m2 * (c2**2 + l1 * c2 * cos2) + i2, m2 * c2**2 + i2]])
    h = m2 * l1 * c2 * sin2
    C = np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])
    a, b = (m1 * c1 + m2 * l1) * grav, m2 * c2 * grav
    g = np.array([a * np.sin(q[0]) + b * np.sin(q[0] + q[1]), b * np.sin(q[0] + q[1])])
    U = -a * np.cos(q[0]) - b * np.cos(q[0] + q[1])
    Jg = np.array([[a * np.cos(q[0]) + b * np.cos(q[0] + q[1]), b * np.cos(q[0] + q[1])],
                   [b * np.cos(q[0] + q[1]), b * np.cos(q[0] + q[1])]])
    # d/dt J_g along dq
    s1, s2, ds2 = np.sin(q[0]), np.sin(q[0] + q[1]), dq[0] + dq[1]
    dJg = np.array([[-a * s1 * dq[0] - b * s2 * ds2, -b * s2 * ds2], [-b * s2 * ds2, -b * s2 * ds2]])
    return M, C, g, U, Jg, dJg


def qbar(robot, theta, guess=None, iters=60):
    """Newton (11) to full convergence."""
    K = robot.vector("stiffness")
    x = np.array(theta if guess is None else guess, dtype=float)
    for _ in range(iters):
        _, _, g, _, Jg, _ = mass_coriolis_gravity(robot, x, np.zeros(2))
        step = np.linalg.solve(Jg + np.diag(K), g - K * (theta - x))
        x = x - step
        if np.linalg.norm(step) < 1e-15:
            break
    return x


def proxy_terms(robot, gains, theta, dtheta, ep, qd, xbar, dt=None):
    K = robot.vector("stiffness")
    _, _, _, _, Jg, _ = mass_coriolis_gravity(robot, xbar, np.zeros(2))
    Jq = np.linalg.solve(Jg + np.diag(K), np.diag(K))
    Kp, Kd, S, Gam = (np.array(getattr(gains, k)) for k in ("Kp", "Kd", "S", "Gamma"))
    psi = qd - xbar - ep - S * (Jq @ dtheta)
    # implicit: Kp x + Kd v = Gam sgn(psi - dt v - S v), x = ep + dt v  =>  y = sat(...) below
    damp = Kd if dt is None else Kp * dt + Kd
    horizon = S if dt is None else S + dt
    y = np.clip((damp / horizon * psi + Kp * ep) / Gam, -1.0, 1.0)
    ep_dot = (Gam * y - Kp * ep) / damp
    return Jq, psi, y, ep_dot


def energy_H(robot, q, dq, theta, xbar):
    K = robot.vector("stiffness")
    M, _, _, U, _, _ = mass_coriolis_gravity(robot, q, dq)
    _, _, _, Ubar, _, _ = mass_coriolis_gravity(robot, xbar, dq)
    phi, phibar = theta - q, theta - xbar
    return 0.5 * dq @ M @ dq + U + 0.5 * phi @ (K * phi) - Ubar - 0.5 * phibar @ (K * phibar)


def pbc_lse(robot, gains, q, theta, dq, dtheta, ep, qd, dt=None):
    K = robot.vector("stiffness")
    xbar = qbar(robot, theta)
    Jq, _, y, ep_dot = proxy_terms(robot, gains, theta, dtheta, ep, qd, xbar, dt)
    H = energy_H(robot, q, dq, theta, xbar)
    _, _, gbar, _, _, _ = mass_coriolis_gravity(robot, xbar, dq)
    tau_c = K * (theta - q)
    u = -np.array(gains.rho) * dtheta * np.sum(dq**2)
    tau = (-gains.KH * H * tau_c + gains.KH * H * gbar + tau_c + u + Jq.T @ (np.array(gains.Gamma) * y)
           - np.array(gains.Km) * dtheta)
    return tau, ep_dot, xbar, H


def pbc(robot, gains, q, theta, dq, dtheta, ep, qd, dt=None):
    xbar = qbar(robot, theta)
    Jq, _, y, ep_dot = proxy_terms(robot, gains, theta, dtheta, ep, qd, xbar, dt)
    _, _, gbar, _, _, _ = mass_coriolis_gravity(robot, xbar, dq)
    return Jq.T @ (np.array(gains.Gamma) * y) + gbar - np.array(gains.Km) * dtheta, ep_dot, xbar


def egc(robot, gains, q, theta, dq, dtheta, qd):
    """Eq. (52): tau_g = g + J K^-1 g'', tau_0 = Kp (qd - theta + K^-1 g) - Kd (dtheta - K^-1 g')."""
    K, J = robot.vector("stiffness"), robot.vector("motor_inertia")
    M, C, g, _, Jg, dJg = mass_coriolis_gravity(robot, q, dq)
    ddq = np.linalg.solve(M, K * (theta - q) - C @ dq - g)  # frictionless model, as the paper
    g1 = Jg @ dq
    g2 = dJg @ dq + Jg @ ddq
    Kp, Kd = np.array(gains.Kp), np.array(gains.Kd)
    return g + J / K * g2 + Kp * (qd - theta + g / K) - Kd * (dtheta - g1 / K)


def pid(robot, gains, q, theta, dq, dtheta, integral, qd):
    K = robot.vector("stiffness")
    _, _, gd, _, _, _ = mass_coriolis_gravity(robot, qd, dq)
    theta_d = qd + gd / K
    Kp, Ki, Kd = (np.array(getattr(gains, k)) for k in ("Kp", "Ki", "Kd"))
    return Kp * (theta_d - theta) - Kd * dtheta + gd + Ki * integral, qd - q
