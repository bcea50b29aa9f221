"""``fjr verify``'s gain-dependent discrete obligations as constraints of the search.

Before a candidate is simulated it is held against the statements of the obligations that
depend on the gains (:mod:`fjr_symbolic.conditions`, the same closed forms ``fjr verify``
proves), in the configuration ``fjr verify`` uses by default on the nominal robot:

* ``proxy_discretisation``: the explicit proxy bound ``dt < 2 min(S_i, Kd_i / Kp_i)`` at the
  study's dt (no bound for the implicit scheme);
* ``newton_cap``: the Newton certificate covers |theta'| <= 10 rad/s at the candidate's
  ``newton_tol`` and ``newton_max_iter`` (a closed form for a planar chain; not checked here
  for a URDF arm);
* ``sampled_data_stable``: the sampled loop (exact zero-order hold at the study's dt) is Schur
  stable on every tuning plant at the study's set points, and on the nominal robot at those and
  at the paper's default set point with the robot's sensors (what ``fjr verify`` checks);
* ``law_condition``: the stability condition the law's source proves, where it depends on the
  gains (``fjr verify --law L``'s rows of :mod:`fjr_symbolic.verify.practitioners`):
  ``pd_cgc``, Tomei's lambda_min([[K, -K], [-K, K + Kp]]) > zeta_2; ``torque_fb``, the dissipative
  torque damping (1 - B_i / J_i) D_i >= 0, i.e. B_i <= J_i wherever D_i > 0.  zeta_2 is the
  planar chain's closed-form bound (6) on ||dg/dq|| (not checked here for a URDF arm).  The other
  laws' conditions hold for any gains of a search box (Kp, Kd > 0; A1 is the robot's).

A candidate that breaks one is never simulated: its value is :data:`INFEASIBLE` plus the sum
of its violations (each normalised to about 1 per unit of relative excess), so every feasible
candidate beats every infeasible one and, among the infeasible, the search moves toward
feasibility (Deb's feasibility rule written as the value).  When no evaluated candidate is
feasible, :func:`binding_report` says which obligation binds and where in the search box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fjr_symbolic.conditions import NewtonConstants, explicit_proxy_limit, guaranteed_speed, planar_newton_constants
from fjr_symbolic.defaults import DTHETA_MAX, default_setpoint
from fjr_symbolic.gains import PBCGains, PBCLSEGains, PDCGCGains, TorqueFBGains
from fjr_symbolic.laws import ProxyScheme
from fjr_symbolic.linear import linearise, robot_loop, spectral_radius
from fjr_symbolic.model import parameter_vector
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.tune.space import gains_from_vector, search_bounds, set_points
from fjr_symbolic.tune.study import Study

CONSTRAINTS = ("proxy_discretisation", "newton_cap", "sampled_data_stable", "law_condition")
"""The obligations of ``fjr verify`` that are constraints of the search, by their names."""
INFEASIBLE = 1e12
"""Base value of a candidate that breaks a constraint (above any objective a feasible one can have) [-]."""


def is_feasible(values: np.ndarray) -> np.ndarray:
    """Which search values (the optimiser's ``F``) belong to candidates that met every constraint."""
    return np.asarray(values, dtype=float) < INFEASIBLE


@dataclass(frozen=True)
class ConstraintSetup:
    """What the constraints need of the robot and study, computed once."""

    set_points: np.ndarray
    """The nominal robot's set points: the study's and the default one, (Q, n) [rad]."""
    velocity_filter: float | None
    """The robot's velocity filter T_f [s] (``None`` without ``[sensors]``): what ``fjr verify`` reads."""
    newton: NewtonConstants | None
    """The Newton certificate's constants (``None``: no closed form for this arm)."""


def setup(robot, study: Study) -> ConstraintSetup:
    """The configuration ``fjr verify`` uses by default for ``robot``, for the study's constraints."""
    qd = set_points(study)
    default = np.array(default_setpoint(robot.n))
    if not any(np.allclose(default, q) for q in qd):
        qd = np.vstack([qd, default])
    vf = None if robot.sensors is None else float(robot.sensors.velocity_filter)
    newton = None
    if isinstance(robot, RobotDescription):
        k = planar_newton_constants(robot.gravity_coefficients(), robot.vector("stiffness"),
                                    robot.gravity_hessian_bound())
        newton = k if k.certified else None
    return ConstraintSetup(qd, vf, newton)


def tomei_margin(K: np.ndarray, Kp: np.ndarray, zeta2: float) -> float:
    """lambda_min([[K, -K], [-K, K + Kp]]) - zeta_2 for diagonal K, Kp (Tomei 1991, as restated by De Luca,
    Siciliano, Zollo 2005): ``pd_cgc``'s equilibrium is globally asymptotically stable when it is > 0 (Kd > 0).

    Per joint the 2 x 2 block [[k, -k], [-k, k + kp]] has the eigenvalues
    k + kp/2 -+ sqrt(k^2 + kp^2/4); the smallest over the joints counts.
    """
    k, kp = np.asarray(K, dtype=float), np.asarray(Kp, dtype=float)
    return float(np.min(k + kp / 2 - np.sqrt(k ** 2 + kp ** 2 / 4)) - zeta2)


def _law_conditions(robot, gains: list) -> np.ndarray:
    """``law_condition``'s violation per candidate: relative shortfall of Tomei's margin (pd_cgc) or the
    relative excess of B over J where D > 0 (torque_fb); 0 for every other law, and on a URDF arm."""
    out = np.zeros(len(gains))
    if not isinstance(robot, RobotDescription):
        return out
    K, J = robot.vector("stiffness"), robot.vector("motor_inertia")
    zeta2 = float(robot.gravity_hessian_bound())
    for i, g in enumerate(gains):
        if isinstance(g, PDCGCGains):
            margin = tomei_margin(K, np.asarray(g.Kp), zeta2)
            out[i] = 0.0 if margin > 0 else -margin / max(zeta2, 1e-12) + 1e-9
        elif isinstance(g, TorqueFBGains):
            B, D = np.asarray(g.B, dtype=float), np.asarray(g.D, dtype=float)
            excess = float(np.max(np.where(D > 0, B / J - 1, 0.0)))
            out[i] = 0.0 if excess <= 0 else excess + 1e-9
    return out


def violations(problem, X: np.ndarray, G: np.ndarray, rates: np.ndarray) -> dict[str, np.ndarray]:
    """Per constraint the violation of each candidate (0 where it holds), shape (C,).

    ``rates`` are the tuning plants' slowest decay rates (:meth:`TuneProblem.decay_rates`), (C, R).
    """
    study, robot = problem.study, problem.robot
    X = np.atleast_2d(np.asarray(X, dtype=float))
    C = X.shape[0]
    out = {k: np.zeros(C) for k in CONSTRAINTS}
    gains = [gains_from_vector(study, problem.base, x) for x in X]
    out["law_condition"] = _law_conditions(robot, gains)
    if not all(isinstance(g, (PBCLSEGains, PBCGains)) for g in gains):
        return out                                            # a law without the proxy and Newton (11)
    cfg = setup(robot, study)
    scheme = study.scenarios[0].scheme
    dt = study.dt
    for i, g in enumerate(gains):
        assert isinstance(g, (PBCLSEGains, PBCGains))
        if scheme is ProxyScheme.EXPLICIT:
            lim = float(explicit_proxy_limit(g.S, g.Kd, g.Kp).min())
            out["proxy_discretisation"][i] = 0.0 if dt < lim else dt / lim - 1 + 1e-9
        if cfg.newton is not None:
            v = guaranteed_speed(cfg.newton, float(g.newton_tol), int(g.newton_max_iter), dt, robot.n)
            out["newton_cap"][i] = 0.0 if v >= DTHETA_MAX else 1 - v / DTHETA_MAX + 1e-9
    # the tuning plants (ideal sensors, the study's set points): radius = exp(-rate dt)
    with np.errstate(over="ignore", invalid="ignore"):
        radius = np.exp(-np.asarray(rates, dtype=float) * dt)
    tuning = np.where(np.isfinite(radius), radius, 2.0).max(axis=1)
    # the nominal robot as fjr verify sees it (its sensors, the default set point too)
    Q = cfg.set_points.shape[0]
    ci, qi = (a.ravel() for a in np.meshgrid(np.arange(C), np.arange(Q), indexing="ij"))
    lin = linearise(robot_loop(robot, study.law, scheme), cfg.set_points[qi], G[ci], parameter_vector(robot)[None],
                    dt, robot.vector("torque_limit"), velocity_filter=cfg.velocity_filter)
    nominal = np.full(ci.size, 2.0)
    good = lin.ok & np.all(np.isfinite(lin.A), axis=(1, 2))
    if good.any():
        nominal[good] = spectral_radius(lin.A[good])
    worst = np.maximum(tuning, nominal.reshape(C, Q).max(axis=1))
    out["sampled_data_stable"] = np.where(worst < 1, 0.0, np.minimum(worst, 2.0) - 1 + 1e-9)
    return out


def search_values(objective: np.ndarray, viol: dict[str, np.ndarray]) -> np.ndarray:
    """What the search minimises: the objective where every constraint holds, else INFEASIBLE + the violations."""
    total = np.sum(np.stack(list(viol.values())), axis=0)
    return np.where(total == 0, objective, INFEASIBLE + total)


def _ranges(study: Study, base, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) per joint of gain ``name`` over the search box (its fixed value if it is not tuned)."""
    lo, hi, _ = search_bounds(study)
    glo, ghi = gains_from_vector(study, base, lo), gains_from_vector(study, base, hi)
    return (np.atleast_1d(np.asarray(getattr(glo, name), dtype=float)),
            np.atleast_1d(np.asarray(getattr(ghi, name), dtype=float)))


def _at_bounds(study: Study, x: np.ndarray) -> str:
    """Which tuned scalars of ``x`` sit at a bound of the box."""
    lo, hi, _ = search_bounds(study)
    names = [f"{b.name}_{j + 1}" if len(b.lower) > 1 else b.name for b in study.tune for j in range(len(b.lower))]
    parts = [f"{nm} = {v:.4g} at its {'lower' if abs(v - a) <= 1e-6 * abs(a) else 'upper'} bound"
             for nm, v, a, b in zip(names, x, lo, hi) if abs(v - a) <= 1e-6 * abs(a) or abs(v - b) <= 1e-6 * abs(b)]
    return ", ".join(parts) or "inside the box"


def binding_report(problem, X: np.ndarray, viol: dict[str, np.ndarray]) -> str:
    """Which obligation binds and where in the search box, when no evaluated candidate met the constraints."""
    study = problem.study
    parts = []
    total = np.sum(np.stack(list(viol.values())), axis=0)
    met = {k: int(np.sum(v == 0)) for k, v in viol.items()}
    binding = [k for k in CONSTRAINTS if met[k] == 0] or [k for k in CONSTRAINTS if met[k] < len(total)]
    if "proxy_discretisation" in binding and study.scenarios[0].scheme is ProxyScheme.EXPLICIT:
        _, S_hi = _ranges(study, problem.base, "S")
        _, Kd_hi = _ranges(study, problem.base, "Kd")
        Kp_lo, _ = _ranges(study, problem.base, "Kp")
        best = explicit_proxy_limit(S_hi, Kd_hi, Kp_lo)
        bad = [j for j in range(best.size) if best[j] <= study.dt]
        if bad:
            j = bad[0]
            parts.append(f"proxy_discretisation binds everywhere in the box: joint {j + 1} has 2 min(S, Kd/Kp) <= "
                         f"2 min({S_hi[j]:.3g}, {Kd_hi[j]:.3g}/{Kp_lo[j]:.3g}) = {best[j]:.3g} s <= dt = "
                         f"{study.dt:g} s "
                         f"(raise tune.Kd or tune.S upper bounds, lower tune.Kp's lower bound, or use the implicit "
                         "scheme)")
    k = int(np.argmin(total))
    worst = max(CONSTRAINTS, key=lambda c: viol[c][k])
    if not parts:
        parts.append(f"{' and '.join(binding)} bind{'s' if len(binding) == 1 else ''}: no candidate of {len(total)} "
                     f"met {'it' if len(binding) == 1 else 'them'}")
    parts.append(f"closest candidate: {worst} violated by {viol[worst][k]:.3g} (relative), {_at_bounds(study, X[k])}")
    parts.append("; ".join(f"{c} met by {met[c]} of {len(total)}" for c in CONSTRAINTS))
    return "no candidate meets fjr verify's discrete obligations: " + "; ".join(parts)

