"""The plant (1) of an arm given by expressions: the user's U_g(q) and M(q), A1 sampled or user-proven."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from fjr_symbolic.checks import API
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.model.plant import FJRModel, JgBoundMethod, coriolis_matrix, friction_torque, state_symbols
from fjr_symbolic.robot import COULOMB_WIDTH, DriveSpec, FrictionSpec, SensorSpec, validate_drive


def build_model_from_expressions(
    name: str,
    q: ca.SX,
    U_g: ca.SX,
    M: ca.SX,
    drives: Sequence[DriveSpec],
    sensors: SensorSpec | None = None,
    jg_bound: float | None = None,
    coulomb_width: float = COULOMB_WIDTH,
    samples: int = 4000,
    friction: FrictionSpec | None = None,
    seed: int = 0,
) -> FJRModel:
    """Build the plant (1) of an arm that is not a planar chain, from U_g(q) and M(q).

    Parameters
    ----------
    name : str
        Robot name.
    q : casadi.SX
        Column of ``n`` pure symbols, the link positions [rad].
    U_g : casadi.SX
        Gravitational potential energy as an expression of ``q`` only [J].
    M : casadi.SX
        ``n x n`` link inertia matrix as an expression of ``q`` only [kg m^2].
    drives : sequence of DriveSpec
        One elastic drive per joint (stiffness, motor inertia, friction, torque limit).
    sensors : SensorSpec, optional
        Encoder resolutions.
    jg_bound : float, optional
        A proven bound zeta_2 on ||J_g(q)|| for all q [Nm/rad].  Without it, the largest
        value over ``samples`` seeded random q in [-pi, pi]^n is used and the model says
        ``jg_bound_method == "sampled"`` (not a certificate).
    coulomb_width : float
        Width of the smooth Coulomb model [rad/s] (ignored when ``friction`` is given).
    friction : FrictionSpec, optional
        Friction law (default: Coulomb of width ``coulomb_width``).
    samples, seed : int
        Sampling for the positive-definiteness check of M and the sampled A1 bound.

    Raises
    ------
    FJRInputError
        If shapes do not match, an expression depends on anything but ``q``, M is not
        symmetric positive definite at a sampled q, or A1 (7) fails.
    """
    src = API
    if not isinstance(q, ca.SX) or q.size2() != 1 or not q.is_valid_input():
        raise FJRInputError(src, "q", "must be an SX column of pure symbols")
    n = int(q.numel())
    if len(drives) != n:
        raise FJRInputError(src, "drives", f"needs one DriveSpec per joint ({n}), got {len(drives)}")
    for i, drive in enumerate(drives, start=1):
        validate_drive(drive, src, f"drives[{i}].")
    U_g, M = ca.SX(U_g), ca.SX(M)
    if U_g.shape != (1, 1):
        raise FJRInputError(src, "U_g", f"must be a scalar expression, got shape {U_g.shape}")
    if M.shape != (n, n):
        raise FJRInputError(src, "M", f"must be {n} x {n}, got {M.shape}")
    for label, expr in (("U_g", U_g), ("M", M)):
        free = [str(v) for v in ca.symvar(expr) if not ca.depends_on(q, v)]
        if free:
            raise FJRInputError(src, label, f"depends on symbols other than q: {free}")
    g = ca.gradient(U_g, q)
    J_g = ca.jacobian(g, q)
    check = named_function("check", {"q": q}, {"M": M, "J_g": J_g})
    rng = np.random.default_rng(seed)
    worst_jg = 0.0
    for qs in rng.uniform(-np.pi, np.pi, (samples, n)):
        m_val, jg_val = (np.array(v) for v in check(qs))
        if not np.all(np.isfinite(m_val)) or np.max(np.abs(m_val - m_val.T)) > 1e-9 * max(1.0, np.max(np.abs(m_val))):
            raise FJRInputError(src, "M", f"is not symmetric (or not finite) at q = {np.round(qs, 4).tolist()}")
        if np.linalg.eigvalsh(m_val)[0] <= 0:
            raise FJRInputError(src, "M", f"is not positive definite at q = {np.round(qs, 4).tolist()}")
        worst_jg = max(worst_jg, float(np.max(np.abs(np.linalg.eigvalsh(jg_val)))))
    method: JgBoundMethod = "user" if jg_bound is not None else "sampled"
    bound = float(jg_bound) if jg_bound is not None else worst_jg
    if jg_bound is not None and (not np.isfinite(bound) or bound < worst_jg):
        raise FJRInputError(src, "jg_bound", f"{jg_bound} is below ||J_g(q)|| = {worst_jg:.6g} at a sampled q")
    K = np.array([d.stiffness for d in drives])
    if not K.min() > bound:
        raise FJRInputError(src, "drives[*].stiffness",
                            f"assumption A1 (7) fails: min K_i = {K.min():.6g} Nm/rad is not above "
                            f"||J_g|| bound {bound:.6g} Nm/rad ({method})")
    spec = friction if friction is not None else FrictionSpec(coulomb_width=coulomb_width)
    _, dq, theta, dtheta = state_symbols(n)
    arr = lambda key: ca.SX(np.array([getattr(d, key) for d in drives], dtype=float))  # noqa: E731
    return FJRModel(
        name=name, q=q, dq=dq, theta=theta, dtheta=dtheta, M=M, C=coriolis_matrix(M, q, dq),
        U_g=U_g, g=g, J_g=J_g, K=arr("stiffness"), J=arr("motor_inertia"),
        tau_fl=friction_torque(dq, arr("link_viscous"), arr("link_coulomb"), spec),
        tau_fm=friction_torque(dtheta, arr("motor_viscous"), arr("motor_coulomb"), spec),
        torque_limit=np.array([d.torque_limit for d in drives], dtype=float), sensors=sensors,
        jg_bound=bound, jg_bound_method=method, coulomb_width=spec.coulomb_width, friction=spec)
