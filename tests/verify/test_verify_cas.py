"""The SX -> SymPy translation and zero test behind the exact obligations."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from fjr_symbolic.verify.cas import exact_zero, is_zero, to_sympy


def test_translation_matches_casadi_numerically() -> None:
    x = ca.SX.sym("x", 3)
    e = ca.vertcat(ca.sin(x[0] + x[1]) * x[2] ** 2 / (1 + x[0] ** 2), ca.tanh(x[1]) - ca.fabs(x[2]),
                   ca.fmin(1, ca.fmax(-1, x[0])), ca.sqrt(2 + ca.cos(x[2])) * ca.exp(-x[0]), ca.sign(x[1]))
    tr = to_sympy(e)
    f = ca.Function("f", [x], [e])
    pt = np.array([0.3, -1.2, 2.5])
    val = np.array(f(pt)).ravel()
    syms = [tr.symbols[f"x_{i}"] for i in range(3)]
    got = [float(ex.subs(dict(zip(syms, pt)))) for ex in tr.exprs]
    np.testing.assert_allclose(got, val, rtol=1e-12, atol=1e-14)


def test_structural_zeros_and_constants() -> None:
    x = ca.SX.sym("x")
    m = ca.SX(2, 2)
    m[0, 0] = 0.5 * x
    tr = to_sympy(m)
    assert tr.exprs[1] == 0 and tr.exprs[3] == 0
    assert tr.exprs[0] == sp.Rational(1, 2) * tr.symbols["x"]


@pytest.mark.parametrize("expr, zero", [
    (lambda x, y: ca.sin(x + y) - ca.sin(x) * ca.cos(y) - ca.cos(x) * ca.sin(y), True),
    (lambda x, y: ca.sin(x) ** 2 + ca.cos(x) ** 2 - 1, True),
    (lambda x, y: (x + y) ** 2 - x ** 2 - 2 * x * y - y ** 2, True),
    (lambda x, y: x / y * y - x, True),
    (lambda x, y: ca.sin(x) ** 2 + ca.cos(x) ** 2 - 1 + 1e-12 * y, False),
    (lambda x, y: (x + y) ** 2 - x ** 2 - y ** 2, False),
])
def test_exact_zero(expr, zero: bool) -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    ok, bad = exact_zero(expr(x, y))
    assert ok is zero and bad == (0 if zero else 1)


def test_opaque_minmax_makes_atoms() -> None:
    x = ca.SX.sym("x")
    s = ca.fmin(1, ca.fmax(-1, x))
    assert exact_zero(s * 2 - 2 * s, opaque_minmax=True)[0]
    tr = to_sympy(s, opaque_minmax=True)
    assert len(tr.atoms) == 2 and tr.exprs[0] == tr.atoms[-1]  # fmax inside fmin: both atoms
    # an identity that needs sat's value is not proven with sat opaque
    assert not exact_zero(s - x, opaque_minmax=True)[0]


def test_atoms_are_sound_and_retried() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    h = ca.sin(x) ** 2 + y
    assert exact_zero(2 * h * (x - y) - 2 * (x - y) * h, atoms=(h,))[0]
    # not zero with the atom, zero without it: the retry without atoms proves it
    h2 = x + y
    assert exact_zero(h2 - x - y, atoms=(h2,))[0]
    assert not exact_zero(h2 * h2 - x * x, atoms=(h2,))[0]


def test_positive_symbols_simplify_sign() -> None:
    g, z = ca.SX.sym("Gamma", 2), ca.SX.sym("z", 2)
    tr = to_sympy(ca.sign(g * z), positive=("Gamma",))
    assert tr.exprs[0] == sp.sign(tr.symbols["z_0"])


def test_is_zero_on_sympy_input() -> None:
    a = sp.Symbol("a")
    assert is_zero(sp.cos(2 * a) - 2 * sp.cos(a) ** 2 + 1)
    assert not is_zero(sp.cos(2 * a) - 2 * sp.cos(a) ** 2)


def test_distinct_symbols_with_one_name_stay_distinct() -> None:
    a, b = ca.SX.sym("x"), ca.SX.sym("x")
    assert not exact_zero(a - b)[0]
    assert exact_zero(a - a)[0]
