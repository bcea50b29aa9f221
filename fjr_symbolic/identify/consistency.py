"""Physical consistency as convex constraints, and the constrained weighted least squares (cvxpy).

Planar chain.  For a link moving in the plane with its centre of mass on the link axis, the
inertial parameters (m, h = m lc, Izz = I_c + m lc^2) are those of a real body iff ``m > 0`` and
``I_c = Izz - h^2 / m >= 0``; with the robot file's strict inequalities (``I_c >= delta``)
this is the linear matrix inequality

.. math::

    \\begin{pmatrix} Izz - \\delta_I & h \\\\ h & m \\end{pmatrix} \\succeq 0,

the planar reduction of the pseudo-inertia LMI of Wensing, Kim and Slotine (2017) (the 4 x 4
pseudo-inertia of a body in the plane, with the out-of-plane second moments free, is PSD iff
this 2 x 2 block is).  The other constraints are linear: ``m >= delta_m``, the centre of mass
on the link segment ``0 <= h <= m l``, ``K >= delta_K``, ``J >= delta_J``, frictions ``>= 0``,
and optional user bounds (:class:`Bound`).  Assumption A1 (7) is convex too: ``zeta_2``
is the largest of the spectral norms of ``sum_k s_k c_k u_k u_k^T`` over the ``2^n`` sign
vertices (:mod:`fjr_symbolic.robot`), each affine in (m, h), so ``min_i K_i > zeta_2`` is
``-(t - delta_A1) I <= A_s <= (t - delta_A1) I`` for every vertex with ``t <= K_i``.

URDF chain.  Each body's ten parameters (m, h = m c, I about the joint's origin) are those of a
real body (positive mass, inertia about the centre of mass positive definite and obeying the
triangle inequalities) iff its pseudo-inertia is positive definite (Wensing, Kim, Slotine 2017):

.. math::

    \\mathcal{J} = \\begin{pmatrix} \\tfrac12 \\mathrm{tr}(I)\\,\\mathbf 1 - I & h \\\\ h^T & m \\end{pmatrix}
    \\succeq \\delta\\,\\mathrm{diag}(s_I, s_I, s_I, s_m),

a 4 x 4 LMI affine in the parameters (delta = :data:`MARGIN`, s the parameter scales; posed as
``D J D >= delta 1`` with ``D = diag(s)^(-1/2)``, entries of order 1 for the solver).  A1 is
convex as well, with the model's own bound (:func:`fjr_symbolic.model.trig_bound`): the
coefficients of U_g as a trigonometric polynomial are linear in pi, ``d = D pi``
(:meth:`~fjr_symbolic.identify.urdf_regressor.UrdfRegressor.potential_coefficients`), the bound is
``lambda_max(B)`` with ``B = sum_a |d_a| |a| |a|^T`` (entrywise non-negative), and lambda_max is
convex and increasing in the entries of a non-negative symmetric matrix; so ``s_a >= |d_a|``
(second-order cones), ``(t - delta_A1) 1 - sum_a s_a |a| |a|^T >= 0`` and ``t <= K_i`` is exactly
``min K > zeta_2`` (the model's rounding pad, 1e-12 of sum |d_a|, is inside the margin).  For
more than :data:`A1_FIT_MAX_JOINTS` joints (3^n cones) A1 is left to the check of the
identified robot (:func:`fjr_symbolic.model.build_model` refuses it, naming the softest joint).

The solver is Clarabel (an interior-point conic solver shipped with cvxpy; SCS as a
fallback if Clarabel fails).
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.identify.parameters import AnyRegressor
from fjr_symbolic.identify.regressor import KINDS
from fjr_symbolic.identify.urdf_regressor import URDF_KINDS, UrdfRegressor, body_columns
from fjr_symbolic.robot import Robot, RobotDescription

SOLVERS = ("CLARABEL", "SCS")
"""cvxpy solvers tried in order."""

MARGIN = 1e-6
"""Strictness margins delta, relative to the scale of each parameter [-]."""
A1_FIT_MAX_JOINTS = 7
"""Largest URDF chain whose A1 bound (3^n cones) is a constraint of the fit."""


@dataclass(frozen=True)
class Bound:
    """A user bound ``lower <= value <= upper`` on one parameter, named ``<field>_<joint>`` like the
    regressor's lumped parameters (:func:`bound_names`).

    A lumped parameter (``link_mass_2``, ``stiffness_1``, ``link_first_moment_2``, a URDF
    ``link_mx_2``, ...) is bounded as it is.  A planar robot file's own link fields are bounded
    through the lumped ones, both convex: ``link_com_k`` (``lo m <= h <= hi m``, m > 0) and, from
    below only, ``link_inertia_k`` (``[[Izz - lo, h], [h, m]] >= 0``, the consistency LMI shifted by
    lo; an upper bound on ``Izz - h^2 / m`` is not a convex set).
    """

    name: str
    """Parameter name, e.g. ``link_mass_2`` or ``link_com_2`` (joint 2's robot-file ``link_com``)."""
    lower: float = -np.inf
    """Lower bound [unit of the parameter]."""
    upper: float = np.inf
    """Upper bound [unit of the parameter]."""

    def __str__(self) -> str:
        return f"{self.name} in [{self.lower:g}, {self.upper:g}]"


FIELD_BOUNDS = ("link_com", "link_inertia")
"""Planar robot-file link fields a :class:`Bound` may name besides the lumped parameters."""
MEASURED_FIELDS = ("link_length", "torque_limit", "gear_ratio")
"""Robot-file fields identification takes from the prior (never bounded: they are not estimated)."""


def bound_names(reg: AnyRegressor) -> tuple[str, ...]:
    """The names a :class:`Bound` may use for ``reg``'s arm: the lumped parameters, and for a planar
    chain its ``link_com_k`` and ``link_inertia_k``."""
    if isinstance(reg, UrdfRegressor):
        return reg.names
    extra = tuple(f"{f}_{k}" for f in FIELD_BOUNDS for k in range(1, reg.n + 1))
    return (*reg.names, *extra)


def bound_error(bound: Bound, reg: AnyRegressor) -> str | None:
    """Why ``bound`` cannot be used for ``reg``'s arm (``None`` if it can)."""
    if bound.name in bound_names(reg):
        if bound.name.startswith("link_inertia_") and np.isfinite(bound.upper):
            return (f"{bound.name}: only a lower bound is convex (the inertia about the centre of mass is "
                    f"Izz - h^2 / m); bound link_joint_inertia_{bound.name.rsplit('_', 1)[1]} = link_inertia + "
                    "link_mass link_com^2 from above instead")
        return None
    field = bound.name.rsplit("_", 1)[0]
    if field in MEASURED_FIELDS:
        return f"{bound.name}: {field} comes from the prior (it is measured, not identified)"
    return f"unknown parameter {bound.name!r} (one of {', '.join(bound_names(reg))})"


def _bound_constraints(pi: cp.Expression, reg: AnyRegressor, b: Bound) -> list:
    """The constraints of one user bound on the lumped vector ``pi``."""
    names = reg.names
    field, _, joint = b.name.rpartition("_")
    if field in FIELD_BOUNDS:
        m, h, izz = (pi[names.index(f"{kind}_{joint}")] for kind in ("link_mass", "link_first_moment",
                                                                      "link_joint_inertia"))
        if field == "link_com":
            return ([h >= b.lower * m] if np.isfinite(b.lower) else []) + \
                   ([h <= b.upper * m] if np.isfinite(b.upper) else [])
        return [cp.bmat([[izz - b.lower, h], [h, m]]) >> 0] if np.isfinite(b.lower) else []
    j = names.index(b.name)
    return ([pi[j] >= b.lower] if np.isfinite(b.lower) else []) + ([pi[j] <= b.upper] if np.isfinite(b.upper) else [])


def _planar_constraints(pi: cp.Expression, prior: RobotDescription, scale: np.ndarray, margin: float,
                        names: tuple[str, ...]) -> list[tuple[str, list]]:
    """The constraint groups (label, constraints) of a planar chain on the lumped vector ``pi``."""
    n = prior.n
    idx = {k: [KINDS.index(k) * n + i for i in range(n)] for k in KINDS}
    groups: list[tuple[str, list]] = []
    for i in range(n):
        m, h, izz = pi[idx["link_mass"][i]], pi[idx["link_first_moment"][i]], pi[idx["link_joint_inertia"][i]]
        dm, di = margin * scale[idx["link_mass"][i]], margin * scale[idx["link_joint_inertia"][i]]
        ll = prior.joints[i].link_length
        groups.append((f"link_mass_{i + 1} > 0", [m >= dm]))
        groups.append((f"link {i + 1}: inertia about the centre of mass > 0 (LMI)",
                       [cp.bmat([[izz - di, h], [h, m]]) >> 0]))
        groups.append((f"link {i + 1}: centre of mass on the link segment [0, {ll:g} m]", [h >= 0, h <= m * ll]))
    groups += _drive_constraints(pi, n, KINDS, scale, margin, names)
    # A1 (7): zeta_2 < min K
    t = cp.Variable()
    mass = [pi[j] for j in idx["link_mass"]]
    c = [prior.gravity * (pi[idx["link_first_moment"][k]] + prior.joints[k].link_length * sum(mass[k + 1:]))
         for k in range(n)]
    uu = [np.outer(u, u) for u in (np.r_[np.ones(k + 1), np.zeros(n - k - 1)] for k in range(n))]
    kscale = float(np.max(scale[idx["stiffness"]]))
    a1 = [t <= pi[j] for j in idx["stiffness"]]
    for signs in itertools.product((-1.0, 1.0), repeat=n):
        A = sum(s * ck * u for s, ck, u in zip(signs, c, uu))
        band = (t - margin * kscale) * np.eye(n)
        a1 += [band - A >> 0, band + A >> 0]
    groups.append(("assumption A1 (7): min K_i > max_q ||J_g(q)||", a1))
    return groups


def _drive_constraints(pi: cp.Expression, n: int, kinds: tuple[str, ...], scale: np.ndarray, margin: float,
                       names: tuple[str, ...]) -> list[tuple[str, list]]:
    """K > 0, J > 0 (strictly, by ``margin`` of their scale) and every friction >= 0."""
    groups: list[tuple[str, list]] = []
    for i in range(n):
        for kind in ("stiffness", "motor_inertia"):
            j = kinds.index(kind) * n + i
            groups.append((f"{names[j]} > 0", [pi[j] >= margin * scale[j]]))
        for kind in ("motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb"):
            j = kinds.index(kind) * n + i
            groups.append((f"{names[j]} >= 0", [pi[j] >= 0]))
    return groups


def pseudo_inertia(params: cp.Expression | np.ndarray) -> cp.Expression:
    """The 4 x 4 pseudo-inertia of a body from its ten parameters (m, h, I about the frame origin; Pinocchio's
    order ``m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz``): ``[[tr(I)/2 1 - I, h], [h^T, m]]``."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (params[k] for k in range(10))
    half = (ixx + iyy + izz) / 2
    return cp.bmat([[half - ixx, -ixy, -ixz, hx], [-ixy, half - iyy, -iyz, hy], [-ixz, -iyz, half - izz, hz],
                    [hx, hy, hz, m]])


def _urdf_constraints(pi: cp.Expression, reg: UrdfRegressor, margin: float) -> list[tuple[str, list]]:
    """The constraint groups of a URDF chain (module docstring)."""
    n, scale, names = reg.n, reg.scale, reg.names
    groups: list[tuple[str, list]] = []
    for k in range(n):
        cols = body_columns(n, k)
        s_m, s_i = scale[cols[0]], scale[cols[4]]
        # the congruence D J D with D = diag(s_I, s_I, s_I, s_m)^(-1/2) has entries of order 1 (same constraint)
        d = np.diag(1 / np.sqrt([s_i, s_i, s_i, s_m]))
        groups.append((f"body of joint {k + 1} ({reg.robot.joint_names[k]}): pseudo-inertia positive definite "
                       "(LMI)", [d @ pseudo_inertia(pi[cols]) @ d - margin * np.eye(4) >> 0]))
    groups += _drive_constraints(pi, n, URDF_KINDS, scale, margin, names)
    if n <= A1_FIT_MAX_JOINTS:
        D, A = reg.potential_coefficients()
        live = np.flatnonzero(np.abs(A).sum(axis=0) > 0)          # the constant term has no curvature
        D, absA = D[live], np.abs(A[:, live])
        kscale = float(np.max(scale[URDF_KINDS.index("stiffness") * n:(URDF_KINDS.index("stiffness") + 1) * n]))
        s_a = cp.Variable(live.size)          # |d_a| / kscale (all in units of the springs' scale)
        t = cp.Variable()                     # min K / kscale
        outer = np.einsum("ia,ja->aij", absA, absA).reshape(live.size, n * n)
        B = cp.reshape(outer.T @ s_a, (n, n), order="C")
        a1 = [cp.norm(cp.vstack([D.real @ pi, D.imag @ pi]) / kscale, 2, axis=0) <= s_a,
              (t - margin) * np.eye(n) - (B + B.T) / 2 >> 0]
        a1 += [kscale * t <= pi[URDF_KINDS.index("stiffness") * n + i] for i in range(n)]
        groups.append(("assumption A1 (7): min K_i above the trigonometric bound on max_q ||J_g(q)||", a1))
    return groups


def _constraints(pi: cp.Expression, prior: Robot, reg: AnyRegressor, margin: float,
                 bounds: tuple[Bound, ...]) -> list[tuple[str, list]]:
    """The constraint groups (label, constraints) on the lumped vector ``pi``: physical consistency
    of the prior's kind, then the user bounds."""
    names = reg.names
    if isinstance(reg, UrdfRegressor):
        groups = _urdf_constraints(pi, reg, margin)
    else:
        assert isinstance(prior, RobotDescription)  # a planar regressor is built from a planar prior
        groups = _planar_constraints(pi, prior, reg.scale, margin, names)
    for b in bounds:
        groups.append((f"user bound {b}", _bound_constraints(pi, reg, b)))
    return groups


def _solve(problem: cp.Problem, statuses: list[str] | None = None) -> str:
    """Solve with the first of :data:`SOLVERS` that gives an answer; its status (also appended to
    ``statuses``: "optimal_inaccurate", the solver's reduced tolerances, is reported there instead of
    cvxpy's warning)."""
    status = "solver_error"
    for solver in SOLVERS:
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
                problem.solve(solver=solver)
        except cp.error.SolverError:
            continue
        status = problem.status
        if status in (cp.OPTIMAL, cp.INFEASIBLE, cp.OPTIMAL_INACCURATE):
            break
    if statuses is not None:
        statuses.append(str(status))
    return status


def constrained_fit(R: np.ndarray, beta_ls: np.ndarray, E: np.ndarray, prior: Robot, reg: AnyRegressor,
                    bounds: tuple[Bound, ...] = (), source: str = "<api>", statuses: list[str] | None = None
                    ) -> np.ndarray:
    """Lumped pi minimising ``||R (E pi - beta_ls)||^2`` under the consistency constraints (module docstring).

    ``R`` (r x r) is the triangular factor of the weighted base regressor and ``beta_ls`` its
    unconstrained solution, so the objective is the weighted least-squares cost up to a
    constant; written about the unconstrained optimum it is O(1) there (a change of one
    standard error costs about 1), which keeps the solver's absolute tolerance meaningful.

    Raises
    ------
    FJRInputError
        If the constraint set is infeasible, naming the bound whose removal makes it feasible.
    """
    scale = reg.scale
    x = cp.Variable(reg.p)
    pi = cp.multiply(scale, x)
    groups = _constraints(pi, prior, reg, MARGIN, bounds)
    objective = cp.Minimize(cp.sum_squares((R @ E) @ pi - R @ beta_ls))
    problem = cp.Problem(objective, [con for _, group in groups for con in group])
    status = _solve(problem, statuses)
    if status == cp.INFEASIBLE:
        raise FJRInputError(source, _infeasible_bound(prior, reg, bounds), "the physical-consistency "
                            "constraints are infeasible; relax or remove this bound")
    if x.value is None:
        raise FJRInputError(source, "<solver>", f"cvxpy ({'/'.join(SOLVERS)}) failed: status {status}")
    return scale * np.asarray(x.value).ravel()


def _infeasible_bound(prior: Robot, reg: AnyRegressor, bounds: tuple[Bound, ...]) -> str:
    """The first user bound whose removal restores feasibility (or every constraint's label)."""
    for k, b in enumerate(bounds):
        x = cp.Variable(reg.p)
        rest = bounds[:k] + bounds[k + 1:]
        groups = _constraints(cp.multiply(reg.scale, x), prior, reg, MARGIN, rest)
        prob = cp.Problem(cp.Minimize(0), [con for _, g in groups for con in g])
        if _solve(prob) in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return f"bound {b}"
    return "bounds " + "; ".join(str(b) for b in bounds) if bounds else "<constraints>"


def nearest_in_null_space(pi_fit: np.ndarray, null: np.ndarray, target: np.ndarray, prior: Robot,
                          reg: AnyRegressor, bounds: tuple[Bound, ...] = (), statuses: list[str] | None = None
                          ) -> np.ndarray:
    """``pi_fit + N z`` closest (scaled) to ``target`` under the constraints.

    Moving along the null space N of the base map leaves the base parameters exactly as they
    are; this picks the values of what the data cannot separate (e.g. the mass of link 1)
    nearest the prior's.  Margins are halved so that ``z = 0`` stays strictly feasible.
    """
    if null.shape[1] == 0:
        return pi_fit.copy()
    z = cp.Variable(null.shape[1])
    pi = pi_fit + null @ z
    groups = _constraints(pi, prior, reg, MARGIN / 2, bounds)
    problem = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(1 / reg.scale, pi - target))),
                         [con for _, g in groups for con in g])
    _solve(problem, statuses)
    if z.value is None:
        return pi_fit.copy()
    return pi_fit + null @ np.asarray(z.value).ravel()
