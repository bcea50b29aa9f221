"""The rest of the paper's argument: (35), boundedness (43)-(44), and the LaSalle step (45)-(51).

* (35) V is positive definite in the closed-loop error coordinates and radially unbounded:
  a certificate from the structure of its terms (a lower bound W built from P1, P4, J, Kp,
  Gamma) and samples of V >= W;
* (43) every signal is bounded (V' <= 0 by (42), V >= W);
* A3 (44) evaluated for the step from rest at q = 0 to q_d, its margin reported.  No other
  obligation uses it: the LaSalle step closes through (48) and (49) without it, so when A3
  does not hold it is reported as a finding (``required=False``), not a failure;
* (45)-(50): on {V' = 0} the motion is at rest (45); then q = q_bar and
  J_qbar^T Gamma sat[...] = 0 (46)-(47); so sat[...] = 0 (48); with e_p' = 0 and (25),
  e_p = 0 and e_sigma = 0 (49)-(50); the only invariant point is (51).

For PBC (28) the chain runs with the V of (35) (where it fails: the energy terms of (29)
are what make it close) and with :func:`~fjr_symbolic.verify.law_checks.lyapunov_pbc`.
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np
import sympy as sp

from fjr_symbolic.energy import J_qbar, link_energy, lyapunov
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws.common import ProxyScheme
from fjr_symbolic.verify.cas import to_sympy
from fjr_symbolic.verify.context import RTOL, Context, Outcome, abstract_jqbar, entry_name, evaluate, timed
from fjr_symbolic.verify.identity import check_identity
from fjr_symbolic.verify.law_checks import (
    _abs,
    _on_static_manifold,
    _premises,
    lyapunov_pbc,
    nonincreasing,
    rate_identity,
)
from fjr_symbolic.verify.model_checks import _param
from fjr_symbolic.verify.report import Method, ObligationResult

Done = Mapping[str, ObligationResult]


def chain(ctx: Context) -> tuple[str, str, str]:
    """The (35), (36)-(40), (42) obligations the rest of the proof stands on, for the law under check."""
    if ctx.law_name is LawName.PBC:
        return "lyapunov_positive_pbc", "lyapunov_rate_pbc", "lyapunov_nonincreasing_pbc"
    return "lyapunov_positive", "lyapunov_rate", "lyapunov_nonincreasing"


def inertia_floor(ctx: Context, done: Done | None = None) -> tuple[float, str, bool]:
    """A constant m_M with M(q) >= m_M I for all q, its note, and whether it is a certificate.

    lambda_min(L^T diag(I) L) for a planar chain, a certificate when P1's (``inertia_positive``,
    method proof: M = Gram sum + L^T diag(I) L exactly) is among ``done``; otherwise the smallest
    sampled eigenvalue of M (not a certificate)."""
    m = ctx.symbolic
    inertia = [float(v) for p, v in zip(m.param_names, m.param_values) if p.startswith("link_inertia")]
    p1 = (done or {}).get("inertia_positive")
    if inertia:                     # a planar chain: the P1 certificate's constant
        n = len(inertia)
        L = np.tril(np.ones((n, n)))
        floor = float(np.linalg.eigvalsh(L.T @ np.diag(inertia) @ L).min())
        cert = p1 is not None and p1.passed and p1.method is Method.PROOF
        return floor, (f"m_M = lambda_min(L^T diag(I) L) = {floor:.4g} kg m^2 ("
                       + ("P1 certificate)" if cert else "P1's certificate not established)")), cert
    n_pts = min(ctx.options.samples, 4000)
    mn = ctx.numeric
    qs = ctx.rng(350).uniform(-np.pi, np.pi, (mn.n, n_pts))
    mats = evaluate({"M": mn.M}, [mn.q[i] for i in range(mn.n)], qs)["M"].T.reshape(n_pts, mn.n, mn.n)
    floor = float(np.linalg.eigvalsh(0.5 * (mats + np.transpose(mats, (0, 2, 1))))[:, 0].min())
    return floor, f"m_M = sampled min lambda(M) = {floor:.4g} kg m^2 over {n_pts} q (not a certificate)", False


def _positive(ctx: Context, done: Done, pbc_v: bool):
    """V >= W term by term, W positive definite and radially unbounded (see the module docstring); V >= W
    also sampled.  A proof when m_M is P1's certificate and c_U P4's; with a sampled m_M (a URDF arm, a model
    from expressions) the method is ``sampled``."""
    premises = ("energy_nonnegative", "inertia_positive", "total_hessian_positive")
    ok_prem, why = _premises(done, premises)
    notes = [why] if why else ["premises (31), P1, P4 hold"]
    m = ctx.numeric
    n = m.n
    s = ctx.signals(m)
    K = np.array(ca.evalf(m.K)).ravel()
    J = np.array(ca.evalf(m.J)).ravel()
    c_U = float(K.min() - m.jg_bound)
    m_M, note, floor_cert = inertia_floor(ctx, done)
    p4 = done.get("total_hessian_positive")
    cu_cert = p4 is not None and p4.method is Method.PROOF
    ga = ctx.gain_values()
    H = link_energy(m, m.q, m.dq, m.theta, s.qbar)
    Hlow = 0.5 * m_M * ca.sumsqr(m.dq) + 0.5 * c_U * ca.sumsqr(m.q - s.qbar)
    es = s.qd - s.qbar - s.z
    rest = (0.5 * float(J.min()) * ca.sumsqr(m.dtheta) + 0.5 * float(ga["Kp"].min()) * ca.sumsqr(s.z)
            + float(ga["Gamma"].min()) * ca.sum1(ca.fabs(es)))
    if pbc_v:
        V, W = lyapunov_pbc(m, s, H), Hlow + rest
    else:
        V = lyapunov(m, m.q, m.dq, m.theta, m.dtheta, s.qbar, s.z, s.qd, s.gains["Kp"], s.gains["Gamma"],
                     s.gains["KH"])
        W = 0.5 * float(ga["KH"][0]) * Hlow ** 2 + rest
    V = ctx.bind_gains(V, s)
    V, W, H, Hlow = _on_static_manifold(m, s.qbar, V, W, H, Hlow)
    syms = [*(x[i] for x in (m.q, m.dq, s.qbar, m.dtheta, s.z, s.qd) for i in range(n))]
    rng = ctx.rng(35)
    N = ctx.options.samples
    vals = rng.uniform(-np.pi, np.pi, (6 * n, N)) * np.repeat([1, 2, 1, 2, 0.5, 1], n)[:, None]
    near = vals[:, : N // 10].copy()
    near[:n] = near[2 * n:3 * n] + rng.uniform(-1e-3, 1e-3, (n, near.shape[1]))  # q near q_bar
    near[n:2 * n] *= 1e-3
    allv = np.hstack([vals, near])
    ev = evaluate({"V": V, "W": W, "H": H, "Hl": Hlow}, syms, allv)
    viol = max(float(((ev["W"] - ev["V"]) / (1 + np.abs(ev["V"]))).max()),
               float(((ev["Hl"] - ev["H"]) / (1 + np.abs(ev["H"]))).max()), 0.0)
    eq = allv.copy()
    eq[:n] = eq[2 * n:3 * n] = eq[5 * n:6 * n]  # q = q_bar = q_d
    eq[n:2 * n] = eq[3 * n:5 * n] = 0
    v_eq = float(np.abs(evaluate({"V": V}, syms, eq)["V"]).max())
    consts = (c_U > 0 and m_M > 0 and J.min() > 0 and all(ga[k].min() > 0 for k in ("Kp", "Gamma", "KH")))
    notes += [note, f"c_U = min K - zeta_2 = {c_U:.4g} Nm/rad, min J = {J.min():.4g} kg m^2: H >= 1/2 m_M |q'|^2 "
              "+ 1/2 c_U |q - q_bar|^2 (strong convexity of U_t, (10)), so V >= W = "
              + ("H_low" if pbc_v else "1/2 K_H H_low^2") + " + 1/2 min J |theta'|^2 + 1/2 min Kp |e_p|^2 + "
              "min Gamma |e_sigma|_1, positive definite and radially unbounded in (q - q_bar, q', theta', e_p, "
              "e_sigma); |q_bar - q_d| <= |e_sigma| + |e_p| and |theta - theta_d| <= (1 + zeta_2 / min K) "
              "|q_bar - q_d| (9), so V -> oo as the state leaves every bounded set",
              f"all constants positive: {consts}",
              (f"{allv.shape[1]} points on (9) ({near.shape[1]} near q = q_bar): max relative violation of "
               f"V >= W and H >= H_low {viol:.3g} (tolerance {RTOL:g}); |V| at the equilibrium {v_eq:.3g} J")]
    ok = ok_prem and consts and viol <= RTOL and v_eq <= 1e-12
    if floor_cert and cu_cert:
        return "proof", viol, ok, "; ".join(notes)
    notes.append("m_M or c_U is not a certificate: V >= W rests on the samples")
    return Outcome("sampled", viol, ok, "; ".join(notes), samples=allv.shape[1])


@timed("lyapunov_positive", "(35)", "V of (35) is positive definite in the closed-loop error coordinates, "
       "zero only at (51), and radially unbounded")
def lyapunov_positive(ctx: Context, done: Done):
    """(35) by the structure of its terms: V >= W (see :func:`_positive`)."""
    return _positive(ctx, done, False)


def step_bounds(ctx: Context) -> dict:
    """V(0) of the step from rest at q = 0 (p = q_bar, e_p = 0) to q_d, and the bounds (43) it gives."""
    m = ctx.numeric
    n = m.n
    ga = ctx.gain_values()
    qd = ctx.qd
    th0 = np.array(ca.evalf(ca.substitute(m.g, m.q, ca.DM.zeros(n)))).ravel() / np.array(ca.evalf(m.K)).ravel()
    z = ca.DM.zeros(n)
    V = lyapunov(m, ca.DM.zeros(n), z, ca.DM(th0), z, ca.DM.zeros(n), z, ca.DM(qd), ca.DM(ga["Kp"]),
                 ca.DM(ga["Gamma"]), ca.DM(ga["KH"]))
    V0 = float(ca.evalf(ca.substitute(V, ca.vertcat(m.q, m.theta), ca.DM.zeros(2 * n))))
    return {"V0": V0, "eps_sigma": V0 / ga["Gamma"].min(), "eps_p": float(np.sqrt(2 * V0 / ga["Kp"].min())),
            "dtheta": float(np.sqrt(2 * V0 / max(float(np.array(ca.evalf(m.J)).min()), 1e-300))), "qd": qd}


@timed("bounded_signals", "(43)", "every closed-loop signal is bounded: ||e_sigma|| < eps_sigma, ||e_p|| < eps_p, "
       "H, theta', q', q_bar, p, tau_m bounded")
def bounded_signals(ctx: Context, done: Done):
    """(43): V(t) <= V(0) by (42) and V >= W radially unbounded (35), so every signal stays in a compact set."""
    pos, _, dec = chain(ctx)
    ok, why = _premises(done, (pos, dec))
    b = step_bounds(ctx)
    detail = ((why + "; ") if why else f"premises {pos}, {dec} hold; ") + (
        f"for the step from rest at q = 0 to q_d = {np.round(b['qd'], 6).tolist()}: V(0) = {b['V0']:.4g} J, "
        f"||e_sigma||_inf <= V(0)/min Gamma = {b['eps_sigma']:.4g} rad, ||e_p||_inf <= sqrt(2 V(0)/min Kp) = "
        f"{b['eps_p']:.4g} rad, |theta'| <= sqrt(2 V(0)/min J) = {b['dtheta']:.4g} rad/s")
    return "proof", 0.0, ok, detail


@timed("a3_assumption", "A3 (44)", "Kd S^-1 1 eps_sigma + Kp 1 eps_p < gamma elementwise, eps from (43) for the "
       "step (an assumption: no other step needs it)", required=False)
def a3_assumption(ctx: Context, done: Done):
    """A3 (44) evaluated with the eps of (43) for the step, its margin, and the necessary condition at t = 0."""
    b = step_bounds(ctx)
    ga = ctx.gain_values()
    Kp, Kd, S, G = ga["Kp"], ga["Kd"], ga["S"], ga["Gamma"]
    lhs = Kd / S * b["eps_sigma"] + Kp * b["eps_p"]
    margin = float((G - lhs).min())
    per_joint = Kd / S * b["V0"] / G + Kp * np.sqrt(2 * b["V0"] / Kp)
    at0 = Kd / S * np.abs(b["qd"]).max()
    detail = (f"eps_sigma = {b['eps_sigma']:.4g} rad, eps_p = {b['eps_p']:.4g} rad (from V(0) = {b['V0']:.4g} J); "
              "lhs " + ", ".join(f"{x:.4g}" for x in lhs) + " vs gamma " + ", ".join(f"{x:.4g}" for x in G)
              + f": margin min(gamma - lhs) = {margin:.4g} Nm; per-joint bounds |e_sigma_i| <= V(0)/Gamma_i, "
              "|e_p_i| <= sqrt(2 V(0)/Kp_i) give lhs " + ", ".join(f"{x:.4g}" for x in per_joint)
              + "; necessary at t = 0 (eps_sigma >= max|q_d|): Kd S^-1 max|q_d| = "
              + ", ".join(f"{x:.4g}" for x in at0) + " < gamma: " + str(bool(np.all(at0 < G)))
              + "; not a premise of any obligation: the LaSalle step closes through (48) and (49) without A3 "
              "(the paper uses it in (50))")
    return Outcome("proof", max(0.0, -margin), margin > 0, detail,
                   figure=f"margin min(gamma - lhs) = {margin:.4g} Nm (must be > 0)")


def _strict_link_friction(ctx: Context, done: Done) -> tuple[bool | None, str]:
    """Whether q'^T tau_fl(q') > 0 for every q' != 0 follows exactly: A2's certificate (friction_dissipative,
    method proof: tau_fl,i = b_i v_i + F_i level(v_i) tanh(v_i / w), b, F >= 0, level >= 1) and b_i + F_i > 0
    for every joint, since then v_i tau_fl,i = b_i v_i^2 + F_i level v_i tanh(v_i / w) > 0 for v_i != 0.
    ``None`` when the certificate is not available (the strictness is then sampled)."""
    fd = done.get("friction_dissipative")
    if fd is None or not fd.passed or fd.method is not Method.PROOF:
        return None, "A2's exact friction form not established"
    b = np.asarray(_param(ctx.symbolic, "link_viscous")[1], dtype=float)
    F = np.asarray(_param(ctx.symbolic, "link_coulomb")[1], dtype=float)
    if b.size != ctx.n or F.size != ctx.n:
        return None, "no link friction parameters"
    strict = bool(np.all(b + F > 0))
    return strict, ("link friction b v + F level(v) tanh(v/w) exactly (A2) with b + F = "
                    + ", ".join(f"{x:.3g}" for x in b + F) + " Nm(s/rad) per joint: every v_i tau_fl,i > 0 for "
                    f"v_i != 0, so q'^T tau_fl > 0 for q' != 0: {strict}")


@timed("invariant_set_rest", "(45)", "on {V' = 0}: theta' = 0, e_p' = 0, q' = 0, hence p' = q_bar' = 0")
def invariant_set_rest(ctx: Context, done: Done):
    """(45) from (42): each term of its right-hand side is <= 0 and vanishes only if theta' = 0 (Km > 0),
    e_p' = 0 (Kd > 0), and H q'^T tau_fl = 0: H = 0 gives q' = 0 by (31), and q'^T tau_fl = 0 gives q' = 0
    because every joint's link friction has b_i + F_i > 0 in A2's exact form (for V_PBC the factor H is 1);
    then q_bar' = J_qbar theta' = 0 (13), p' = q_bar' + e_p' = 0.  Without A2's exact form the strictness
    of the link friction is sampled (method ``sampled``)."""
    _, _, dec = chain(ctx)
    ok_prem, why = _premises(done, (dec, "friction_dissipative", "energy_nonnegative"))
    ga = ctx.gain_values()
    gains_ok = bool(ga["Km"].min() > 0 and ga["Kd"].min() > 0)
    head = ((why + "; ") if why else f"premises {dec}, A2, (31) hold; ") + (
        f"min Km {ga['Km'].min():.4g}, min Kd {ga['Kd'].min():.4g} > 0: {gains_ok}; ")
    exact, note = _strict_link_friction(ctx, done)
    if exact is not None:
        detail = head + note + ("" if exact else "; without strictly dissipative link friction V' = 0 does not "
                                "force q' = 0")
        return Outcome("proof", 0.0 if exact else 1.0, ok_prem and gains_ok and exact, detail,
                       fix="" if exact else "every joint needs link friction (link_viscous or link_coulomb > 0)")
    m = ctx.numeric
    rng = ctx.rng(45)
    v = np.hstack([rng.uniform(-3, 3, (m.n, ctx.options.samples)), rng.uniform(-1e-4, 1e-4, (m.n, 200))])
    p = evaluate({"p": ca.dot(m.dq, m.tau_fl)}, [m.dq[i] for i in range(m.n)], v)["p"].ravel()
    strict = bool(np.all(p > 0))
    detail = head + (f"{note}: q'^T tau_fl(q') > 0 at {v.shape[1]} nonzero q' (200 within 1e-4 rad/s): {strict} "
                     f"(min {p.min():.3g} W)")
    if not strict:
        detail += "; without strictly dissipative link friction V' = 0 does not force q' = 0"
    return Outcome("sampled", 0.0 if strict else float(max(0.0, -p.min())), ok_prem and gains_ok and strict,
                   detail, samples=v.shape[1])


@timed("rest_balance", "(46)-(47)", "at rest on the invariant set q = q_bar and the motor equation with the law "
       "reduces to J_qbar^T Gamma sat[Gamma^-1 (Kd S^-1 e_sigma + Kp e_p)] = 0")
def rest_balance(ctx: Context, done: Done):
    """(46)-(47): with q' = theta' = 0 constant, (1) gives g(q) = tau_c(theta - q), whose only solution is
    q = q_bar (P4, (10)); then ``tau_law - tau_fm(0) - tau_c(theta - q_bar) - J_qbar^T Gamma y = 0``
    and ``psi = e_sigma`` identically on (9) (exact, sat an opaque atom y)."""
    ok_prem, why = _premises(done, ("total_hessian_positive", "static_gradient"))

    def build(ctx, m, exact):
        pm = abstract_jqbar(m) if exact else m
        s = ctx.signals(pm)
        out = ctx.law_output(pm, s)
        n = pm.n
        y = out.terms.get("sat", ca.SX.zeros(n))
        jq = pm.Jq if exact else J_qbar(m, s.qbar)
        zero = ca.SX.zeros(n)
        motor = out.tau - ca.substitute(pm.tau_fm, pm.dtheta, zero) - pm.tau_c(pm.theta - pm.q)
        r = ca.vertcat(motor - ca.mtimes(jq.T, s.gains["Gamma"] * y),
                       out.terms.get("psi", zero) - (s.qd - s.qbar - s.z))
        scale = _abs(out.tau, pm.tau_c(pm.theta - pm.q))
        r, scale = ca.substitute([r, scale], [pm.q, pm.dq, pm.dtheta], [s.qbar, zero, zero])
        r, scale = _on_static_manifold(pm, s.qbar, r, scale)
        return r, scale, s
    method, worst, ok, detail = check_identity(ctx, build, 46, opaque_minmax=True)
    return method, worst, ok and ok_prem, ((why + "; ") if why else "premises P4, (10) hold; ") + detail


@timed("sat_zero", "(48)", "J_qbar^T Gamma sat[...] = 0 implies sat[...] = 0, i.e. Kd S^-1 e_sigma + Kp e_p = 0")
def sat_zero(ctx: Context, done: Done):
    """(48), exactly: J_qbar = J_t^{-1} J_c is nonsingular (J_t > 0 by P4's certificate, J_c = diag(K) with
    K > 0 by (5)), Gamma > 0 is diagonal, so J_qbar^T Gamma y = 0 (the law at rest, (46)-(47)) gives y = 0;
    and the code's sat is the clip (26), zero only at 0, so its argument Gamma^-1 (Kd S^-1 e_sigma + Kp e_p)
    vanishes.  Cross-check on the law itself: at rest on (9), unsaturated, the torque's Jacobian in q_d
    (which enters only through the sat argument) is J_qbar^T Kd S^-1; its smallest singular value over
    sampled q_bar must be > 0."""
    ok_prem, why = _premises(done, ("rest_balance", "total_hessian_positive", "spring_hessian", "sat_sgn"))
    m = ctx.numeric
    n = m.n
    s = ctx.signals(m)
    ga = ctx.gain_values()
    K = np.array(ca.evalf(m.K)).ravel()
    signs_ok = bool(K.min() > 0 and ga["Gamma"].min() > 0)
    tau = ctx.bind_gains(ctx.law_output(m, s).tau, s)
    zero = ca.SX.zeros(n)
    D = ca.jacobian(tau, s.qd)
    D = ca.substitute(D, ca.vertcat(m.q, m.dq, m.dtheta, s.z), ca.vertcat(s.qbar, zero, zero, zero))
    (D,) = _on_static_manifold(m, s.qbar, D)
    rng = ctx.rng(48)
    qb = rng.uniform(-np.pi, np.pi, (n, ctx.options.samples))
    small = 0.5 * (ga["Gamma"] * ga["S"] / ga["Kd"])[:, None] * rng.uniform(-1, 1, qb.shape)  # |sat arg| <= 0.5
    syms = [*(s.qbar[i] for i in range(n)), *(s.qd[i] for i in range(n))]
    mats = evaluate({"D": D}, syms, np.vstack([qb, qb + small]))["D"].T.reshape(-1, n, n)
    smin = float(np.linalg.svd(mats, compute_uv=False)[:, -1].min()) if np.all(np.isfinite(mats)) else 0.0
    ok = ok_prem and smin > 1e-9 and signs_ok
    return "proof", max(0.0, -smin), ok, (((why + "; ") if why else "premises (46)-(47), P4, (5), (26) hold; ")
                                          + f"min K {K.min():.4g} Nm/rad, min Gamma {ga['Gamma'].min():.4g} Nm > 0: "
                                          f"{signs_ok}; J_qbar^T Gamma nonsingular, sat = 0 only at 0; cross-check: "
                                          f"min sigma(d tau / d q_d) at rest, unsaturated, over {qb.shape[1]} "
                                          f"q_bar on (9): {smin:.4g} Nm/rad (must be > 0)")


@timed("proxy_rest", "(49)-(50)", "e_p' = 0 with (25) and sat[...] = 0 gives Kp e_p = 0, so e_p = 0, then e_sigma = 0")
def proxy_rest(ctx: Context, done: Done):
    """(49)-(50): the law's e_p' at theta' = 0 with every sat node set to 0 is exactly ``-Kd^{-1} Kp e_p``
    (SymPy, opaque sat atoms), nonsingular, so e_p' = 0 forces e_p = 0, and (48) then Kd S^-1 e_sigma = 0.
    Sampled at rest where the sat argument is 0."""
    ok_prem, why = _premises(done, ("sat_zero",))
    m = ctx.numeric
    s = ctx.signals(m)
    zdot = ctx.law(m, s, ProxyScheme.EXPLICIT).z_dot
    zdot = ca.substitute(zdot, s.dtheta, ca.SX.zeros(m.n))
    tr = to_sympy(zdot, opaque_minmax=True, positive=ctx.positive)
    sub = {a: 0 for a in tr.atoms}
    sym = tr.symbols
    exact_ok = True
    for i, e in enumerate(tr.exprs):
        kp, kd, ep = (sym.get(entry_name(b, i, m.n)) for b in ("Kp", "Kd", "ep"))
        target = -kp / kd * ep if kp is not None and kd is not None and ep is not None else None
        if target is None or sp.simplify(e.subs(sub) - target) != 0:
            exact_ok = False
    # samples: at rest, q_d such that the sat argument is 0
    ga = ctx.gain_values()
    rng = ctx.rng(49)
    N = ctx.options.samples
    qb, ep = rng.uniform(-np.pi, np.pi, (m.n, N)), rng.uniform(-0.5, 0.5, (m.n, N))
    es = -ga["S"][:, None] / ga["Kd"][:, None] * ga["Kp"][:, None] * ep
    qd = qb + ep + es
    f = ctx.bind_gains(zdot, s)
    syms = [*(s.qbar[i] for i in range(m.n)), *(s.z[i] for i in range(m.n)), *(s.qd[i] for i in range(m.n))]
    extra = [x for x in ca.symvar(f) if not any(ca.is_equal(x, y) for y in syms)]
    fz = ca.substitute(f, ca.vertcat(*extra), ca.SX.zeros(len(extra))) if extra else f
    ev = evaluate({"z": fz}, syms, np.vstack([qb, ep, qd]))["z"]
    target = -ga["Kp"][:, None] / ga["Kd"][:, None] * ep
    rel = float((np.abs(ev - target) / (1 + np.abs(target))).max())
    ok = ok_prem and exact_ok and rel <= RTOL and ga["Kp"].min() > 0
    detail = (((why + "; ") if why else "premise (48) holds; ") + "e_p'|_{sat = 0, theta' = 0} = -Kd^-1 Kp e_p: "
              + ("exact" if exact_ok else "NOT exact") + f"; {N} rest points with sat argument 0: max relative "
              f"deviation {rel:.3g} (tolerance {RTOL:g})")
    return "proof" if exact_ok else "numeric", rel, ok, detail


@timed("lasalle_equilibrium", "(50)-(51)", "the largest invariant set in {V' = 0} is the equilibrium (51): "
       "globally asymptotically stable (nonsmooth LaSalle)")
def lasalle_equilibrium(ctx: Context, done: Done):
    """Theorem 1 from its premises: V (35) positive definite and radially unbounded, V' <= 0 (42),
    {V' = 0} at rest (45), q = q_bar and sat = 0 (46)-(48), e_p = e_sigma = 0 (49)-(50), and (51)."""
    pos, _, dec = chain(ctx)
    premises = (pos, dec, "bounded_signals", "invariant_set_rest", "rest_balance", "sat_zero", "proxy_rest",
                "equilibrium")
    ok, why = _premises(done, premises)
    return "proof", 0.0, ok, ((why + "; ") if why else f"premises {', '.join(premises)} hold; ") + (
        "e_p = 0, e_sigma = 0 give p = q_d = q_bar = q and theta = theta_d (9), (51); A3 (44) is not a premise")


@timed("lyapunov_positive_pbc", "(35)", "V_PBC = H + 1/2 theta'^T J theta' + 1/2 e_p^T Kp e_p + ||Gamma e_sigma||_1 "
       "is positive definite and radially unbounded")
def lyapunov_positive_pbc(ctx: Context, done: Done):
    """(35) for the Lyapunov function derived for PBC (:func:`~fjr_symbolic.verify.law_checks.lyapunov_pbc`)."""
    return _positive(ctx, done, True)


@timed("lyapunov_rate_pbc", "(36)-(40)", "V_PBC' along the closed loop with the law equals (40) with H for K_H H")
def lyapunov_rate_pbc(ctx: Context, done: Done):
    """(36)-(40) for V_PBC: the same identity check as ``lyapunov_rate`` with the H-weight 1."""
    return rate_identity(ctx, pbc_v=True)


@timed("lyapunov_nonincreasing_pbc", "(42)", "V_PBC' <= -q'^T tau_fl - theta'^T tau_fm - theta'^T Km theta' "
       "- e_p'^T Kd e_p' + theta'^T u <= 0")
def lyapunov_nonincreasing_pbc(ctx: Context, done: Done):
    """(42) for V_PBC from its premises, and V_PBC' sampled along the closed loop."""
    return nonincreasing(ctx, done, ("lyapunov_rate_pbc", "sign_lemma", "proxy_solves_implicit",
                                     "friction_dissipative"), "(40) for V_PBC, (41), (25)/(27), A2", pbc_v=True)


PBC_V_CHECKS = (lyapunov_positive_pbc, lyapunov_rate_pbc, lyapunov_nonincreasing_pbc)
"""The derived PBC Lyapunov chain, run with ``--law pbc``."""

REST_CHECKS = (lyapunov_positive, bounded_signals, a3_assumption, invariant_set_rest, rest_balance, sat_zero,
               proxy_rest, lasalle_equilibrium)
"""(35), (43), A3 (44), (45)-(51), in order (after (42) and (51))."""
