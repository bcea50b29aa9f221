"""Obligations on the law and the Lyapunov argument: (26), (25), (31), (33), (34), (36)-(40), (41), (42), (51).

Residuals are structured so that nothing needs M^{-1}, J_t^{-1} or a Newton iterate:

* ``M q''`` is the plant's right-hand side: the residual is affine in a symbol ``a`` for
  q'', its ``a``-part is checked to be ``mu^T M a`` (``mu = q'`` for H, ``K_H H q'`` for V)
  and replaced by ``mu^T (tau_c - C q' - g - tau_fl)``;
* (9) is imposed exactly by parametrising its solution set: ``theta = q_bar + K^{-1} g(q_bar)``;
* (13) ``q_bar' = J_qbar theta'`` is imposed with J_qbar a matrix of free symbols
  (:class:`~fjr_symbolic.verify.context.AbstractJqbarModel`), so the law's J_qbar is that matrix;
* ``sat[...]`` is an opaque atom (the identity (40) holds for any value of it), ``sgn(e_sigma)``
  is the selection ``sign`` that AD of ``|.|`` produces.
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np
import sympy as sp

from fjr_symbolic.energy import J_qbar, link_energy, lyapunov, static_residual
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws.common import psi as psi_of
from fjr_symbolic.model import FJRModel
from fjr_symbolic.verify.cas import exact_zero, to_sympy
from fjr_symbolic.verify.context import RTOL, AbstractJqbarModel, Context, abstract_jqbar, evaluate, timed
from fjr_symbolic.verify.identity import check_identity, numeric_residual, sample_symbols
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]


def _abs(*exprs: ca.SX) -> ca.SX:
    return sum((ca.sum1(ca.sum2(ca.fabs(ca.densify(e)))) for e in exprs), ca.SX(0))


def _on_static_manifold(m: FJRModel, qbar: ca.SX, *exprs: ca.SX) -> list[ca.SX]:
    """Impose (9) exactly: ``theta = q_bar + K^{-1} g(q_bar)``."""
    theta = qbar + m.at(m.g, q=qbar) / m.K
    return ca.substitute(list(exprs), [m.theta], [theta])


def _premises(done: Done, names: tuple[str, ...]) -> tuple[bool, str]:
    missing = [n for n in names if n not in done]
    failed = [n for n in names if n in done and not done[n].passed]
    parts = []
    if failed:
        parts.append("premise(s) FAILED: " + ", ".join(f"{done[n].equation} {n}" for n in failed))
    if missing:
        parts.append("premise(s) not run: " + ", ".join(missing))
    return not failed and not missing, "; ".join(parts)


def _plant_force(m: FJRModel) -> ca.SX:
    """``M q''`` from (1): ``tau_c(phi) - C q' - g - tau_fl``."""
    return m.tau_c(m.phi) - ca.mtimes(m.C, m.dq) - m.g - m.tau_fl


# ---------------------------------------------------------------------------------------------- (26)
def _in_sgn(w: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Residual of ``w in sgn(s)`` elementwise: 0 iff |w| <= 1 and w s = |s| (continuous)."""
    return np.maximum(np.abs(w) - 1, 0) + (np.abs(s) - w * s) / (1 + np.abs(s))


@timed("sat_sgn", "(26)", "y = sgn(z - y) <=> y = sat(z)")
def sat_sgn(ctx: Context, done: Done):
    """(26), by case analysis on the sign of z - y, and sampled with the boundaries z = +-1.

    Proof: if z - y > 0 then y = 1 and z > 1; if z - y < 0 then y = -1 and z < -1; if
    z = y then y in [-1, 1].  So the unique solution is the clip of z to [-1, 1]; the
    implementation must be that clip (checked on its SymPy image, region by region).
    """
    z = ca.SX.sym("z")
    y_expr = ctx.sat(z)
    notes = []
    proof_ok = False
    try:
        img = to_sympy(y_expr).exprs[0]
        zs = next(iter(img.free_symbols)) if img.free_symbols else sp.Symbol("z", real=True)
        t = sp.Symbol("t", positive=True)
        above = sp.simplify(img.subs(zs, 1 + t)) == 1
        below = sp.simplify(img.subs(zs, -1 - t)) == -1
        clip_forms = {sp.Min(1, sp.Max(-1, zs)), sp.Max(-1, sp.Min(1, zs)), zs / sp.Max(1, sp.Abs(zs))}
        middle = img in clip_forms
        proof_ok = bool(above and below and middle and len(img.free_symbols) == 1)
        notes.append(f"case analysis: sat = 1 for z > 1: {above}, -1 for z < -1: {below}, "
                     f"the clip min(1, max(-1, z)) in between: {middle}")
    except NotImplementedError as exc:
        notes.append(f"no SymPy image ({exc})")
    n_pts = ctx.options.samples
    zs_num = ctx.rng(26).uniform(-5, 5, n_pts)
    bnd = np.array([1, -1, 0, 1 + 1e-12, 1 - 1e-12, -1 + 1e-12, -1 - 1e-12, 1e-300, -1e-300, 2, -2])
    zv = np.concatenate([zs_num, bnd])
    yv = evaluate({"y": y_expr}, [z], zv[None, :])["y"].ravel()
    res = _in_sgn(yv, zv - yv)
    worst = float(res.max()) if np.all(np.isfinite(res)) else float("inf")
    num_ok = worst <= 1e-12
    notes.append(f"{zv.size} points (z in [-5, 5] and the switching points +-1, 0): "
                 f"max residual of y in sgn(z - y) = {worst:.3g} (tolerance 1e-12)")
    if not proof_ok:
        notes.append("not recognised as the clip: sampled only")
    return ("proof" if proof_ok else "numeric"), worst, bool(num_ok), "; ".join(notes)


# ---------------------------------------------------------------------------------------------- (25)
@timed("proxy_solves_implicit", "(25)",
       "e_p' of (25) solves (24): Kp e_p + Kd e_p' in Gamma sgn(psi - S e_p')")
def proxy_solves_implicit(ctx: Context, done: Done):
    """(25) solves (24): set membership at random points and where sat switches (|arg| = 1)."""
    m = ctx.numeric
    s = ctx.signals(m)
    out = ctx.law_output(m, s)
    g = s.gains
    p = psi_of(m, s)
    w = (g["Kp"] * s.z + g["Kd"] * out.z_dot) / g["Gamma"]
    sg = p - g["S"] * out.z_dot
    exprs = {k: ctx.bind_gains(v, s) for k, v in (("w", w), ("s", sg), ("psi", p))}
    syms = [s.q, s.theta, s.dq, s.dtheta, s.z, s.qbar, s.qd]
    flat = [x[i] for x in syms for i in range(m.n)]
    n_pts = ctx.options.samples
    rng = ctx.rng(25)
    vals = sample_symbols(flat, rng, n_pts, {"ep": 0.5, "dtheta": 2.0, "dq": 2.0})
    # boundary points: choose q_d so that the sat argument is exactly +-1, +-(1 +- 1e-9) or 0
    n_b = max(n_pts // 5, 100)
    bvals = sample_symbols(flat, rng, n_b, {"ep": 0.5, "dtheta": 2.0, "dq": 2.0})
    n = m.n
    qd_rows = slice(6 * n, 7 * n)
    ep_rows = slice(4 * n, 5 * n)
    bvals[qd_rows] = 0.0
    psi0 = evaluate({"psi": exprs["psi"]}, flat, bvals)["psi"]
    ga = ctx.gain_values()
    target = rng.choice([1.0, -1.0, 1 + 1e-9, 1 - 1e-9, -1 + 1e-9, -1 - 1e-9, 0.0], size=(n, n_b))
    Kp, Kd, S, Gm = (ga[k][:, None] for k in ("Kp", "Kd", "S", "Gamma"))
    bvals[qd_rows] = S / Kd * (target * Gm - Kp * bvals[ep_rows]) - psi0
    allv = np.hstack([vals, bvals])
    ev = evaluate({"w": exprs["w"], "s": exprs["s"]}, flat, allv)
    res = _in_sgn(ev["w"], ev["s"])
    worst = float(res.max()) if np.all(np.isfinite(res)) else float("inf")
    ok = worst <= 1e-9
    return "numeric", worst, ok, (f"{n_pts} random points and {n_b} on the switching set of sat (|arg| = 1, "
                                  f"1 +- 1e-9, 0): max residual of membership {worst:.3g} (tolerance 1e-9)")


# ---------------------------------------------------------------------------------------------- (31)
@timed("energy_nonnegative", "(31)", "H >= 0, and H = 0 exactly at q' = 0, q = q_bar")
def energy_nonnegative(ctx: Context, done: Done):
    """(31): H = 1/2 q'^T M q' + [U_t(q) - U_t(q_bar)]; the first term >= 0 (= 0 iff q' = 0) by P1,
    the bracket >= 0 (= 0 iff q = q_bar) since U_t(., theta) is strictly convex (P4) and q_bar is
    its stationary point (9)-(10).  H(q_bar, 0) = 0 is checked exactly; H >= 0 is sampled."""
    ok_prem, why = _premises(done, ("inertia_positive", "total_hessian_positive", "static_gradient"))
    notes = [why] if why else ["premises P1 (M > 0, sampled), P4 (certificate), (10) hold"]
    exact_ok = None
    if ctx.options.exact:
        s = ctx.symbolic
        qb = ca.SX.sym("qbar", s.n)
        exact_ok, _ = exact_zero(link_energy(s, qb, ca.SX.zeros(s.n), s.theta, qb))
        notes.append("H(q = q_bar, q' = 0) = 0: " + ("exact" if exact_ok else "NOT zero"))
    m = ctx.numeric
    qb = ca.SX.sym("qbar", m.n)
    (H,) = _on_static_manifold(m, qb, link_energy(m, m.q, m.dq, m.theta, qb))
    scale = _abs(ca.mtimes(m.M, m.dq) * m.dq) + ca.fabs(m.U_g) + ca.sumsqr(m.q - qb) * ca.sum1(m.K)
    syms = ca.symvar(ca.vertcat(H, scale))
    n_pts = ctx.options.samples
    rng = ctx.rng(31)
    vals = sample_symbols(syms, rng, n_pts, {"dq": 3.0})
    near = sample_symbols(syms, rng, 500, {"dq": 1e-4})
    # near the minimum: q = q_bar + tiny
    names = [x.name() for x in syms]
    for i in range(m.n):
        if f"q_{i}" in names and f"qbar_{i}" in names:
            near[names.index(f"q_{i}")] = near[names.index(f"qbar_{i}")] + rng.uniform(-1e-4, 1e-4, 500)
    ev = evaluate({"H": H, "s": scale}, syms, np.hstack([vals, near]))
    viol = np.maximum(-ev["H"], 0) / (1 + ev["s"])
    worst = float(viol.max()) if np.all(np.isfinite(viol)) else float("inf")
    num_ok = worst <= RTOL
    notes.append(f"{n_pts} random and 500 near-minimum points on (9): min H {float(ev['H'].min()):.3g} J, "
                 f"largest relative violation {worst:.3g} (tolerance {RTOL:g})")
    ok = ok_prem and num_ok and exact_ok is not False
    return "proof", worst, ok, "; ".join(notes)


# ---------------------------------------------------------------------------------------------- (33)
@timed("energy_rate_term_dissipative", "(33)", "theta'^T u <= 0 for u of (32)")
def energy_rate_term_dissipative(ctx: Context, done: Done):
    """(33): theta'^T u = -sum_i rho_i theta'_i^2 sum_j q'_j^2 (exact), a sum of nonpositive terms."""
    def build(ctx, m, exact):
        pm = abstract_jqbar(m) if exact else m
        s = ctx.signals(pm)
        u = ctx.law_output(pm, s).terms.get("u", ca.SX.zeros(pm.n))
        form = -ca.dot(s.gains["rho"], s.dtheta ** 2) * ca.sumsqr(s.dq)
        return ca.dot(s.dtheta, u) - form, ca.fabs(form), s
    method, worst, ok, detail = check_identity(ctx, build, 33, ranges={"dq": 3.0, "dtheta": 3.0})
    # and the inequality itself at the samples
    m = ctx.numeric
    s = ctx.signals(m)
    u = ctx.law_output(m, s).terms.get("u", ca.SX.zeros(m.n))
    power = ctx.bind_gains(ca.dot(s.dtheta, u), s)
    scale = ctx.bind_gains(_abs(s.dtheta * u), s)
    syms = ca.symvar(ca.vertcat(power, scale))
    ev = evaluate({"p": power, "s": scale}, syms, sample_symbols(syms, ctx.rng(34), ctx.options.samples))
    viol = float((np.maximum(ev["p"], 0) / (1 + ev["s"])).max())
    ineq_ok = viol <= RTOL
    if method == "exact" and ok:
        return "proof", 0.0, ineq_ok, f"theta'^T u = -sum rho_i theta'_i^2 |q'|^2 with rho > 0: {detail}"
    return "numeric", max(worst, viol), ok and ineq_ok, (f"theta'^T u is not the form of (32) exactly; sampled "
                                                        f"max relative violation of <= 0: {viol:.3g}; {detail}")


# ---------------------------------------------------------------------------------------------- (34)
@timed("energy_rate", "(34)", "H' = -q'^T tau_fl + theta'^T tau_c(phi) - theta'^T g(q_bar) along (1)")
def energy_rate(ctx: Context, done: Done):
    """(34): along the plant (1) (M q'' its right-hand side), using P2 and (9) (exactly imposed)."""
    def build(ctx, m, exact):
        n = m.n
        qb, v, a = ca.SX.sym("qbar", n), ca.SX.sym("dqbar", n), ca.SX.sym("ddq", n)
        H = link_energy(m, m.q, m.dq, m.theta, qb)
        Hd = ca.jtimes(H, ca.vertcat(m.q, m.dq, m.theta, qb), ca.vertcat(m.dq, a, m.dtheta, v))
        w = ca.jacobian(Hd, a).T - ca.mtimes(m.M, m.dq)
        f = _plant_force(m)
        target = -ca.dot(m.dq, m.tau_fl) + ca.dot(m.dtheta, m.tau_c(m.phi)) - ca.dot(m.dtheta, m.at(m.g, q=qb))
        R = ca.substitute(Hd, a, ca.SX.zeros(n)) + ca.dot(m.dq, f) - target
        scale = _abs(m.dq * f, m.dtheta * m.tau_c(m.phi), m.dq * m.tau_fl) + _abs(ca.mtimes(m.M, m.dq))
        res, scale = _on_static_manifold(m, qb, ca.vertcat(R, w), scale)
        return res, scale, None
    return check_identity(ctx, build, 340, ranges={"dq": 3.0, "dtheta": 3.0, "dqbar": 3.0})


# ---------------------------------------------------------------------------------------------- (36)-(40)
def lyapunov_pbc(m: FJRModel, s, H: ca.SX) -> ca.SX:
    """``V_PBC = H + 1/2 theta'^T J theta' + 1/2 e_p^T Kp e_p + ||Gamma e_sigma||_1`` [J]: (35) with H for 1/2 K_H H^2.

    Derived here for PBC (28) (the paper's ref. [38] is not in the repo): by (9) and the
    envelope theorem ``d/dt U_t(q_bar(theta), theta) = theta'^T tau_c(theta - q_bar) = theta'^T g(q_bar)``,
    so ``H + 1/2 theta'^T J theta'`` has the rate ``-q'^T tau_fl - theta'^T tau_fm + theta'^T (tau_m - g(q_bar))``
    and the g(q_bar) of (28) cancels; the proxy terms then follow (39)-(41) unchanged.
    """
    es = s.qd - s.qbar - s.z
    return (H + 0.5 * ca.dot(m.dtheta, m.J * m.dtheta) + 0.5 * ca.dot(s.z, s.gains["Kp"] * s.z)
            + ca.sum1(ca.fabs(s.gains["Gamma"] * es)))


def _closed_loop(ctx: Context, m: FJRModel, exact: bool, pbc_v: bool = False) -> dict:
    """V' along the closed loop (1) + law + (25), and the right-hand sides of (40) and (42).

    ``pbc_v``: use :func:`lyapunov_pbc` instead of (35) (the H-weight K_H H becomes 1)."""
    pm = abstract_jqbar(m) if exact else m
    n = pm.n
    s = ctx.signals(pm)
    out = ctx.law_output(pm, s)
    g = s.gains
    a = ca.SX.sym("ddq", n)
    ddth = (out.tau - pm.tau_fm - pm.tau_c(pm.phi)) / pm.J
    qbd = (ca.mtimes(pm.Jq, s.dtheta) if isinstance(pm, AbstractJqbarModel)
           else ca.mtimes(J_qbar(m, s.qbar), s.dtheta))
    epd = out.z_dot
    H = link_energy(pm, pm.q, pm.dq, pm.theta, s.qbar)
    if pbc_v:
        V, weight = lyapunov_pbc(pm, s, H), ca.SX(1)
    else:
        V = lyapunov(pm, pm.q, pm.dq, pm.theta, pm.dtheta, s.qbar, s.z, s.qd, g["Kp"], g["Gamma"], g["KH"])
        weight = g["KH"] * H
    x = ca.vertcat(pm.q, pm.dq, pm.theta, pm.dtheta, s.qbar, s.z)
    xd = ca.vertcat(pm.dq, a, pm.dtheta, ddth, qbd, epd)
    Vd = ca.jtimes(V, x, xd)
    f = _plant_force(pm)
    w = ca.jacobian(Vd, a).T - weight * ca.mtimes(pm.M, pm.dq)
    es = s.qd - s.qbar - s.z
    esd = -qbd - epd
    y = out.terms.get("sat", ca.SX.zeros(n))
    u = out.terms.get("u", ca.SX.zeros(n))
    base = (-weight * ca.dot(pm.dq, pm.tau_fl) - ca.dot(pm.dtheta, pm.tau_fm)
            - ca.dot(pm.dtheta, g["Km"] * pm.dtheta) - ca.dot(epd, g["Kd"] * epd))
    sgn_es = ca.sign(g["Gamma"] * es)  # the selection of sgn(e_sigma) that AD of |Gamma e_sigma| makes
    rhs40 = base + ca.dot(pm.dtheta, u) - ca.dot(esd, g["Gamma"] * y) + ca.dot(esd, g["Gamma"] * sgn_es)
    rhs42 = base + (ca.dot(pm.dtheta, u) if pbc_v else -ca.dot(g["rho"], pm.dtheta ** 2) * ca.sumsqr(pm.dq))
    Vd_free = ca.substitute(Vd, a, ca.SX.zeros(n)) + weight * ca.dot(pm.dq, f)
    scale = (_abs(Vd_free) + ca.fabs(weight) * _abs(pm.dq * f) + _abs(pm.dtheta * out.tau)
             + _abs(esd * g["Gamma"]) + _abs(epd * g["Kd"] * epd) + ca.fabs(base))
    return {"s": s, "qbar": s.qbar, "Vd_free": Vd_free, "w": w, "rhs40": rhs40, "rhs42": rhs42,
            "scale": scale, "model": pm, "H": H, "ddq": ca.solve(pm.M, f) if not exact else None, "Vd": Vd, "a": a}


def rate_identity(ctx: Context, pbc_v: bool = False):
    """(36)-(40) as an identity check (see :func:`lyapunov_rate`)."""
    def build(ctx, m, exact):
        cl = _closed_loop(ctx, m, exact, pbc_v)
        res, scale, H = _on_static_manifold(m, cl["qbar"], ca.vertcat(cl["Vd_free"] - cl["rhs40"], cl["w"]),
                                            cl["scale"], cl["H"])
        return res, scale, {"signals": cl["s"], "atoms": (H,)}
    return check_identity(ctx, build, 40, opaque_minmax=True,
                          ranges={"ep": 0.5, "dq": 2.0, "dtheta": 2.0})


@timed("lyapunov_rate", "(36)-(40)", "V' along the closed loop with (29) equals the right-hand side of (40)")
def lyapunov_rate(ctx: Context, done: Done):
    """(36)-(40), using (34) implicitly (the plant), (9) imposed exactly, q_bar' = J_qbar theta' (13),
    (24) through the law's e_p', and sgn(e_sigma + S e_sigma') taken at the law's sat term (27)."""
    method, worst, ok, detail = rate_identity(ctx)
    if ctx.law_name is LawName.PBC and not ok:
        detail = ("with PBC (28) in place of (29) the term K_H H H' = K_H H (-q'^T tau_fl + theta'^T tau_c - "
                  "theta'^T g(q_bar)) of (36) is not cancelled: the terms -K_H H tau_c + K_H H g(q_bar) + tau_c of "
                  "(29) are what cancel it (see lyapunov_rate_pbc for PBC's own V); " + detail)
    return method, worst, ok, detail


# ---------------------------------------------------------------------------------------------- (41)
def _lemma_cases() -> tuple[bool, str]:
    """The scalar lemma y x (sgn(z + y) - sgn(z)) >= 0, x > 0, over the 9 sign cases of (z, z + y).

    In each case z = s1 alpha, z + y = s2 beta (alpha, beta > 0 unless the sign is 0), a
    set-valued sgn(0) is any c = (p - r) / (p + r) with p, r >= 0; the product times
    (p + r) is a polynomial in nonnegative variables whose coefficients must all be >= 0.
    """
    al, be, x, p, r = sp.symbols("alpha beta x p r", positive=True)
    c = (p - r) / (p + r)
    bad = []
    for s1 in (-1, 0, 1):
        for s2 in (-1, 0, 1):
            z = s1 * al
            zy = s2 * be
            y = zy - z
            sg_z = c if s1 == 0 else s1
            sg_zy = c if s2 == 0 else s2
            e = sp.expand(sp.cancel(y * x * (sg_zy - sg_z) * (p + r)))
            poly = sp.Poly(e, al, be, x, p, r)
            if any(coef < 0 for coef in poly.coeffs()):
                bad.append((s1, s2))
    return not bad, ("all 9 sign cases have nonnegative-coefficient certificates" if not bad
                     else f"cases without certificate: {bad}")


@timed("sign_lemma", "(41)", "y^T X (sgn(z + y) - sgn(z)) >= 0 for all y, z and diagonal X > 0")
def sign_lemma(ctx: Context, done: Done):
    """(41): elementwise case analysis (a proof), the code's sgn is a selection of the set-valued
    sgn (16), X = Gamma S^{-1} > 0 (the gains), and samples with z = 0 and z + y = 0."""
    cases_ok, why = _lemma_cases()
    notes = [why]
    xs = ca.SX.sym("x")
    try:
        img = to_sympy(ctx.sgn(xs)).exprs[0]
        t = sp.Symbol("t", positive=True)
        sym = next(iter(img.free_symbols)) if img.free_symbols else sp.Symbol("x", real=True)
        at0 = img.subs(sym, 0)
        sel_ok = bool(sp.simplify(img.subs(sym, t)) == 1 and sp.simplify(img.subs(sym, -t)) == -1
                      and at0.is_number and -1 <= float(at0) <= 1)
    except (NotImplementedError, TypeError) as exc:
        sel_ok = False
        notes.append(f"the code's sgn has no SymPy image ({exc})")
    notes.append(f"the code's sgn is a selection of (16) (1 for z > 0, -1 for z < 0, in [-1, 1] at 0): {sel_ok}")
    ga = ctx.gain_values()
    X = ga["Gamma"] / ga["S"]
    x_ok = bool(np.all(X > 0))
    n = ctx.n
    n_pts = ctx.options.samples
    rng = ctx.rng(41)
    yv = rng.uniform(-1, 1, (n, n_pts))
    zv = rng.uniform(-1, 1, (n, n_pts))
    k = n_pts // 3
    zv[:, :k] = np.where(rng.random((n, k)) < 0.5, 0.0, zv[:, :k])
    zv[:, k:2 * k] = np.where(rng.random((n, k)) < 0.5, -yv[:, k:2 * k], zv[:, k:2 * k])
    y, z = ca.SX.sym("y", n), ca.SX.sym("z", n)
    val = ca.dot(y, ca.SX(X) * (ctx.sgn(z + y) - ctx.sgn(z)))
    ev = evaluate({"v": val}, [*(y[i] for i in range(n)), *(z[i] for i in range(n))], np.vstack([yv, zv]))["v"]
    worst = float(np.maximum(-ev, 0).max())
    notes.append(f"{n_pts} samples (a third with z_i = 0, a third with z_i + y_i = 0), X = Gamma S^-1: "
                 f"min {float(ev.min()):.3g}")
    ok = cases_ok and sel_ok and x_ok and worst <= 1e-12
    return "proof", worst, ok, "; ".join(notes)


# ---------------------------------------------------------------------------------------------- (42)
@timed("lyapunov_nonincreasing", "(42)",
       "V' <= -K_H H q'^T tau_fl - theta'^T tau_fm - theta'^T Km theta' - e_p'^T Kd e_p' - "
       "sum rho_i theta'_i^2 |q'|^2 <= 0")
def lyapunov_nonincreasing(ctx: Context, done: Done):
    """(42) from (40), (41) with z = e_sigma, y = S e_sigma', X = Gamma S^{-1}, (27) (sat in
    sgn(sigma), checked as (25)), (33), (31) (H >= 0) and A2; and V' sampled along the closed loop."""
    return nonincreasing(ctx, done, ("lyapunov_rate", "sign_lemma", "proxy_solves_implicit",
                                     "energy_rate_term_dissipative", "energy_nonnegative", "friction_dissipative"),
                         "(40), (41), (25)/(27), (33), (31), A2")


def nonincreasing(ctx: Context, done: Done, premises: tuple[str, ...], label: str, pbc_v: bool = False):
    """(42) from its premises, and V' sampled along the closed loop (see :func:`lyapunov_nonincreasing`)."""
    ok_prem, why = _premises(done, premises)
    notes = [why] if why else [f"premises {label} hold"]
    m = ctx.numeric
    cl = _closed_loop(ctx, m, False, pbc_v)
    s = cl["s"]
    Vd = ca.substitute(cl["Vd"], cl["a"], cl["ddq"])
    exprs = _on_static_manifold(m, cl["qbar"], Vd, cl["rhs42"], cl["scale"])
    exprs = [ctx.bind_gains(e, s) for e in exprs]
    syms = ca.symvar(ca.vertcat(*exprs))
    n_pts = ctx.options.samples
    rng = ctx.rng(42)
    ranges = {"ep": 0.5, "dq": 2.0, "dtheta": 2.0}
    vals = sample_symbols(syms, rng, n_pts, ranges)
    # boundary: e_sigma_i = 0 (sgn set-valued) for a random subset of joints
    bvals = sample_symbols(syms, rng, max(n_pts // 5, 100), ranges)
    names = [x.name() for x in syms]
    for i in range(m.n):
        if all(f"{k}_{i}" in names for k in ("ep", "qd", "qbar")):
            pick = rng.random(bvals.shape[1]) < 0.5
            row = names.index(f"ep_{i}")
            bvals[row] = np.where(pick, bvals[names.index(f"qd_{i}")] - bvals[names.index(f"qbar_{i}")],
                                  bvals[row])
    ev = evaluate({"Vd": exprs[0], "b": exprs[1], "s": exprs[2]}, syms, np.hstack([vals, bvals]))
    rel1 = (ev["Vd"] - ev["b"]) / (1 + ev["s"])
    rel2 = ev["b"] / (1 + ev["s"])
    worst = float(max(rel1.max(), rel2.max(), 0.0)) if np.all(np.isfinite(rel1)) else float("inf")
    num_ok = worst <= RTOL
    notes.append(f"{vals.shape[1] + bvals.shape[1]} closed-loop points on (9) ({bvals.shape[1]} with some "
                 f"e_sigma_i = 0): max relative (V' - bound, bound) = {worst:.3g} (tolerance {RTOL:g}), "
                 f"max V' {float(ev['Vd'].max()):.3g} W")
    return "proof", worst, ok_prem and num_ok, "; ".join(notes)


# ---------------------------------------------------------------------------------------------- (51)
@timed("equilibrium", "(51)",
       "the closed-loop field vanishes at q = q_d, theta = theta_d, e_p = 0, q' = theta' = 0")
def equilibrium(ctx: Context, done: Done):
    """(51): at theta_d = q_d + K^{-1} g(q_d), q_bar = q_d solves (9), and M q'', J theta'', e_p' vanish."""
    def field(ctx, pm, qbar_value):
        m = pm
        s = ctx.signals(pm)
        out = ctx.law_output(pm, s)
        thd = ctx.theta_d(m, s.qd)
        vec = ca.vertcat(static_residual(m, s.qd, thd), _plant_force(pm),
                         out.tau - pm.tau_fm - pm.tau_c(pm.phi), out.z_dot)
        scale = _abs(m.at(m.g, q=s.qd), out.tau, pm.tau_c(pm.phi))
        old = [pm.q, pm.theta, pm.dq, pm.dtheta, s.z, s.qbar]
        qb = s.qd if qbar_value is None else qbar_value(m, thd)
        new = [s.qd, thd, ca.SX.zeros(m.n), ca.SX.zeros(m.n), ca.SX.zeros(m.n), qb]
        vec, scale = ca.substitute([vec, scale], old, new)
        return vec, scale, s

    def build(ctx, m, exact):
        return field(ctx, abstract_jqbar(m) if exact else m, None)

    method, worst, ok, detail = check_identity(ctx, build, 51)

    def newton(m, thd):
        return ctx.newton(m, thd, thd, ca.SX(1e-14), ca.SX(30), 30)[0]

    vec, scale, s = field(ctx, ctx.numeric, newton)
    vec, scale = ctx.bind_gains(vec, s), ctx.bind_gains(scale, s)
    w2, rel2, n_pts = numeric_residual(ctx, vec, scale, 52)
    ok2 = rel2 <= RTOL
    detail += f"; with q_bar from Newton (11) at theta_d: {n_pts} q_d, max |field| {w2:.3g}, relative {rel2:.2g}"
    return method, max(worst, w2), ok and ok2, detail


LAW_CHECKS = (sat_sgn, proxy_solves_implicit, energy_nonnegative, energy_rate_term_dissipative, energy_rate,
              lyapunov_rate, sign_lemma, lyapunov_nonincreasing, equilibrium)
"""The law and Lyapunov obligations, in order."""
