"""Obligations on the controller the firmware executes (beyond the paper): the proxy update and the Newton cap.

The paper proves the continuous-time law; the firmware integrates the proxy (25) over the
control period dt (explicit Euler, or the implicit scheme of
:func:`fjr_symbolic.laws.common.proxy`) and solves (9) by Newton (11) with a tolerance and
an iteration cap, warm-started from the previous tick.  Each obligation here has
``equation = "discrete"`` and reports its margin.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca
import numpy as np
import sympy as sp

from fjr_symbolic.conditions import (
    NewtonConstants,
    explicit_proxy_fix,
    explicit_proxy_limit,
    guaranteed_speed,
    needed_cap,
    planar_lipschitz,
)
from fjr_symbolic.energy import static_residual
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws.common import ProxyScheme
from fjr_symbolic.verify.cas import exact_zero, to_sympy
from fjr_symbolic.verify.context import Context, Outcome, entry_name, evaluate, timed
from fjr_symbolic.verify.model_checks import NEWTON_CHECK_CAP, _planar_form
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]


# ---------------------------------------------------------------------------------------------- proxy
def _region(expr: sp.Expr, saturated: bool) -> sp.Expr:
    """The image with every clip ``Min(1, Max(-1, a))`` replaced by ``a`` (or by its upper value 1)."""
    def unclip(*args):
        moving = [a for a in args if not a.is_number]
        return sp.Integer(1) if saturated else (moving[0] if len(moving) == 1 else sp.Min(*args))

    def unclip_max(*args):
        moving = [a for a in args if not a.is_number]
        return moving[0] if len(moving) == 1 else sp.Max(*args)
    if saturated:
        return expr.replace(sp.Min, unclip)
    return expr.replace(sp.Min, unclip).replace(sp.Max, unclip_max)


def proxy_rates(ctx: Context, scheme: ProxyScheme) -> tuple[bool, list, list, str]:
    """SymPy: d e_p'_i / d e_p_j of the law's proxy in the unsaturated and the saturated region.

    Returns ``(exact_ok, unsat, sat, note)``: the diagonal rates as SymPy expressions of the
    gains and dt, checked to be exactly the derived ones (explicit (25): ``-1/S``, ``-Kp/Kd``;
    implicit: ``-1/(S + dt)``, ``-Kp/(Kp dt + Kd)``) with zero cross terms.
    """
    m = ctx.numeric
    s = ctx.signals(m)
    zdot = ctx.law(m, s, scheme).z_dot
    zdot = ca.substitute(zdot, s.dtheta, ca.SX.zeros(m.n))  # the S J_qbar theta' term does not involve e_p
    tr = to_sympy(zdot, positive=ctx.positive + ("dt",))
    sym = tr.symbols
    ep = [sym.get(entry_name("ep", i, m.n)) for i in range(m.n)]
    g = {k: [sym.get(entry_name(k, i, m.n), sp.Symbol(entry_name(k, i, m.n), positive=True)) for i in range(m.n)]
         for k in ("Kp", "Kd", "S")}
    dt = sym.get("dt", sp.Symbol("dt", positive=True))
    expect: dict[bool, list[sp.Expr]] = {False: [], True: []}
    for i in range(m.n):
        Kp, Kd, S = g["Kp"][i], g["Kd"][i], g["S"][i]
        if scheme is ProxyScheme.EXPLICIT:
            expect[False].append(-1 / S)
            expect[True].append(-Kp / Kd)
        else:
            expect[False].append(-1 / (S + dt))
            expect[True].append(-Kp / (Kp * dt + Kd))
    ok = True
    for saturated in (False, True):
        for i, e in enumerate(tr.exprs):
            img = _region(e, saturated)
            for j in range(m.n):
                target = expect[saturated][i] if i == j else 0
                d = sp.diff(img, ep[j]) - target if ep[j] is not None else sp.Integer(1)
                if sp.simplify(d) != 0:
                    ok = False
    note = ("SymPy: d e_p'/d e_p = diag(" + ", ".join(map(str, expect[False])) + ") unsaturated, diag("
            + ", ".join(map(str, expect[True])) + ") saturated, no cross terms: " + ("exact" if ok else "NOT exact"))
    return ok, expect[False], expect[True], note


def _multipliers(rates: list, values: dict, dt: float) -> np.ndarray:
    """Per-joint factors ``1 + dt lambda`` of the scalar update ``e <- e + dt e'`` in one region."""
    out = []
    for r in rates:
        syms = {x: values[x.name] for x in r.free_symbols if x.name in values}
        syms.update({x: dt for x in r.free_symbols if x.name == "dt"})
        out.append(1 + dt * float(r.subs(syms)))
    return np.array(out)


def _largest_safe_dt(rates: list, values: dict, hi: float) -> float:
    """Largest dt with every factor of :func:`_multipliers` in (-1, 1): bisection on the exact factors."""
    def ok(h):
        return bool(np.all(np.abs(_multipliers(rates, values, h)) < 1))
    if ok(hi):
        return math.inf
    lo = hi
    while not ok(lo) and lo > 1e-12:
        lo /= 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


@timed("proxy_discretisation", "discrete",
       "the firmware's proxy update e_p <- e_p + dt e_p' is a contraction at dt in the unsaturated and the "
       "saturated region of (25), with the fixed points of (25)")
def proxy_discretisation(ctx: Context, done: Done):
    """Stability and consistency of the discrete proxy at the control period dt.

    Per joint the update is ``e <- e + dt f(e)`` with ``f`` piecewise affine in e (sat), slope
    ``lambda_u`` where sat is the identity and ``lambda_s`` where it is +-1 (SymPy, on the
    law's own e_p').  A continuous piecewise-affine scalar map whose slopes ``1 + dt lambda``
    all lie in (-1, 1) is a contraction, so the update is stable for frozen q_bar, theta',
    q_d; for explicit Euler this is ``dt < 2 min(S_i, Kd_i / Kp_i)`` exactly.  Consistency:
    ``e + dt f(e) = e`` iff ``f(e) = 0`` (same fixed points), and the increment per dt is
    (25) itself (explicit) or tends to (25) as dt -> 0 (implicit, checked exactly).
    """
    scheme = ctx.options.scheme
    dt = ctx.options.dt
    ok_rates, unsat, satr, note = proxy_rates(ctx, scheme)
    notes = [f"scheme {scheme.value}, dt = {dt:g} s", note]
    vals = {entry_name(k, i, v.size): float(v[i]) for k, v in ctx.gain_values().items() for i in range(v.size)}
    fu, fs = _multipliers(unsat, vals, dt), _multipliers(satr, vals, dt)
    worst = float(max(np.abs(fu).max(), np.abs(fs).max()))
    hi = 1e3 * max(ctx.gains.S)
    safe = _largest_safe_dt(unsat + satr, vals, hi)
    notes.append("factors 1 + dt lambda: unsaturated " + ", ".join(f"{x:.4g}" for x in fu) + "; saturated "
                 + ", ".join(f"{x:.4g}" for x in fs) + f"; contraction factor {worst:.4g} (must be < 1)")
    if scheme is ProxyScheme.EXPLICIT:
        exact_dt = float(explicit_proxy_limit(ctx.gains.S, ctx.gains.Kd, ctx.gains.Kp).min())
        notes.append(f"largest safe dt = 2 min(S_i, Kd_i/Kp_i) = {exact_dt:.6g} s (bisection on the factors: "
                     f"{safe:.6g} s)")
        consistent = True
        notes.append("consistency: the increment per dt is (25) itself")
    else:
        notes.append("largest safe dt: " + ("none below " + f"{hi:g} s: unconditionally stable" if math.isinf(safe)
                                             else f"{safe:.6g} s"))
        m = ctx.numeric
        s = ctx.signals(m)
        imp = ctx.law(m, s, ProxyScheme.IMPLICIT).z_dot
        exp = ctx.law(m, s, ProxyScheme.EXPLICIT).z_dot
        consistent, _ = exact_zero(ca.substitute(imp, s.dt, ca.SX(0)) - exp, positive=ctx.positive)
        notes.append("consistency: the implicit increment at dt = 0 is (25): " + ("exact" if consistent else "NO"))
    ok = ok_rates and consistent and worst < 1
    fix = ""
    if not ok:
        fix = (explicit_proxy_fix(ctx.gains.S, ctx.gains.Kd, ctx.gains.Kp, dt) if scheme is ProxyScheme.EXPLICIT
               else f"keep dt below {safe:.3g} s")
    return Outcome("proof", max(0.0, worst - 1), ok, "; ".join(notes),
                   figure=f"contraction factor {worst:.4g} at dt = {dt:g} s (must be < 1)", fix=fix)


# ---------------------------------------------------------------------------------------------- Newton
def jg_lipschitz(ctx: Context) -> tuple[float, bool, str]:
    """A Lipschitz bound L_K of K^{-1} J_g (2-norm): ``||K^{-1}(J_g(q1) - J_g(q2))|| <= L_K ||q1 - q2||``.

    Planar chain, ``U_g = -sum_k c_k cos(s_k)``, ``s_k = q_1 + .. + q_k`` (checked exactly):
    ``J_g = sum_k c_k cos(s_k) a_k a_k^T`` with ``a_k`` the first k unit entries, so its
    directional derivative is ``-sum_k c_k sin(s_k) (a_k . v) a_k a_k^T`` (the model's third
    derivatives) and ``L_K = sum_k |c_k| k sqrt(sum_{i <= k} K_i^-2)`` (``|a_k . v| <= sqrt(k) |v|``,
    ``||K^{-1} a_k a_k^T|| = |K^{-1} a_k| sqrt(k)``): a certificate.  Otherwise the largest
    sampled ``||K^{-1} dJ_g[v]|| / |v|`` (not a certificate).  Returns ``(L_K, certified, note)``.
    """
    m = ctx.numeric
    K = np.array(ca.evalf(m.K)).ravel()
    v = ca.SX.sym("v", m.n)
    dJ = ca.jtimes(m.J_g, m.q, v) / ca.DM(K)
    n_pts = min(ctx.options.samples, 4000)
    rng = ctx.rng(77)
    qs = rng.uniform(-np.pi, np.pi, (m.n, n_pts))
    vs = rng.normal(size=(m.n, n_pts))
    vs /= np.linalg.norm(vs, axis=0)
    mats = evaluate({"d": dJ}, [*(m.q[i] for i in range(m.n)), *(v[i] for i in range(m.n))],
                    np.vstack([qs, vs]))["d"].T.reshape(n_pts, m.n, m.n).transpose(0, 2, 1)
    sampled = float(np.linalg.svd(mats, compute_uv=False)[:, 0].max())
    form_ok, c = _planar_form(ctx.symbolic) if ctx.options.exact else (None, None)
    if form_ok and c is not None:
        L = planar_lipschitz(c, K)
        if sampled > L * (1 + 1e-9):
            return L, False, f"planar bound L_K = {L:.6g} is exceeded by a sample ({sampled:.6g}): not a certificate"
        return L, True, (f"L_K = sum_k |c_k| k |K^-1 a_k| = {L:.6g} 1/rad (planar chain, exact form; largest of "
                         f"{n_pts} sampled ||K^-1 dJ_g[v]||: {sampled:.6g})")
    return sampled, False, f"L_K sampled over {n_pts} (q, v): {sampled:.6g} 1/rad (not a certificate)"


def newton_bounds(ctx: Context) -> dict:
    """The constants of the Newton certificate, in the affine-covariant form.

    ``J_t = K (I + K^{-1} J_g)`` and ``||K^{-1} J_g|| <= zeta_2 / min K < 1`` (A1), so
    ``a = 1 / (1 - zeta_2 / min K)`` bounds ``||(I + K^{-1} J_g)^{-1}||``, hence both
    ``||J_t(x)^{-1} (J_t(y) - J_t(z))|| <= a L_K |y - z|`` (omega = a L_K, c = omega / 2) and
    ``||J_qbar|| = ||(I + K^{-1} J_g)^{-1}|| <= a`` (kappa).
    """
    m = ctx.numeric
    K = np.array(ca.evalf(m.K)).ravel()
    ratio = float(m.jg_bound / K.min())
    L, cert, note = jg_lipschitz(ctx)
    a = 1 / (1 - ratio) if ratio < 1 else math.inf
    certified = cert and m.jg_bound_method in ("vertex", "user")
    return {"c_K": float(K.min() - m.jg_bound), "a": a, "L": L, "c": a * L / 2, "kappa": a,
            "certified": certified, "note": note, "constants": NewtonConstants(a=a, L=L, certified=certified)}


@timed("newton_cap", "discrete",
       "the capped, warm-started Newton (11) reaches newton_tol every tick while |theta'| <= |theta'|_max")
def newton_cap(ctx: Context, done: Done):
    """A Kantorovich-type certificate for the firmware's Newton (11), with a sampled cross-check.

    Bounds (:func:`newton_bounds`): ``zeta_2 / min K < 1`` from A1, a Lipschitz bound of
    K^{-1} J_g from the model's third derivatives (:func:`jg_lipschitz`), ``||J_qbar|| <= a``.
    The samples start from ``q_bar(theta - Delta)`` plus an error of norm ``newton_tol`` in a
    random direction, ``|Delta_i| = |theta'|_max dt``, and must end within ``newton_tol`` of
    ``q_bar(theta)`` after the cap.
    """
    m = ctx.numeric
    n = m.n
    tol, cap, dt, speed = ctx.gains.newton_tol, ctx.newton_max_iter, ctx.options.dt, ctx.options.dtheta_max
    b = newton_bounds(ctx)
    notes = [f"cap {cap}, newton_tol {tol:g} rad, dt {dt:g} s, |theta'|_max {speed:g} rad/s",
             (f"min K - zeta_2 = {b['c_K']:.6g} Nm/rad, a = 1/(1 - zeta_2/min K) = {b['a']:.4g}, {b['note']}, "
              f"c = a L_K/2 = {b['c']:.4g}, ||J_qbar|| <= a")]
    if b["c_K"] <= 0:
        why = "min K <= zeta_2 (A1 fails): no bound on J_t^{-1}"
        return Outcome("proof", math.inf, False, "; ".join([*notes, why]), figure="min K <= zeta_2 (A1 fails)",
                       fix="stiffer springs (A1 (7))")
    v_cap = guaranteed_speed(b["constants"], tol, cap, dt, n)
    need = needed_cap(b["constants"], tol, speed, dt, n)
    notes.append(f"guaranteed |theta'|_max for cap {cap}: {v_cap:.6g} rad/s; cap needed for {speed:g} rad/s: "
                 + (f"{need}" if math.isfinite(need) else "none (the start is outside the convergence ball)"))
    cert_ok = v_cap >= speed
    # sampled cross-check with the Newton the firmware runs
    theta, qbar0 = ca.SX.sym("theta", n), ca.SX.sym("qbar0", n)
    exact = ctx.newton(m, theta, qbar0, ca.SX(1e-13), ca.SX(NEWTON_CHECK_CAP), NEWTON_CHECK_CAP)[0]
    f_exact = named_function("verify_qbar_exact", {"theta": theta, "qbar0": qbar0},
                             {"qbar": exact}).map(ctx.options.samples)
    capped = ctx.newton(m, theta, qbar0, ca.SX(tol), ca.SX(cap), cap)[0]
    f_cap = named_function("verify_qbar_capped", {"theta": theta, "qbar0": qbar0},
                           {"qbar": capped, "residual": ca.norm_2(static_residual(m, capped, theta))})
    f_cap = f_cap.map(ctx.options.samples)
    rng = ctx.rng(78)
    th = rng.uniform(-np.pi, np.pi, (n, ctx.options.samples))
    prev = th - rng.choice([-1.0, 1.0], size=th.shape) * speed * dt
    q_star = np.array(f_exact(th, th))
    q_prev = np.array(f_exact(prev, prev))
    d = rng.normal(size=th.shape)
    start = q_prev + tol * d / np.linalg.norm(d, axis=0)
    q_end, _ = (np.array(x) for x in f_cap(th, start))
    err = np.linalg.norm(q_end - q_star, axis=0)
    worst = float(err.max()) if np.all(np.isfinite(err)) else math.inf
    sample_ok = worst <= tol
    notes.append(f"{th.shape[1]} sampled ticks at |theta'_i| = |theta'|_max: max ||q_bar - q_bar*|| after the "
                 f"cap {worst:.3g} rad (must be <= {tol:g})")
    if not b["certified"]:
        notes.append("bounds sampled: not a certificate")
    ok = bool(cert_ok and sample_ok)
    fix = "" if ok else (f"raise newton_max_iter to {need}" if math.isfinite(need) else
                         "lower newton_tol or dt (the warm start is outside the convergence ball)")
    return Outcome("proof" if b["certified"] else "sampled", max(0.0, speed - v_cap), ok, "; ".join(notes),
                   samples=0 if b["certified"] else th.shape[1],
                   figure=f"guaranteed |theta'|_max {v_cap:.4g} rad/s for cap {cap} (must be >= {speed:g})", fix=fix)


DISCRETE_PROXY_NEWTON = (proxy_discretisation, newton_cap)
"""The discrete-time obligations on the proxy update and Newton (11)."""
