"""Obligations on the plant and on q_bar: (4), (5), P1, P2, (8), P4, (10), (9)-(11), (13)-(14), A2 (15)."""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

from fjr_symbolic.energy import static_residual
from fjr_symbolic.robot import gravity_hessian_bound
from fjr_symbolic.verify.cas import exact_zero
from fjr_symbolic.verify.context import Context, evaluate, timed
from fjr_symbolic.verify.identity import check_identity
from fjr_symbolic.verify.planar_reference import planar_gravity
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]


def _abs_sum(*exprs: ca.SX) -> ca.SX:
    return sum((ca.sum1(ca.sum2(ca.fabs(ca.densify(e)))) for e in exprs), ca.SX(0))


def _reference(ctx: Context, m) -> tuple[ca.SX, ca.SX] | None:
    """The hand-derived planar-chain g and J_g on ``m.q`` (:mod:`~fjr_symbolic.verify.planar_reference`)."""
    return planar_gravity(m, ctx.symbolic)


def _noted(result: tuple[str, float, bool, str], what: str) -> tuple[str, float, bool, str]:
    """The check's outcome with what it was compared against in front of the detail."""
    method, res, ok, detail = result
    return method, res, ok, f"{what}; {detail}"


def _by_construction(result: tuple[str, float, bool, str], what: str) -> tuple[str, float, bool, str, bool]:
    """The check's outcome marked "holds by construction": shown, not counted (see ObligationResult)."""
    method, res, ok, detail = result
    return method, res, ok, f"{what}; {detail}", True


@timed("gravity_gradient", "(4)", "g(q) = dU_g/dq")
def gravity_gradient(ctx: Context, done: Done):
    """(4): the gravity torque is the gradient of the gravitational potential.

    The model's g is compared with g derived by hand from the planar kinematics
    (:func:`~fjr_symbolic.verify.planar_reference.planar_gravity`, no AD) and with the AD
    of U_g; for an arm built from expressions only the latter exists, and it holds by
    construction (g is the AD of the given U_g), which the detail says.
    """
    def build(ctx, m, exact):
        ref = _reference(ctx, m)
        res = m.g - ca.gradient(m.U_g, m.q)
        if ref is not None:
            res = ca.vertcat(res, m.g - ref[0])
        return res, _abs_sum(m.g), None
    out = check_identity(ctx, build, 1)
    if _reference(ctx, ctx.numeric) is None:
        return _by_construction(out, "holds by construction (g is the AD of the given U_g; no independent form)")
    return _noted(out, "against g derived by hand from the link kinematics and the AD of U_g")


@timed("spring_gradient", "(4)", "tau_c(phi) = dU_c/dphi")
def spring_gradient(ctx: Context, done: Done):
    """(4): the spring torque is the gradient of the elastic energy, and the linear spring ``K phi``.

    ``FJRModel`` writes tau_c and U_c from K, so for the library's models this holds by
    construction; it fails for a model whose spring is not the linear ``K phi`` of the robot file.
    """
    def build(ctx, m, exact):
        phi = ca.SX.sym("phi", m.n)
        return (ca.vertcat(m.tau_c(phi) - ca.gradient(m.U_c(phi), phi), m.tau_c(phi) - m.K * phi),
                _abs_sum(m.tau_c(phi)), None)
    return _by_construction(check_identity(ctx, build, 2),
                            "holds by construction for FJRModel's linear spring (tau_c, U_c from K)")


@timed("gravity_hessian", "(5)", "J_g(q) = dg/dq")
def gravity_hessian(ctx: Context, done: Done):
    """(5): J_g is the Hessian of U_g: against J_g derived by hand (planar chain), and dg/dq by AD."""
    def build(ctx, m, exact):
        ref = _reference(ctx, m)
        res = m.J_g - ca.jacobian(m.g, m.q)
        if ref is not None:
            res = ca.vertcat(res, m.J_g - ref[1])
        return res, _abs_sum(m.J_g), None
    out = check_identity(ctx, build, 3)
    if _reference(ctx, ctx.numeric) is None:
        return _by_construction(out, "holds by construction (J_g is the AD of g; no independent form)")
    return _noted(out, "against J_g derived by hand from the link kinematics and the AD of g")


@timed("spring_hessian", "(5)", "J_c = dtau_c/dphi")
def spring_hessian(ctx: Context, done: Done):
    """(5): J_c is the Hessian of U_c (holds by construction for FJRModel's linear spring: J_c = diag(K))."""
    def build(ctx, m, exact):
        phi = ca.SX.sym("phi", m.n)
        return m.J_c - ca.jacobian(m.tau_c(phi), phi), _abs_sum(m.J_c), None
    return _by_construction(check_identity(ctx, build, 4),
                            "holds by construction for FJRModel's linear spring (J_c = diag(K))")


@timed("inertia_symmetric", "P1", "M(q) = M(q)^T")
def inertia_symmetric(ctx: Context, done: Done):
    """P1: the inertia matrix is symmetric."""
    def build(ctx, m, exact):
        return m.M - m.M.T, _abs_sum(m.M), None
    return check_identity(ctx, build, 5)


def _inertia_certificate(m) -> bool | None:
    """Whether M = sum_k m_k J_k^T J_k + L^T diag(I) L exactly (symbolic planar model).

    J_k is the Jacobian of link k's centre of mass, L the lower-triangular matrix of ones
    (absolute angle rates); the first sum is positive semidefinite and the second positive
    definite (I_k > 0, L invertible), so M > 0 for every q: a certificate for P1.
    ``None`` without planar link parameters (a numeric or a URDF-backed model).
    """
    if "link_mass_1" not in m.param_names:
        return None
    mass, _ = _param(m, "link_mass")
    com, _ = _param(m, "link_com")
    length, _ = _param(m, "link_length")
    inertia, _ = _param(m, "link_inertia")
    n = m.n
    s = [sum((m.q[j] for j in range(k + 1)), ca.SX(0)) for k in range(n)]
    x, y = ca.SX(0), ca.SX(0)
    gram = ca.SX.zeros(n, n)
    L = ca.SX.zeros(n, n)
    for k in range(n):
        jac = ca.jacobian(ca.vertcat(x + com[k] * ca.sin(s[k]), y - com[k] * ca.cos(s[k])), m.q)
        gram = gram + mass[k] * ca.mtimes(jac.T, jac)
        for j in range(k + 1):
            L[k, j] = 1
        x, y = x + length[k] * ca.sin(s[k]), y - length[k] * ca.cos(s[k])
    ok, _ = exact_zero(m.M - gram - ca.mtimes([L.T, ca.diag(ca.vertcat(*inertia)), L]))
    return ok


@timed("inertia_positive", "P1", "M(q) is positive definite for all q")
def inertia_positive(ctx: Context, done: Done):
    """P1: a certificate (M is a Gram sum plus L^T diag(I) L, exact) and lambda_min(M) > 0 sampled."""
    m = ctx.numeric
    n_pts = ctx.options.samples
    qs = ctx.rng(6).uniform(-np.pi, np.pi, (m.n, n_pts))
    mats = evaluate({"M": m.M}, [m.q[i] for i in range(m.n)], qs)["M"].T.reshape(n_pts, m.n, m.n)
    mats = 0.5 * (mats + np.transpose(mats, (0, 2, 1)))
    eig = np.linalg.eigvalsh(mats)
    lo = float(eig[:, 0].min())
    ratio = float((eig[:, 0] / eig[:, -1]).min())
    ok = bool(lo > 0 and ratio > 1e-12)
    detail = (f"{n_pts} seeded random q in [-pi, pi]^n: smallest eigenvalue {lo:.4g} kg m^2, "
              f"smallest lambda_min/lambda_max {ratio:.3g}")
    cert = _inertia_certificate(ctx.symbolic) if ctx.options.exact else None
    if cert:
        return "proof", max(0.0, -lo), ok, ("M = sum_k m_k J_k^T J_k + L^T diag(I) L exactly (PSD + PD, "
                                             "I_k > 0): positive definite for all q; " + detail)
    if cert is False:
        return "proof", max(0.0, -lo), False, "M is not the planar chain's Gram sum: no certificate; " + detail
    return "numeric", max(0.0, -lo), ok, "sampled, not a certificate: " + detail


@timed("skew_symmetry", "P2", "xi^T (M'(q, q') - 2 C(q, q')) xi = 0 for all xi")
def skew_symmetry(ctx: Context, done: Done):
    """P2 (3): M' - 2C is skew-symmetric, M' the time derivative of M along q'."""
    def build(ctx, m, exact):
        xi = ca.SX.sym("xi", m.n)
        Md = m.M_dot()
        return ca.dot(xi, ca.mtimes(Md - 2 * m.C, xi)), _abs_sum(Md, m.C) * ca.sumsqr(xi), None
    return check_identity(ctx, build, 7)


@timed("total_hessian", "(8)", "J_t = d^2 U_t / dq^2 = J_g + J_c")
def total_hessian(ctx: Context, done: Done):
    """(8): the q-Hessian of the total potential is J_g + J_c, against the hand-derived J_g + diag(K)."""
    def build(ctx, m, exact):
        hess = ca.hessian(m.U_t(m.q, m.theta), m.q)[0]
        Jt = m.J_t(m.q)
        res = ca.vertcat(Jt - hess, Jt - (m.J_g + m.J_c))
        ref = _reference(ctx, m)
        if ref is not None:
            res = ca.vertcat(res, Jt - (ref[1] + ca.diag(m.K)))
        return res, _abs_sum(Jt), None
    out = check_identity(ctx, build, 8)
    if _reference(ctx, ctx.numeric) is None:
        return _by_construction(out, "holds by construction (J_t = J_g + J_c in FJRModel; no independent form)")
    return _noted(out, "against J_g derived by hand plus diag(K)")


def _param(m, name: str) -> tuple[list, list[float]]:
    idx = [i for i, p in enumerate(m.param_names) if p == name or p.rsplit("_", 1)[0] == name]
    return [m.params[i] for i in idx], [float(m.param_values[i]) for i in idx]


def _planar_form(m) -> tuple[bool | None, np.ndarray | None]:
    """Whether U_g = -sum_k c_k cos(q_1 + .. + q_k) exactly (symbolic planar model), and c."""
    if "link_mass_1" not in m.param_names:
        return None, None
    (grav,), (grav_v,) = _param(m, "gravity")
    mass, mass_v = _param(m, "link_mass")
    com, com_v = _param(m, "link_com")
    length, length_v = _param(m, "link_length")
    n = m.n
    c_sym = [grav * (mass[k] * com[k] + length[k] * sum(mass[k + 1:], ca.SX(0))) for k in range(n)]
    c_num = np.array([grav_v * (mass_v[k] * com_v[k] + length_v[k] * sum(mass_v[k + 1:])) for k in range(n)])
    s = [sum((m.q[j] for j in range(k + 1)), ca.SX(0)) for k in range(n)]
    form = -sum((c_sym[k] * ca.cos(s[k]) for k in range(n)), ca.SX(0))
    ok, _ = exact_zero(m.U_g - form)
    return ok, c_num


@timed("total_hessian_positive", "P4", "J_t(q) = J_g(q) + J_c > 0 for all q (given A1)")
def total_hessian_positive(ctx: Context, done: Done):
    """P4 (8): certificate lambda_min(J_t) >= min K - zeta_2 > 0, zeta_2 >= max_q ||J_g(q)||."""
    m = ctx.numeric
    K = np.array(ca.evalf(m.K)).ravel()
    zeta = float(m.jg_bound)
    margin = float(K.min() - zeta)
    notes = [f"min K_i - zeta_2 = {K.min():.6g} - {zeta:.6g} = {margin:.6g} Nm/rad"]
    certified = m.jg_bound_method in ("vertex", "user", "trig")
    if m.jg_bound_method == "vertex" and ctx.options.exact:
        form_ok, c = _planar_form(ctx.symbolic)
        if form_ok and c is not None:
            vertex = gravity_hessian_bound(c)
            if zeta < vertex * (1 - 1e-12):
                certified = False
                notes.append(f"model.jg_bound {zeta:.6g} is below the vertex bound {vertex:.6g}")
            else:
                notes.append("U_g has the planar-chain form (exact), so zeta_2 = vertex bound "
                             f"{vertex:.6g} is max_q ||J_g||")
        elif form_ok is None:
            notes.append("zeta_2 from the robot's vertex certificate (numeric model: planar form not re-checked)")
        else:
            certified = False
            notes.append("U_g is not of the planar-chain form: the vertex bound does not apply")
    elif m.jg_bound_method == "vertex":
        notes.append("zeta_2 from the robot's vertex certificate (planar form not re-checked: exact=False)")
    elif m.jg_bound_method == "user":
        notes.append("zeta_2 is a user-given bound")
    elif m.jg_bound_method == "trig":
        notes.append(f"zeta_2 is the rigorous trigonometric-polynomial bound of the URDF chain "
                     f"(fjr_symbolic.model.urdf; sampled lower bound {m.jg_sampled:.6g})")
    else:
        notes.append(f"zeta_2 was {m.jg_bound_method} (not a certificate)")
    # samples: ||J_g|| <= zeta_2 and lambda_min(J_t) > 0
    n_pts = ctx.options.samples
    qs = ctx.rng(9).uniform(-np.pi, np.pi, (m.n, n_pts))
    mats = evaluate({"Jg": m.J_g}, [m.q[i] for i in range(m.n)], qs)["Jg"].T.reshape(n_pts, m.n, m.n)
    sym = 0.5 * (mats + np.transpose(mats, (0, 2, 1)))
    worst_norm = float(np.abs(np.linalg.eigvalsh(sym)).max())
    jt_min = float(np.linalg.eigvalsh(sym + np.diag(K)[None]).min())
    notes.append(f"{n_pts} samples: max ||J_g|| {worst_norm:.6g}, min lambda(J_t) {jt_min:.6g}")
    if m.jg_bound_method == "sampled":  # not a certificate: take the larger sampled value
        zeta = max(zeta, worst_norm)
        margin = float(K.min() - zeta)
        bound_ok = True
    else:  # a certificate that a sample exceeds is wrong
        bound_ok = worst_norm <= zeta * (1 + 1e-9) + 1e-12
        if not bound_ok:
            notes.append("a sample exceeds zeta_2: the bound is not a certificate for this J_g")
    sample_ok = bound_ok and jt_min > 0
    ok = margin > 0 and sample_ok and (certified or m.jg_bound_method == "sampled")
    method = "proof" if certified else "numeric"
    if m.jg_bound_method == "sampled":
        notes.append("sampled")
    return method, max(0.0, -margin), ok, "; ".join(notes)


@timed("static_gradient", "(10)", "dU_t/dq (q, theta) = g(q) - tau_c(theta - q), the residual of (9)")
def static_gradient(ctx: Context, done: Done):
    """(10): q_bar solving (9) is a stationary point of U_t(., theta); the residual of (9) is also
    compared with the hand-derived ``g(q) - K (theta - q)``."""
    def build(ctx, m, exact):
        grad = ca.gradient(m.U_t(m.q, m.theta), m.q)
        res = grad - static_residual(m, m.q, m.theta)
        ref = _reference(ctx, m)
        if ref is not None:
            res = ca.vertcat(res, static_residual(m, m.q, m.theta) - (ref[0] - m.K * (m.theta - m.q)))
        return res, _abs_sum(grad), None
    out = check_identity(ctx, build, 10)
    if _reference(ctx, ctx.numeric) is None:
        return _by_construction(out, "holds by construction (g is the AD of U_g; no independent form)")
    return _noted(out, "against g derived by hand minus K (theta - q)")


NEWTON_CHECK_CAP = 30
"""Unrolled Newton iterations for the cold-start check of (9)-(11)."""


@timed("newton_fixed_point", "(9)-(11)", "g(q_bar) = tau_c(theta - q_bar) at the q_bar returned by Newton (11)")
def newton_fixed_point(ctx: Context, done: Done):
    """(9)-(11): the Newton iterate solves (9) to the paper's precision.

    Cold start ``q_bar0 = theta`` (up to :data:`NEWTON_CHECK_CAP` iterations) and the
    controller's warm start (``q_bar0`` within 0.1 rad of the root, the gains'
    ``newton_max_iter``); both with the gains' ``newton_tol`` e.  Passes if every run
    reports convergence and the remaining error ``||J_t(q_bar)^{-1} r(q_bar)||`` is below e.
    """
    m = ctx.numeric
    n = m.n
    theta, qbar0 = ca.SX.sym("theta", n), ca.SX.sym("qbar0", n)
    tol, max_iter = ca.SX.sym("tol"), ca.SX.sym("max_iter")
    qbar, conv, iters = ctx.newton(m, theta, qbar0, tol, max_iter, NEWTON_CHECK_CAP)
    r = static_residual(m, qbar, theta)
    err = ca.norm_2(ca.solve(m.J_t(qbar), r))
    fn = ca.Function("newton_check", [theta, qbar0, tol, max_iter], [qbar, conv, iters, ca.norm_inf(r), err])
    n_pts = ctx.options.samples
    th = ctx.rng(11).uniform(-np.pi, np.pi, (n, n_pts))
    e = ctx.gains.newton_tol
    fm = fn.map(n_pts)
    q1, c1, i1, r1, e1 = (np.array(v) for v in fm(th, th, e, NEWTON_CHECK_CAP))
    # warm start near the root, as the controller runs it
    start = q1 + ctx.rng(12).uniform(-0.1, 0.1, (n, n_pts))
    _, c2, i2, r2, e2 = (np.array(v) for v in fm(th, start, e, ctx.gains.newton_max_iter))
    finite = np.all(np.isfinite(r1)) and np.all(np.isfinite(r2))
    worst_err = float(max(e1.max(), e2.max())) if finite else float("inf")
    worst_r = float(max(r1.max(), r2.max())) if finite else float("inf")
    ok = bool(finite and c1.min() == 1 and c2.min() == 1 and worst_err <= e)
    detail = (f"{n_pts} theta in [-pi, pi]^n, cold start (<= {NEWTON_CHECK_CAP} it., max {int(i1.max())} used) and "
              f"warm start within 0.1 rad (<= {ctx.gains.newton_max_iter} it., max {int(i2.max())} used), "
              f"e = {e:g} rad: non-converged {int((c1 < 1).sum() + (c2 < 1).sum())}, "
              f"max ||J_t^-1 r|| = {worst_err:.3g} rad (must be <= e); max residual is ||r||_inf [Nm]")
    return "numeric", worst_r, ok, detail


@timed("implicit_derivative", "(13)-(14)", "J_qbar = J_t^{-1} J_c equals dq_bar/dtheta (implicit function of (9))")
def implicit_derivative(ctx: Context, done: Done):
    """(13)-(14): ``dr/dq_bar J_qbar + dr/dtheta = 0`` by AD of the residual r of (9), on (9).

    The points satisfy (9) exactly: ``q_bar`` random, ``theta = q_bar + K^{-1} g(q_bar)``.
    The ingredients ``dr/dq_bar = J_t``, ``dr/dtheta = -J_c`` are also checked exactly.
    """
    notes = []
    exact_ok = None
    if ctx.options.exact:
        s = ctx.symbolic
        qb = ca.SX.sym("qbar", s.n)
        r = static_residual(s, qb, s.theta)
        exact_ok, _ = exact_zero(ca.vertcat(ca.jacobian(r, qb) - s.J_t(qb), ca.jacobian(r, s.theta) + s.J_c))
        notes.append("dr/dq_bar = J_t and dr/dtheta = -J_c: " + ("exact" if exact_ok else "NOT exact"))
    m = ctx.numeric
    qb = ca.SX.sym("qbar", m.n)
    th = qb + m.at(m.g, q=qb) / m.K
    r = ca.substitute(static_residual(m, qb, m.theta), m.theta, th)
    A = ca.substitute(ca.jacobian(static_residual(m, qb, m.theta), qb), m.theta, th)
    B = ca.substitute(ca.jacobian(static_residual(m, qb, m.theta), m.theta), m.theta, th)
    Jq = ctx.j_qbar(m, qb)
    res = ca.mtimes(A, Jq) + B
    scale = ca.sum1(ca.sum2(ca.fabs(A))) * ca.sum1(ca.sum2(ca.fabs(Jq))) + ca.sum1(ca.sum2(ca.fabs(B)))
    n_pts = ctx.options.samples
    pts = ctx.rng(13).uniform(-np.pi, np.pi, (m.n, n_pts))
    out = evaluate({"res": res, "scale": scale, "r": r}, [qb[i] for i in range(m.n)], pts)
    worst = float(np.abs(out["res"]).max())
    rel = float((np.abs(out["res"]) / (1 + out["scale"])).max())
    on9 = float(np.abs(out["r"]).max())
    ok = bool(np.isfinite(worst) and rel <= 1e-9 and exact_ok is not False)
    notes.append(f"{n_pts} points on (9) (|r| <= {on9:.2g} Nm): max |dr/dq_bar J_qbar + dr/dtheta| = {worst:.3g}, "
                 f"relative {rel:.2g} (tolerance 1e-9)")
    return "numeric", worst, ok, "; ".join(notes)


def _friction_certificate(m) -> bool | None:
    """Whether tau_fl, tau_fm are exactly ``b v + F level(v) tanh(v / w)`` with the parameters b, F >= 0 and
    ``level = 1`` (Coulomb) or ``1 + (r_s - 1) exp(-(v / v_s)^2) >= 1`` (Stribeck, ``r_s >= 1``)."""
    if not m.param_names:
        return None
    spec = m.friction
    stribeck = spec.model.value == "stribeck"

    def level(x: ca.SX) -> ca.SX:
        return 1 + (spec.breakaway_ratio - 1) * ca.exp(-(x / spec.stribeck_velocity) ** 2) if stribeck else ca.SX(1)

    terms = []
    for v, tau, side in ((m.dq, m.tau_fl, "link"), (m.dtheta, m.tau_fm, "motor")):
        b, _ = _param(m, f"{side}_viscous")
        F, _ = _param(m, f"{side}_coulomb")
        form = ca.vertcat(*(b[i] * v[i] + F[i] * level(v[i]) * ca.tanh(v[i] / spec.coulomb_width)
                            for i in range(m.n)))
        terms.append(tau - form)
    ok, _ = exact_zero(ca.vertcat(*terms))
    return ok


@timed("friction_dissipative", "A2 (15)", "q'^T tau_fl(q') >= 0 and theta'^T tau_fm(theta') >= 0")
def friction_dissipative(ctx: Context, done: Done):
    """A2 (15): both friction torques are dissipative.

    Proof for the workbench's friction models: tau = b v + F level(v) tanh(v / w) elementwise
    (exact; level = 1 for Coulomb, 1 + (r_s - 1) exp(-(v / v_s)^2) >= 1 for Stribeck), and
    v b v >= 0, v F level tanh(v / w) >= 0 for b, F >= 0 (tanh is odd and increasing); also
    sampled, velocities 0 included.
    """
    m = ctx.numeric
    n = m.n
    n_pts = ctx.options.samples
    rng = ctx.rng(15)
    pts = rng.uniform(-3, 3, (2 * n, n_pts))
    small = rng.uniform(-1e-4, 1e-4, (2 * n, 200))
    pts = np.hstack([pts, small, np.zeros((2 * n, 1))])
    syms = [m.dq[i] for i in range(n)] + [m.dtheta[i] for i in range(n)]
    out = evaluate({"pl": ca.dot(m.dq, m.tau_fl), "pm": ca.dot(m.dtheta, m.tau_fm)}, syms, pts)
    lo = float(min(out["pl"].min(), out["pm"].min()))
    strict = bool(np.all(out["pl"][0, :-1] > 0) and np.all(out["pm"][0, :-1] > 0))
    ok = lo >= -1e-12
    detail = (f"{pts.shape[1]} velocity points (200 within 1e-4 rad/s of 0, and 0): min power {lo:.3g} W; "
              f"strictly positive away from 0: {strict}")
    params = ctx.numeric.param_values if ctx.numeric.param_names else None
    cert = _friction_certificate(ctx.symbolic) if ctx.options.exact else None
    if cert and (params is None or np.all(params >= 0)):
        return "proof", max(0.0, -lo), ok, (f"tau = b v + F level(v) tanh(v/w) ({m.friction.model.value}) with "
                                            "b, F >= 0, level >= 1 exactly; " + detail)
    return "numeric", max(0.0, -lo), ok, ("friction is not of the form b v + F tanh(v/w): sampled; " if cert is False
                                          else "sampled; ") + detail


MODEL_CHECKS = (gravity_gradient, spring_gradient, gravity_hessian, spring_hessian, inertia_symmetric,
                inertia_positive, skew_symmetry, total_hessian, total_hessian_positive, static_gradient,
                newton_fixed_point, implicit_derivative, friction_dissipative)
"""The plant and q_bar obligations, in order."""
