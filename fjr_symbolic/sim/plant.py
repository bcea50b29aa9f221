"""The plant (1) the simulator integrates: ``build_model(robot, symbolic=True)``, rewritten for speed.

The simulator's cost is dominated by libm (``sin``, ``cos``, ``tanh``) in the 4 x substeps
evaluations of the right-hand side per tick.  Two rewrites of the *same* functions cut it
by about a quarter, and :func:`plant_identity_residual` (tested) shows they are identical:

* M(q) of a planar chain, written with the relative angles: with
  ``r_{k,a} = l_a`` (a < k), ``r_{k,k} = lc_k`` and ``s_a`` the absolute angles,
  ``M_ij = sum_k [ m_k sum_{a>=i, b>=j, a,b<=k} r_{k,a} r_{k,b} cos(s_a - s_b) + I_k [i,j<=k] ]``,
  so only ``cos(q_{b+1} + ... + q_a)`` (n(n-1)/2 cosines) appear, where the expression of
  :func:`fjr_symbolic.model.build_model` carries sin and cos of every absolute angle;
  C is again the Christoffel matrix of this M (:func:`fjr_symbolic.model.coriolis_matrix`);
* g(q) written out, with sin(s_k) from the joint angles by the angle-sum recurrence
  (:func:`absolute_angle_trig`: for n = 2 it shares ``sincos(q_2)`` with M and C);
* the smooth Coulomb term ``F_c tanh(v / w)`` with ``tanh(x) = 1 - 2 / (1 + exp(2 x))``
  (one ``exp`` is cheaper than ``tanh`` in glibc; the absolute difference is ~1e-16).

U_g, K, J and the physical parameter vector (``model.params``) are untouched (J_g is
the Jacobian of the new g).
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from fjr_symbolic.functions import named_function
from fjr_symbolic.model import (
    FJRModel,
    build_model,
    coriolis_matrix,
    coriolis_vector,
    friction_torque,
    planar_gravity_coefficients,
)
from fjr_symbolic.robot import Robot, UrdfRobotDescription


def tanh_exp(x: ca.SX) -> ca.SX:
    """``tanh(x) = 1 - 2 / (1 + exp(2 x))`` (exact identity, saturates correctly for |x| large)."""
    return 1 - 2 / (1 + ca.exp(2 * x))


def _param(model: FJRModel, name: str) -> ca.SX:
    return model.params[model.param_names.index(name)]


def absolute_angle_trig(q: ca.SX) -> tuple[list[ca.SX], list[ca.SX]]:
    """sin and cos of the absolute angles ``s_k = q_1 + ... + q_k`` from the n joint sincos
    by the angle-sum recurrence ``S_k = S_{k-1} cos q_k + C_{k-1} sin q_k``,
    ``C_k = C_{k-1} cos q_k - S_{k-1} sin q_k`` (n libm calls instead of one per angle)."""
    S, C = [ca.sin(q[0])], [ca.cos(q[0])]
    for k in range(1, int(q.numel())):
        sk, ck = ca.sin(q[k]), ca.cos(q[k])
        S.append(S[-1] * ck + C[-1] * sk)
        C.append(C[-1] * ck - S[-2] * sk)
    return S, C


def gravity_torque(model: FJRModel) -> ca.SX:
    """g(q) of the planar chain written out, ``g_i = sum_{k >= i} c_k sin(s_k)`` [Nm], with
    ``c_k = gravity (m_k lc_k + l_k sum_{j > k} m_j)`` and sin(s_k) from :func:`absolute_angle_trig`."""
    n = model.n
    S, _ = absolute_angle_trig(model.q)
    def link(field: str) -> list[ca.SX]:
        return [_param(model, f"{field}_{k + 1}") for k in range(n)]

    coef = planar_gravity_coefficients(_param(model, "gravity"), link("link_mass"), link("link_length"),
                                       link("link_com"))
    return ca.vertcat(*(sum(coef[k] * S[k] for k in range(i, n)) for i in range(n)))


def relative_angle_inertia(model: FJRModel) -> ca.SX:
    """M(q) of the planar chain from the relative-angle cosines (module docstring) [kg m^2]."""
    n, q = model.n, model.q
    cos_rel: dict[tuple[int, int], ca.SX] = {}
    for a in range(n):
        for b in range(a + 1, n):
            cos_rel[a, b] = ca.cos(sum(q[m] for m in range(a + 1, b + 1)))

    def c(a: int, b: int) -> ca.SX:
        return ca.SX(1) if a == b else cos_rel[min(a, b), max(a, b)]

    M = ca.SX.zeros(n, n)
    for k in range(n):
        mass, inertia = _param(model, f"link_mass_{k + 1}"), _param(model, f"link_inertia_{k + 1}")
        r = [_param(model, f"link_length_{a + 1}") for a in range(k)] + [_param(model, f"link_com_{k + 1}")]
        for i in range(k + 1):
            for j in range(k + 1):
                s = sum(r[a] * r[b] * c(a, b) for a in range(i, k + 1) for b in range(j, k + 1))
                M[i, j] = M[i, j] + mass * s + inertia
    return M


def push_torque(model: FJRModel, force: ca.SX, point: ca.SX) -> ca.SX:
    """Joint torques ``J_p(q)^T F`` of a Cartesian force on the last link [Nm].

    The point lies on the last link at ``point`` (a fraction of its length) from its joint:
    ``p(q) = sum_{k<n} l_k (sin s_k, -cos s_k) + point l_n (sin s_n, -cos s_n)`` (x horizontal,
    y up, ``q = 0`` hanging down), ``J_p = dp/dq``; ``force = (F_x, F_y)`` [N].  The link
    lengths are the plant's (``model.params``).
    """
    n = model.n
    S, C = absolute_angle_trig(model.q)
    arm = [_param(model, f"link_length_{k + 1}") for k in range(n)]
    arm[-1] = point * arm[-1]
    px = sum((arm[k] * S[k] for k in range(n)), ca.SX(0))
    py = -sum((arm[k] * C[k] for k in range(n)), ca.SX(0))
    return ca.mtimes(ca.jacobian(ca.vertcat(px, py), model.q).T, force)


def simulation_plant(robot: Robot) -> FJRModel:
    """The symbolic-parameter plant of ``robot`` with the fast, identical M, C and friction.

    Returns
    -------
    FJRModel
        ``build_model(robot, symbolic=True)`` with ``M``, ``C``, ``tau_fl``, ``tau_fm`` replaced
        (for a URDF-backed robot only the friction: M and g are adam's).
    """
    base = build_model(robot, symbolic=True)
    n, spec = base.n, base.friction

    def vec(key: str) -> ca.SX:
        return ca.vertcat(*(_param(base, f"{key}_{i + 1}") for i in range(n)))

    if isinstance(robot, UrdfRobotDescription):
        fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
        fields.update(tau_fl=friction_torque(base.dq, vec("link_viscous"), vec("link_coulomb"), spec, tanh_exp),
                      tau_fm=friction_torque(base.dtheta, vec("motor_viscous"), vec("motor_coulomb"), spec, tanh_exp))
        return BiasPlant(**fields, coriolis=coriolis_vector(robot, base.q, base.dq))
    M = relative_angle_inertia(base)
    g = gravity_torque(base)
    return dataclasses.replace(
        base, M=M, C=coriolis_matrix(M, base.q, base.dq), g=g, J_g=ca.jacobian(g, base.q),
        tau_fl=friction_torque(base.dq, vec("link_viscous"), vec("link_coulomb"), spec, tanh_exp),
        tau_fm=friction_torque(base.dtheta, vec("motor_viscous"), vec("motor_coulomb"), spec, tanh_exp))


@dataclasses.dataclass(frozen=True, eq=False)
class BiasPlant(FJRModel):
    """A plant whose link acceleration uses a given Coriolis vector ``C(q, dq) dq`` (URDF arms).

    ``C`` stays the Christoffel matrix (P2 holds for it); only :meth:`link_acceleration`
    (hence :meth:`rhs`) uses :attr:`coriolis`, an O(n) recursive Newton-Euler expression
    equal to ``C dq`` (:func:`plant_identity_residual` compares the two right-hand sides).
    """

    coriolis: ca.SX = dataclasses.field(default_factory=lambda: ca.SX(0, 1))
    """``C(q, dq) dq`` [Nm] (from adam's bias force)."""

    def link_acceleration(self, tau_ext: ca.SX | None = None, friction: bool = True) -> ca.SX:  # noqa: D102
        rhs = self.tau_c(self.phi) - self.coriolis - self.g
        if friction:
            rhs = rhs - self.tau_fl
        if tau_ext is not None:
            rhs = rhs + tau_ext
        return ca.solve(self.M, rhs)


def plant_identity_residual(reference: FJRModel, fast: FJRModel, samples: int = 50, seed: int = 0,
                            spread: float = 0.5) -> float:
    """Largest |difference| of M, C dq, U_g, g, J_g, the friction and the rhs between two plants.

    Evaluated at seeded random states (|q| <= pi, |dq| <= 5 rad/s) and parameters
    (the reference values scaled by factors in ``[1 - spread, 1 + spread]``).
    """
    tm = ca.SX.sym("tau_m", reference.n)
    fast_sub = [ca.substitute([e], [fast.q, fast.dq, fast.theta, fast.dtheta, fast.params],
                              [reference.q, reference.dq, reference.theta, reference.dtheta, reference.params])[0]
                for e in (fast.M, ca.mtimes(fast.C, fast.dq), fast.U_g, fast.g, fast.J_g, fast.tau_fl, fast.tau_fm,
                          fast.rhs(tm))]
    ref = (reference.M, ca.mtimes(reference.C, reference.dq), reference.U_g, reference.g, reference.J_g,
           reference.tau_fl, reference.tau_fm, reference.rhs(tm))
    fn = named_function("plant_identity", {"x": reference.state, "tau_m": tm, "p": reference.params},
                        {f"d{i}": a - b for i, (a, b) in enumerate(zip(ref, fast_sub))})
    rng = np.random.default_rng(seed)
    n = reference.n
    worst = 0.0
    for _ in range(samples):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 2 * n), rng.uniform(-5, 5, 2 * n)])
        p = reference.param_values * rng.uniform(1 - spread, 1 + spread, reference.param_values.size)
        out = fn(x=x, tau_m=rng.uniform(-5, 5, n), p=p)
        worst = max(worst, *(float(np.max(np.abs(np.array(v)))) for v in out.values()))
    return worst
