"""Gravity torque and Hessian of a planar chain derived by hand, independently of the model's AD.

:func:`fjr_symbolic.model.build_model` builds U_g from the link positions and gets g and
J_g by CasADi's AD; an obligation that compares g with the AD of U_g therefore holds by
construction.  This module derives them by a different route, from the kinematics on paper:
with absolute angles ``s_k = q_1 + ... + q_k`` the centre of mass of link k is at height
``y_k = -(sum_{j<k} l_j cos s_j + lc_k cos s_k)``, so

.. math::

    U_g = \\sum_k m_k g y_k = -\\sum_j c_j \\cos s_j, \\qquad
    c_j = g (m_j lc_j + l_j \\sum_{k>j} m_k),

and since ``ds_j/dq_i = 1`` for ``j >= i`` (0 otherwise)

.. math::

    g_i(q) = \\sum_{j \\ge i} c_j \\sin s_j, \\qquad
    (J_g)_{il}(q) = \\sum_{j \\ge \\max(i, l)} c_j \\cos s_j,

written here as plain sums (no differentiation).  The parameters are the model's own
symbols (or their values, for the numeric model), read by name from the symbolic model.
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.model import FJRModel, planar_gravity_coefficients


def _values(source: FJRModel, name: str, symbolic: bool) -> list:
    idx = [i for i, p in enumerate(source.param_names) if p == name or p.rsplit("_", 1)[0] == name]
    if symbolic:
        return [source.params[i] for i in idx]
    return [float(source.param_values[i]) for i in idx]


def planar_gravity(model: FJRModel, source: FJRModel) -> tuple[ca.SX, ca.SX] | None:
    """``(g, J_g)`` of (4), (5) on ``model.q`` by the hand derivation (module doc), or ``None``.

    Parameters
    ----------
    model : FJRModel
        Supplies the q symbols (the symbolic or the numeric model under check).
    source : FJRModel
        The symbolic-parameter model (``build_model(robot, symbolic=True)``): its parameter
        symbols are used when ``model`` is ``source``, their values otherwise.  ``None`` is
        returned when it has no planar-chain parameters (an arm built from expressions).
    """
    names = set(p.rsplit("_", 1)[0] for p in source.param_names)
    if not {"gravity", "link_mass", "link_length", "link_com"} <= names:
        return None
    symbolic = model is source
    (grav,) = _values(source, "gravity", symbolic)
    mass = _values(source, "link_mass", symbolic)
    length = _values(source, "link_length", symbolic)
    com = _values(source, "link_com", symbolic)
    n = model.n
    c = planar_gravity_coefficients(grav, mass, length, com)
    s = [sum((model.q[k] for k in range(j + 1)), ca.SX(0)) for j in range(n)]
    g = ca.vertcat(*(sum((c[j] * ca.sin(s[j]) for j in range(i, n)), ca.SX(0)) for i in range(n)))
    jg = ca.SX.zeros(n, n)
    for i in range(n):
        for col in range(n):
            jg[i, col] = sum((c[j] * ca.cos(s[j]) for j in range(max(i, col), n)), ca.SX(0))
    return g, jg
