"""The actuator on the sublevel set: |tau_m| within torque_limit on {V <= V(0)} (Remark 2's use of A3).

The proof of Theorem 1 takes the torque of (29) as delivered.  The paper's Remark 2 covers a
limited actuator through A3 (44); A3 does not hold for the paper's gains (``a3_assumption``), so
this obligation takes over its role directly: along the closed loop V(t) <= V(0) (42), so every
state of the run lies in the sublevel set {V <= V(0)} of the step from rest at q = 0 to q_d, and
the law's torque must stay within ``torque_limit`` there.  When it does not, the saturation of
the firmware changes the closed loop and the global result holds for an unlimited actuator only.

Method.  First a closed-form bound from (43) (a proof): on (9) ``tau_c(phi) = g(q_bar) + K (q_bar - q)``,
so (29) is ``tau = g(q_bar) + (1 - K_H H) K (q_bar - q) + u + J_qbar^T Gamma y - Km theta'`` and (28)
is ``tau = g(q_bar) + J_qbar^T Gamma y - Km theta'``; on {V <= V(0)}:

* ``H <= H_max`` (``sqrt(2 V(0) / K_H)`` for (35), ``V(0)`` for V_PBC), ``|q - q_bar| <= sqrt(2 H_max / c_U)``,
  ``|q'|^2 <= 2 H_max / m_M`` (35), ``|theta'_i| <= sqrt(2 V(0) / J_i)``;
* ``|g_i(q_bar)| <= sum_{k >= i} |c_k|`` (planar chain), ``|(J_qbar^T Gamma y)_i| <= a ||Gamma||``
  (``||J_qbar|| <= a = 1 / (1 - zeta_2 / min K)``, ``|y_j| <= 1``), ``|u_i| <= rho_i |theta'_i| |q'|^2``.

If that bound exceeds the limit (it is conservative), the set is searched: rays from the
equilibrium through the box of (43), scaled to stay in {V <= V(0)} (method ``sampled`` with
the number of states kept); a state there whose torque exceeds the limit is a counterexample.
Required: no (a finding, like A3): when it fails, the summary says that the global result
then holds for an unlimited actuator only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca
import numpy as np

from fjr_symbolic.energy import link_energy, lyapunov
from fjr_symbolic.gains import LawName
from fjr_symbolic.verify.context import Context, Outcome, evaluate, timed
from fjr_symbolic.verify.law_checks import _on_static_manifold, lyapunov_pbc
from fjr_symbolic.verify.model_checks import _planar_form
from fjr_symbolic.verify.proof_rest import inertia_floor, step_bounds
from fjr_symbolic.verify.report import Method, ObligationResult

Done = Mapping[str, ObligationResult]
SCALES = 10
"""Points per ray of the sampled search (fractions 0.1 .. 1 of the box of (43)) [-]."""


def closed_form_bound(ctx: Context, done: Done, V0: float) -> tuple[np.ndarray, bool, list[str], dict]:
    """The per-joint bound of |tau_m| on {V <= V(0)} (module docstring), whether it is a certificate, notes, terms."""
    m = ctx.numeric
    n = m.n
    ga = ctx.gain_values()
    K = np.array(ca.evalf(m.K)).ravel()
    J = np.array(ca.evalf(m.J)).ravel()
    zeta = float(m.jg_bound)
    c_U = float(K.min() - zeta)
    m_M, floor_note, floor_cert = inertia_floor(ctx, done)
    p4 = done.get("total_hessian_positive")
    cert = floor_cert and p4 is not None and p4.passed and p4.method is Method.PROOF and ctx.options.law is None
    form_ok, c = _planar_form(ctx.symbolic) if ctx.options.exact else (None, None)
    if form_ok and c is not None:
        G = np.array([float(np.sum(np.abs(c[i:]))) for i in range(n)])
        g_note = "|g_i| <= sum_{k >= i} |c_k| (planar chain, exact form)"
    else:
        cert = False
        q = ctx.rng(431).uniform(-np.pi, np.pi, (n, min(ctx.options.samples, 4000)))
        G = np.abs(evaluate({"g": m.g}, [m.q[i] for i in range(n)], q)["g"]).max(axis=1)
        g_note = f"|g_i| sampled over {q.shape[1]} q (not a certificate)"
    a = 1 / (1 - zeta / K.min()) if zeta < K.min() else math.inf
    pbc = ctx.law_name is LawName.PBC
    H_max = V0 if pbc else math.sqrt(2 * V0 / float(ga["KH"][0]))
    with np.errstate(invalid="ignore"):
        dth = np.sqrt(2 * V0 / J)
    dq2 = 2 * H_max / m_M if m_M > 0 else math.inf
    defl = math.sqrt(2 * H_max / c_U) if c_U > 0 else math.inf
    terms = {"g(q_bar)": G, "J_qbar^T Gamma y": np.full(n, a * float(np.linalg.norm(ga["Gamma"]))),
             "Km theta'": ga["Km"] * dth}
    if not pbc:
        f = max(1.0, float(ga["KH"][0]) * H_max - 1.0)
        terms["(1 - K_H H) K (q_bar - q)"] = f * K * defl
        terms["u"] = ga["rho"] * dth * dq2
    bound = np.sum(np.stack(list(terms.values())), axis=0)
    notes = [f"H <= H_max = {H_max:.4g} J, |theta'_i| <= " + ", ".join(f"{x:.3g}" for x in dth)
             + f" rad/s, |q'|^2 <= {dq2:.3g} (rad/s)^2, |q - q_bar| <= {defl:.3g} rad; {floor_note}; c_U = "
             f"{c_U:.4g} Nm/rad; a = {a:.4g}; {g_note}",
             "closed-form bound per joint " + ", ".join(f"{x:.4g}" for x in bound) + " Nm ("
             + "; ".join(f"{k} " + ", ".join(f"{x:.3g}" for x in v) for k, v in terms.items()) + ")"]
    if ctx.options.law is not None:
        notes.append("a replaced law: the closed form (for (28)/(29)) does not apply")
    return bound, cert, notes, terms


def _exprs(ctx: Context) -> tuple[dict, list]:
    """tau and V on (9) (theta = q_bar + K^-1 g(q_bar)) as functions of (q, q', q_bar, theta', e_p, q_d)."""
    m = ctx.numeric
    s = ctx.signals(m)
    tau = ctx.law_output(m, s).tau
    if ctx.law_name is LawName.PBC:
        V = lyapunov_pbc(m, s, link_energy(m, m.q, m.dq, m.theta, s.qbar))
    else:
        V = lyapunov(m, m.q, m.dq, m.theta, m.dtheta, s.qbar, s.z, s.qd, s.gains["Kp"], s.gains["Gamma"],
                     s.gains["KH"])
    tau, V = (ctx.bind_gains(e, s) for e in (tau, V))
    tau, V = _on_static_manifold(m, s.qbar, tau, V)
    n = m.n
    syms = [*(x[i] for x in (m.q, m.dq, s.qbar, m.dtheta, s.z, s.qd) for i in range(n))]
    return {"tau": tau, "V": V}, syms


def sampled_search(ctx: Context, V0: float, scales: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, int]:
    """Largest |tau_i| over sampled states of {V <= V(0)}: ``(max per joint, the worst state, states kept)``.

    Rays from the equilibrium (q = q_bar = q_d, at rest, e_p = 0) in random directions of the box of
    (43) (``scales``: the bounds of q - q_bar, q', e_sigma, theta', e_p) and along each axis, at
    :data:`SCALES` fractions of the box; the states with V <= V(0) are kept.
    """
    m = ctx.numeric
    n = m.n
    exprs, syms = _exprs(ctx)
    rng = ctx.rng(432)
    order = ("dq_rel", "dq", "es", "dtheta", "ep")
    width = np.concatenate([scales[k] for k in order])                      # (5n,)
    dirs = rng.uniform(-1, 1, (ctx.options.samples, 5 * n))
    axes = np.vstack([np.eye(5 * n), -np.eye(5 * n)])
    dirs = np.vstack([axes, dirs])
    frac = np.linspace(1 / SCALES, 1.0, SCALES)
    pts = (frac[:, None, None] * dirs[None] * width[None, None]).reshape(-1, 5 * n)
    qd = np.broadcast_to(ctx.qd, (pts.shape[0], n))
    rel, dq, es, dth, ep = (pts[:, i * n:(i + 1) * n] for i in range(5))
    qbar = qd - ep - es
    vals = np.hstack([qbar + rel, dq, qbar, dth, ep, qd]).T
    ev = evaluate(exprs, syms, vals)
    keep = np.isfinite(ev["V"][0]) & (ev["V"][0] <= V0)
    tau = np.abs(ev["tau"][:, keep])
    if tau.shape[1] == 0:
        return np.zeros(n), np.zeros(6 * n), 0
    lim = np.asarray(m.torque_limit, dtype=float)
    worst = int(np.argmax((tau / lim[:, None]).max(axis=0)))
    return tau.max(axis=1), vals[:, keep][:, worst], int(keep.sum())


@timed("actuator_bound", "(43), Remark 2",
       "|tau_m,i| <= torque_limit_i on the sublevel set {V <= V(0)} of the step, which the closed loop never leaves "
       "(42): the torque the proof takes as delivered stays within the actuator", required=False)
def actuator_bound(ctx: Context, done: Done):
    """The torque on {V <= V(0)} against ``torque_limit``: a closed-form bound, else a sampled search (module doc)."""
    b = step_bounds(ctx)
    V0 = b["V0"]
    m = ctx.numeric
    lim = np.asarray(m.torque_limit, dtype=float)
    bound, cert, notes, _ = closed_form_bound(ctx, done, V0)
    head = f"step from rest at q = 0 to q_d = {np.round(ctx.qd, 6).tolist()} rad: V(0) = {V0:.4g} J"
    margin = float(np.min(lim - bound))
    if cert and np.all(bound <= lim):
        return Outcome("proof", 0.0, True, "; ".join([head, *notes, "below torque_limit "
                                                      + ", ".join(f"{x:g}" for x in lim) + " Nm"]),
                       figure=f"bound margin min(torque_limit - bound) = {margin:.4g} Nm")
    ga = ctx.gain_values()
    K = np.array(ca.evalf(m.K)).ravel()
    J = np.array(ca.evalf(m.J)).ravel()
    m_M, _, _ = inertia_floor(ctx, done)
    H_max = V0 if ctx.law_name is LawName.PBC else math.sqrt(2 * V0 / float(ga["KH"][0]))
    c_U = float(K.min() - m.jg_bound)
    scales = {"dq_rel": np.full(m.n, math.sqrt(2 * H_max / c_U) if c_U > 0 else 1.0),
              "dq": np.full(m.n, math.sqrt(2 * H_max / m_M) if m_M > 0 else 1.0),
              "es": V0 / ga["Gamma"], "dtheta": np.sqrt(2 * V0 / np.abs(J)), "ep": np.sqrt(2 * V0 / ga["Kp"])}
    peak, state, kept = sampled_search(ctx, V0, scales)
    smargin = float(np.min(lim - peak))
    ok = kept > 0 and smargin >= 0
    n = m.n
    where = ("; worst sampled state: theta' = " + ", ".join(f"{x:.3g}" for x in state[3 * n:4 * n]) + " rad/s, q' = "
             + ", ".join(f"{x:.3g}" for x in state[n:2 * n]) + " rad/s, e_p = "
             + ", ".join(f"{x:.3g}" for x in state[4 * n:5 * n]) + " rad") if kept else ""
    verdict = ("a state of the set asks for more than the limit: the law saturates on {V <= V(0)}" if not ok else
               "no sampled state exceeds the limit, but the closed-form bound does not prove it")
    detail = "; ".join([head, *notes, f"sampled search: {kept} states of {{V <= V(0)}}, max |tau_m| per joint "
                        + ", ".join(f"{x:.4g}" for x in peak) + " Nm vs torque_limit "
                        + ", ".join(f"{x:g}" for x in lim) + f" Nm{where}", verdict])
    fix = "" if ok else ("lower Km, Gamma or K_H, or the step (V(0) = ||Gamma q_d||_1 grows with it), or raise "
                         "torque_limit; until then the global result holds for an unlimited actuator only")
    return Outcome("sampled", max(0.0, -smargin), ok, detail, samples=max(kept, 1),
                   figure=f"max |tau_m| on {{V <= V(0)}} {float(np.max(peak / lim)):.3g} x torque_limit "
                          f"(margin {smargin:.4g} Nm)", fix=fix)
