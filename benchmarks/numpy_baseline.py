"""The hand-written baseline of ``bench_sim.py``: PBC-LSE (29) and the 2-DOF plant (1) in plain Python.

What a competent engineer writes without the workbench: the 2 x 2 algebra written out on
Python floats (no CasADi call, no per-tick keyword dicts, no numpy small-array overhead),
the same closed loop as the simulator (encoders: mid-tread quantiser, backward
differences and the robot's velocity low-pass; saturation; zero-order hold; the explicit
proxy (25); Newton (11) warm-started with the simulator's cap and stopping rule) and a
fixed-step classical RK4 with the same number of substeps per tick as the simulator, so
that both sides have the same accuracy (``bench_sim.py`` prints both errors against a
64-substep reference, and the two trajectories against each other).
"""

from __future__ import annotations

import math

import numpy as np

from fjr_symbolic.robot import RobotDescription


class Plain2DOF:
    """Plant (1) and PBC-LSE (29) of a 2-joint planar robot on Python floats."""

    def __init__(self, robot: RobotDescription) -> None:
        v = {k: robot.vector(k) for k in ("link_mass", "link_length", "link_com", "link_inertia", "stiffness",
                                           "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous",
                                           "link_coulomb")}
        m1, m2 = v["link_mass"]
        l1 = v["link_length"][0]
        lc1, lc2 = v["link_com"]
        i1, i2 = v["link_inertia"]
        self.a = float(i1 + i2 + m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2))
        self.b = float(m2 * l1 * lc2)
        self.c = float(i2 + m2 * lc2 ** 2)
        self.c1 = float(robot.gravity * (m1 * lc1 + m2 * l1))
        self.c2 = float(robot.gravity * m2 * lc2)
        self.K = tuple(float(x) for x in v["stiffness"])
        self.J = tuple(float(x) for x in v["motor_inertia"])
        self.bm, self.fm = tuple(float(x) for x in v["motor_viscous"]), tuple(float(x) for x in v["motor_coulomb"])
        self.bl, self.fl = tuple(float(x) for x in v["link_viscous"]), tuple(float(x) for x in v["link_coulomb"])
        self.w = robot.friction.coulomb_width
        assert robot.friction.model.value == "coulomb", "the baseline writes out the Coulomb model only"

    # ------------------------------------------------------------------ plant
    def rhs(self, x: list[float], t1: float, t2: float) -> list[float]:
        """dx/dt of (1), x = (q1, q2, th1, th2, dq1, dq2, dth1, dth2), motor torques t1, t2 [Nm]."""
        q1, q2, th1, th2, dq1, dq2, dth1, dth2 = x
        a, b, c, w = self.a, self.b, self.c, self.w
        cq2, sq2 = math.cos(q2), math.sin(q2)
        m11, m12 = a + 2 * b * cq2, c + b * cq2
        s12 = math.sin(q1 + q2)
        k1, k2 = self.K
        tc1, tc2 = k1 * (th1 - q1), k2 * (th2 - q2)
        r1 = (tc1 + b * sq2 * (2 * dq1 * dq2 + dq2 * dq2) - self.c1 * math.sin(q1) - self.c2 * s12
              - self.bl[0] * dq1 - self.fl[0] * math.tanh(dq1 / w))
        r2 = tc2 - b * sq2 * dq1 * dq1 - self.c2 * s12 - self.bl[1] * dq2 - self.fl[1] * math.tanh(dq2 / w)
        det = m11 * c - m12 * m12
        ddq1, ddq2 = (c * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det
        ddth1 = (t1 - self.bm[0] * dth1 - self.fm[0] * math.tanh(dth1 / w) - tc1) / self.J[0]
        ddth2 = (t2 - self.bm[1] * dth2 - self.fm[1] * math.tanh(dth2 / w) - tc2) / self.J[1]
        return [dq1, dq2, dth1, dth2, ddq1, ddq2, ddth1, ddth2]

    def rk4(self, x: list[float], t1: float, t2: float, h: float, substeps: int) -> list[float]:
        """``substeps`` classical RK4 steps of length h with the torque held [s]."""
        f = self.rhs
        for _ in range(substeps):
            k1 = f(x, t1, t2)
            k2 = f([xi + h / 2 * ki for xi, ki in zip(x, k1)], t1, t2)
            k3 = f([xi + h / 2 * ki for xi, ki in zip(x, k2)], t1, t2)
            k4 = f([xi + h * ki for xi, ki in zip(x, k3)], t1, t2)
            x = [xi + h / 6 * (a + 2 * b + 2 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
        return x

    # ------------------------------------------------------------------ law
    def _gravity(self, q1: float, q2: float) -> tuple[float, float, float, float, float]:
        """g1, g2 and the entries j11, j12 (= j21), j22 of J_g."""
        s1, c1_, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
        return (self.c1 * s1 + self.c2 * s12, self.c2 * s12, self.c1 * c1_ + self.c2 * c12, self.c2 * c12,
                self.c2 * c12)

    def _ug(self, q1: float, q2: float) -> float:
        return -self.c1 * math.cos(q1) - self.c2 * math.cos(q1 + q2)

    def pbc_lse(self, q: tuple[float, float], th: tuple[float, float], dq: tuple[float, float],
                dth: tuple[float, float], ep: list[float], qbar: list[float], qd: tuple[float, float],
                g: dict[str, tuple[float, ...]], cap: int, tol: float, max_iter: int,
                ) -> tuple[tuple[float, float], tuple[float, float]]:
        """One tick of (29) with the explicit proxy (25); updates ``qbar`` in place, returns (tau, e_p')."""
        k1, k2 = self.K
        b1, b2 = qbar
        done = False
        for j in range(1, cap + 1):                        # Newton (11), warm-started
            if j > max_iter or done:
                break
            gg1, gg2, j11, j12, j22 = self._gravity(b1, b2)
            r1, r2 = gg1 - k1 * (th[0] - b1), gg2 - k2 * (th[1] - b2)
            a11, a22 = j11 + k1, j22 + k2
            det = a11 * a22 - j12 * j12
            s1, s2 = -(a22 * r1 - j12 * r2) / det, -(a11 * r2 - j12 * r1) / det
            b1, b2 = b1 + s1, b2 + s2
            done = math.hypot(s1, s2) < tol
        qbar[0], qbar[1] = b1, b2
        gb1, gb2, j11, j12, j22 = self._gravity(b1, b2)
        a11, a22 = j11 + k1, j22 + k2
        det = a11 * a22 - j12 * j12
        # J_qbar = J_t^{-1} diag(K)
        p11, p12, p21, p22 = a22 * k1 / det, -j12 * k2 / det, -j12 * k1 / det, a11 * k2 / det
        Kp, Kd, S, Gm, Km, rho = (g[k] for k in ("Kp", "Kd", "S", "Gamma", "Km", "rho"))
        w1, w2 = p11 * dth[0] + p12 * dth[1], p21 * dth[0] + p22 * dth[1]
        psi1 = qd[0] - b1 - ep[0] - S[0] * w1
        psi2 = qd[1] - b2 - ep[1] - S[1] * w2
        y1 = min(1.0, max(-1.0, (Kd[0] / S[0] * psi1 + Kp[0] * ep[0]) / Gm[0]))
        y2 = min(1.0, max(-1.0, (Kd[1] / S[1] * psi2 + Kp[1] * ep[1]) / Gm[1]))
        epd = ((Gm[0] * y1 - Kp[0] * ep[0]) / Kd[0], (Gm[1] * y2 - Kp[1] * ep[1]) / Kd[1])
        cq2 = math.cos(q[1])
        m11, m12 = self.a + 2 * self.b * cq2, self.c + self.b * cq2
        kin = 0.5 * (m11 * dq[0] ** 2 + 2 * m12 * dq[0] * dq[1] + self.c * dq[1] ** 2)
        ut = self._ug(q[0], q[1]) + 0.5 * (k1 * (th[0] - q[0]) ** 2 + k2 * (th[1] - q[1]) ** 2)
        utb = self._ug(b1, b2) + 0.5 * (k1 * (th[0] - b1) ** 2 + k2 * (th[1] - b2) ** 2)
        H = kin + ut - utb
        KH = g["KH"][0]
        tc1, tc2 = k1 * (th[0] - q[0]), k2 * (th[1] - q[1])
        v2 = dq[0] ** 2 + dq[1] ** 2
        pt1, pt2 = p11 * Gm[0] * y1 + p21 * Gm[1] * y2, p12 * Gm[0] * y1 + p22 * Gm[1] * y2   # J_qbar^T Gamma y
        t1 = -KH * H * tc1 + KH * H * gb1 + tc1 - rho[0] * dth[0] * v2 + pt1 - Km[0] * dth[0]
        t2 = -KH * H * tc2 + KH * H * gb2 + tc2 - rho[1] * dth[1] * v2 + pt2 - Km[1] * dth[1]
        return (t1, t2), epd


def run_baseline(plain: Plain2DOF, robot: RobotDescription, gains: object, qd: tuple[float, float], ticks: int,
                 dt: float, substeps: int, cap: int, ideal: bool) -> np.ndarray:
    """The closed loop of the simulator (PBC-LSE, explicit proxy), q at every tick, shape (2, ticks)."""
    g = {k: tuple(float(v) for v in np.atleast_1d(getattr(gains, k)))
         for k in ("Kp", "Kd", "S", "Gamma", "Km", "rho", "KH")}
    tol, max_iter = float(gains.newton_tol), int(gains.newton_max_iter)
    lim = tuple(float(v) for v in robot.vector("torque_limit"))
    assert robot.sensors is not None
    mres, lres = (tuple(float(v) for v in r) for r in robot.sensors.resolution())
    alpha = dt / (robot.sensors.velocity_filter + dt)   # first-order low-pass, backward Euler

    def quant(x: float, r: float) -> float:
        return r * math.floor(x / r + 0.5)

    x = [0.0] * 8
    ep, qbar = [0.0, 0.0], [0.0, 0.0]
    prev = [quant(0.0, lres[0]), quant(0.0, lres[1]), quant(0.0, mres[0]), quant(0.0, mres[1])]
    vel = [0.0, 0.0, 0.0, 0.0]
    out = np.zeros((2, ticks))
    h = dt / substeps
    for k in range(ticks):
        out[0, k], out[1, k] = x[0], x[1]
        if ideal:
            q, th, dq, dth = (x[0], x[1]), (x[2], x[3]), (x[4], x[5]), (x[6], x[7])
        else:
            m = [quant(x[0], lres[0]), quant(x[1], lres[1]), quant(x[2], mres[0]), quant(x[3], mres[1])]
            q, th = (m[0], m[1]), (m[2], m[3])
            vel = [v + alpha * ((mi - pi) / dt - v) for v, mi, pi in zip(vel, m, prev)]
            dq, dth = (vel[0], vel[1]), (vel[2], vel[3])
            prev = m
        (t1, t2), epd = plain.pbc_lse(q, th, dq, dth, ep, qbar, qd, g, cap, tol, max_iter)
        t1, t2 = min(lim[0], max(-lim[0], t1)), min(lim[1], max(-lim[1], t2))
        if k == ticks - 1:
            break
        x = plain.rk4(x, t1, t2, h, substeps)
        ep = [ep[0] + dt * epd[0], ep[1] + dt * epd[1]]
    return out
