"""The stability conditions the practitioners' laws' sources prove, checked on the law's own expression.

Each condition is read off the law under verification (``ctx.law``: the built-in law, or the
broken variant a negative test injects), never off the gains file: the law's torque is
differentiated at seeded states and its structure -- a PD on the motor around a gravity term --
must hold at every sample, with the effective gains it reveals; then the source's inequality is
checked with those gains and the model's zeta_2 (6).

===================  =========================  ====================================================
obligation           law, source                condition
===================  =========================  ====================================================
``tomei_condition``  pd_cgc, Tomei 1991         tau = Kp (theta_d - theta) - Kd theta' + g(q_d) with
                                                lambda_min([[K, -K], [-K, K + Kp]]) > zeta_2, Kd > 0
``deluca_condition`` pd_ogc, De Luca 2005       tau - g(theta - K^-1 g(q_d)) = Kp (theta_d - theta)
                                                - Kd theta', Kp > 0, Kd > 0, lambda_min(K) > zeta_2
``ott_condition``    pd_qbar, Ott 2004          tau - g(q_bar) = Kp (theta_d - theta) - Kd theta',
                                                Kp > 0, Kd > 0 with A1 (lambda_min(K) > zeta_2)
``shaping_condition`` torque_fb, Albu-Schaffer  B > 0, (I - B J^-1) D >= 0 for the B, D the law's joint
                     2007                       torque feedback reveals, and ``ott_condition`` for its u
===================  =========================  ====================================================

The method is "sampled": the structure is sampled (its count is in the detail); the inequality
itself is evaluated exactly on the revealed gains, with zeta_2 certified or not as the model says.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import casadi as ca
import numpy as np

from fjr_symbolic.energy import theta_d
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import LawSignals, gain_symbols
from fjr_symbolic.model import FJRModel
from fjr_symbolic.verify.context import Outcome, timed
from fjr_symbolic.verify.general import LawContext
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]
STRUCTURE_SAMPLES = 2000
"""Seeded states at which a law's structure is checked [-]."""
STRUCTURE_TOL = 1e-9
"""Relative tolerance of the structure (a constant Jacobian, a vanishing dependence) [-]."""

Residual = Callable[[FJRModel, LawSignals, ca.SX], ca.SX]
"""``(model, signals, tau) -> r``: what must be a motor PD ``Kp (theta_d - theta) - Kd theta'``."""


def _signals(ctx: LawContext) -> tuple[LawSignals, list[ca.SX]]:
    n = ctx.n
    s = LawSignals(q=ca.SX.sym("q", n), theta=ca.SX.sym("theta", n), dq=ca.SX.sym("dq", n),
                   dtheta=ca.SX.sym("dtheta", n), z=ca.SX.sym("z", n), qbar=ca.SX.sym("qbar", n),
                   qd=ca.SX.sym("qd", n), dt=ca.SX.sym("dt"), gains=gain_symbols(ctx.law_spec, n))
    return s, [s.q, s.theta, s.dq, s.dtheta, s.z, s.qbar, s.qd]


def _bound(ctx: LawContext, s: LawSignals, expr: ca.SX) -> ca.SX:
    """``expr`` with the gain symbols replaced by the law's gains and dt by the options' period."""
    vals = ctx.law_gains.arrays() if ctx.law_gains is not None else {}
    old = [s.gains[k] for k in s.gains] + [s.dt]
    new = [ca.SX(np.asarray(vals[k], float).reshape(s.gains[k].shape)) for k in s.gains] + [ca.SX(ctx.options.dt)]
    return ca.substitute([expr], old, new)[0]


def _states(ctx: LawContext, salt: int) -> np.ndarray:
    n, N = ctx.n, min(ctx.options.samples, STRUCTURE_SAMPLES)
    rng = ctx.rng(salt)
    return np.vstack([rng.uniform(-np.pi, np.pi, (2 * n, N)), rng.uniform(-3, 3, (2 * n, N)),
                      rng.uniform(-0.2, 0.2, (n, N)), rng.uniform(-np.pi, np.pi, (n, N)), rng.uniform(-1, 1, (n, N))])


def pd_structure(ctx: LawContext, residual: Residual, salt: int) -> tuple[np.ndarray, np.ndarray, float, str]:
    """The effective Kp, Kd of a residual that must be ``Kp (theta_d - theta) - Kd theta'`` (sampled).

    At :data:`STRUCTURE_SAMPLES` seeded states (q, theta, q_bar in [-pi, pi], velocities in [-3, 3],
    z in [-0.2, 0.2], q_d in [-1, 1]): the Jacobians of r in theta and theta' must be the same
    matrices at every sample (``-Kp``, ``-Kd``), r must not depend on q, q', z, q_bar, and must vanish
    at theta = theta_d(q_d), theta' = 0.  Returns ``(Kp, Kd, worst relative deviation, note)``.
    """
    m, n = ctx.numeric, ctx.n
    s, syms = _signals(ctx)
    tau = ca.SX(ctx.law(m, s, ctx.options.scheme).tau)
    r = _bound(ctx, s, residual(m, s, tau))
    at_rest = ca.substitute([r], [s.theta, s.dtheta], [theta_d(m, s.qd), ca.SX.zeros(n)])[0]
    parts = {"Kp": -ca.jacobian(r, s.theta), "Kd": -ca.jacobian(r, s.dtheta),
             "other": ca.jacobian(r, ca.vertcat(s.q, s.dq, s.z, s.qbar)), "rest": at_rest}
    f = ca.Function("verify_pd_structure", [ca.vertcat(*syms)], [ca.vec(v) for v in parts.values()])
    X = _states(ctx, salt)
    out = dict(zip(parts, (np.array(v) for v in f.map(X.shape[1])(X))))
    Kp, Kd = out["Kp"][:, 0].reshape(n, n, order="F"), out["Kd"][:, 0].reshape(n, n, order="F")
    scale = 1.0 + max(np.abs(Kp).max(), np.abs(Kd).max())
    dev = max(np.abs(out["Kp"] - out["Kp"][:, :1]).max(), np.abs(out["Kd"] - out["Kd"][:, :1]).max(),
              np.abs(out["other"]).max(), np.abs(out["rest"]).max()) / scale
    dev = float(dev) if np.isfinite(dev) else np.inf
    note = (f"{X.shape[1]} sampled states: the law is {'' if dev <= STRUCTURE_TOL else 'NOT '}a motor PD "
            f"around its gravity term (largest deviation {dev:.3g} relative, must be <= {STRUCTURE_TOL:g}); "
            f"revealed Kp = diag({', '.join(f'{x:.6g}' for x in np.diag(Kp))}), Kd = "
            f"diag({', '.join(f'{x:.6g}' for x in np.diag(Kd))})")
    return Kp, Kd, dev, note


def _pos_def(A: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part (> 0: positive definite)."""
    return float(np.linalg.eigvalsh(0.5 * (A + A.T)).min()) if np.all(np.isfinite(A)) else -np.inf


def _zeta(ctx: LawContext) -> tuple[np.ndarray, float, bool]:
    m = ctx.numeric
    K = np.array(ca.evalf(m.K)).ravel()
    return K, float(m.jg_bound), m.jg_bound_method in ("vertex", "user", "trig")


def _verdict(dev: float, margins: dict[str, float], notes: list[str],
             nonstrict: tuple[str, ...] = ()) -> Outcome:
    """Passed iff the structure holds and every margin is > 0 (>= 0 for those named in ``nonstrict``)."""
    ok = dev <= STRUCTURE_TOL and all(v >= 0 if k in nonstrict else v > 0 for k, v in margins.items())
    notes.append("; ".join(f"{k}: margin {v:.6g} (must be {'>=' if k in nonstrict else '>'} 0)"
                           for k, v in margins.items()))
    worst = max([dev] + [max(0.0, -v) for v in margins.values()])
    return Outcome("sampled", worst, ok, "; ".join(notes), samples=STRUCTURE_SAMPLES)


def _gravity_at(m: FJRModel, q: ca.SX) -> ca.SX:
    return m.at(m.g, q=q)


@timed("tomei_condition", "Tomei 1991", "tau = Kp (theta_d - theta) - Kd theta' + g(q_d) with lambda_min([[K, -K], "
                                        "[-K, K + Kp]]) > zeta_2 and Kd > 0: (q_d, theta_d) is globally asymptotically "
                                        "stable")
def tomei_condition(ctx: LawContext, done: Done):
    """Tomei's condition, as restated by De Luca et al. 2005, on the law's revealed Kp, Kd (module docstring)."""
    Kp, Kd, dev, note = pd_structure(ctx, lambda m, s, tau: tau - _gravity_at(m, s.qd), 61)
    K, zeta, cert = _zeta(ctx)
    Ks = np.diag(K)
    lam = _pos_def(np.block([[Ks, -Ks], [-Ks, Ks + 0.5 * (Kp + Kp.T)]])) if np.all(np.isfinite(Kp)) else -np.inf
    notes = [note, f"lambda_min([[K, -K], [-K, K + Kp]]) = {lam:.6g} vs zeta_2 = {zeta:.6g} Nm/rad"
             + ("" if cert else " (zeta_2 not certified)")]
    return _verdict(dev, {"lambda_min - zeta_2": lam - zeta, "lambda_min(Kd)": _pos_def(Kd)}, notes)


def _deluca_residual(m: FJRModel, s: LawSignals, tau: ca.SX) -> ca.SX:
    return tau - _gravity_at(m, s.theta - _gravity_at(m, s.qd) / m.K)


@timed("deluca_condition", "De Luca 2005", "tau = Kp (theta_d - theta) - Kd theta' + g(theta - K^-1 g(q_d)) with "
                                           "Kp > 0, Kd > 0 and lambda_min(K) > zeta_2: (q_d, theta_d) is globally "
                                           "asymptotically stable")
def deluca_condition(ctx: LawContext, done: Done):
    """De Luca, Siciliano and Zollo's Theorem 1 on the law's revealed Kp, Kd (module docstring)."""
    Kp, Kd, dev, note = pd_structure(ctx, _deluca_residual, 62)
    K, zeta, cert = _zeta(ctx)
    notes = [note, f"min K = {K.min():.6g} vs zeta_2 = {zeta:.6g} Nm/rad" + ("" if cert else " (not certified)")]
    return _verdict(dev, {"lambda_min(K) - zeta_2": float(K.min() - zeta), "lambda_min(Kp)": _pos_def(Kp),
                          "lambda_min(Kd)": _pos_def(Kd)}, notes)


def _ott_residual(m: FJRModel, s: LawSignals, tau: ca.SX) -> ca.SX:
    return tau - _gravity_at(m, s.qbar)


@timed("ott_condition", "Ott 2004", "tau = Kp (theta_d - theta) - Kd theta' + g(q_bar(theta)) with Kp > 0, Kd > 0 "
                                    "and A1 (lambda_min(K) > zeta_2): (q_d, theta_d) is globally asymptotically stable")
def ott_condition(ctx: LawContext, done: Done):
    """Ott et al.'s condition on the law's revealed Kp, Kd (module docstring)."""
    Kp, Kd, dev, note = pd_structure(ctx, _ott_residual, 63)
    K, zeta, cert = _zeta(ctx)
    notes = [note, f"A1: min K = {K.min():.6g} vs zeta_2 = {zeta:.6g} Nm/rad" + ("" if cert else " (not certified)")]
    return _verdict(dev, {"A1 min K - zeta_2": float(K.min() - zeta), "lambda_min(Kp)": _pos_def(Kp),
                          "lambda_min(Kd)": _pos_def(Kd)}, notes)


def shaping_gains(ctx: LawContext) -> tuple[np.ndarray, np.ndarray, float]:
    """The B and D the law's joint-torque feedback reveals: ``d tau / d q = -(I - J B^-1) K`` and
    ``d tau / d q' = -(I - J B^-1) D`` (both must be constant diagonal; sampled), and their deviation."""
    m, n = ctx.numeric, ctx.n
    s, syms = _signals(ctx)
    tau = _bound(ctx, s, ca.SX(ctx.law(m, s, ctx.options.scheme).tau))
    f = ca.Function("verify_shaping", [ca.vertcat(*syms)],
                    [ca.vec(ca.jacobian(tau, s.q)), ca.vec(ca.jacobian(tau, s.dq))])
    X = _states(ctx, 64)
    Jq, Jdq = (np.array(v) for v in f.map(X.shape[1])(X))
    dq_, ddq_ = Jq[:, 0].reshape(n, n, order="F"), Jdq[:, 0].reshape(n, n, order="F")
    off = max(np.abs(dq_ - np.diag(np.diag(dq_))).max(), np.abs(ddq_ - np.diag(np.diag(ddq_))).max())
    dev = max(np.abs(Jq - Jq[:, :1]).max(), np.abs(Jdq - Jdq[:, :1]).max(), off) / (1 + np.abs(Jq).max())
    K, J = np.array(ca.evalf(m.K)).ravel(), np.array(ca.evalf(m.J)).ravel()
    with np.errstate(divide="ignore", invalid="ignore"):
        B = J / (1 + np.diag(dq_) / K)
        shaped = 1 - J / B
        D = np.where(np.abs(shaped) > 1e-12, -np.diag(ddq_) / shaped, 0.0)
    return B, D, float(dev) if np.isfinite(dev) else np.inf


@timed("shaping_condition", "Albu-Schaffer 2007", "the joint-torque feedback shapes the motor inertia to B > 0 with "
                                                  "a dissipative torque damping, (I - B J^-1) D >= 0, around a u that "
                                                  "meets ott_condition")
def shaping_condition(ctx: LawContext, done: Done):
    """Albu-Schaffer, Ott and Hirzinger's inertia shaping on the B, D and u the law reveals (module docstring)."""
    m = ctx.numeric
    B, D, dev_bd = shaping_gains(ctx)
    J = np.array(ca.evalf(m.J)).ravel()

    def inner_u(model: FJRModel, s: LawSignals, tau: ca.SX) -> ca.SX:
        tau_j, dtau_j = model.K * (s.theta - s.q), model.K * (s.dtheta - s.dq)
        Bs, Ds = ca.DM(B), ca.DM(D)
        return (Bs / model.J) * (tau - (1 - model.J / Bs) * (tau_j + Ds * dtau_j / model.K)) - _gravity_at(model,
                                                                                                          s.qbar)

    Kp, Kd, dev_u, note = pd_structure(ctx, inner_u, 65)
    K, zeta, _ = _zeta(ctx)
    notes = [f"revealed B = ({', '.join(f'{x:.6g}' for x in B)}) kg m^2, D = ({', '.join(f'{x:.6g}' for x in D)}) "
             f"Nm s/rad (sampled, deviation {dev_bd:.3g})", "inner u: " + note]
    dissipation = float(np.min((1 - B / J) * D)) if np.all(np.isfinite(B)) else -np.inf
    margins = {"min B": float(np.min(B)) if np.all(np.isfinite(B)) else -np.inf, "(I - B J^-1) D": dissipation,
               "A1 min K - zeta_2": float(K.min() - zeta), "lambda_min(Kp)": _pos_def(Kp),
               "lambda_min(Kd)": _pos_def(Kd)}
    return _verdict(max(dev_bd, dev_u), margins, notes, nonstrict=("(I - B J^-1) D",))


CONDITIONS: Mapping[str, tuple] = MappingProxyType({
    LawName.PD_CGC.value: (tomei_condition,), LawName.PD_OGC.value: (deluca_condition,),
    LawName.PD_QBAR.value: (ott_condition,), LawName.TORQUE_FB.value: (shaping_condition,)})
"""The stability conditions ``fjr verify --law L`` checks, per law (the laws whose source proves one)."""
