"""The symbolic plant against a hand-derived 2-DOF model, and its general properties."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.model import build_model, build_model_from_expressions
from fjr_symbolic.robot import DriveSpec


def hand_2dof(robot, q, dq):
    """Textbook 2-link arm, relative angles from the downward vertical (derived by hand)."""
    (m1, m2), (l1, _), (c1, c2), (i1, i2) = (robot.vector(k) for k in
                                            ("link_mass", "link_length", "link_com", "link_inertia"))
    grav = robot.gravity
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[m1 * c1**2 + i1 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + i2, m2 * (c2**2 + l1 * c2 * cos2) + i2],
                  [m2 * (c2**2 + l1 * c2 * cos2) + i2, m2 * c2**2 + i2]])
    h = m2 * l1 * c2 * sin2
    C = np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])
    g = np.array([(m1 * c1 + m2 * l1) * grav * np.sin(q[0]) + m2 * c2 * grav * np.sin(q[0] + q[1]),
                  m2 * c2 * grav * np.sin(q[0] + q[1])])
    U = -(m1 * c1 + m2 * l1) * grav * np.cos(q[0]) - m2 * c2 * grav * np.cos(q[0] + q[1])
    return M, C, g, U


@pytest.fixture(scope="module")
def terms2(model2):
    m = model2
    return named_function("terms", {"q": m.q, "dq": m.dq}, {"M": m.M, "C": m.C, "g": m.g, "U_g": m.U_g,
                                                            "J_g": m.J_g, "M_dot": m.M_dot()})


def test_matches_hand_derived_2dof(robot2, terms2, rng):
    for q, dq in zip(rng.uniform(-np.pi, np.pi, (500, 2)), rng.uniform(-5, 5, (500, 2))):
        out = terms2(q=q, dq=dq)
        M, C, g, U = hand_2dof(robot2, q, dq)
        np.testing.assert_allclose(np.array(out["M"]), M, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.array(out["C"]), C, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(np.array(out["g"]).ravel(), g, rtol=1e-12, atol=1e-13)
        assert float(out["U_g"]) == pytest.approx(U, rel=1e-12, abs=1e-13)


def test_paper_gravity_vector(terms2, rng):
    for q in rng.uniform(-np.pi, np.pi, (200, 2)):
        g = np.array(terms2(q=q, dq=[0, 0])["g"]).ravel()
        paper = [6.17 * np.sin(q[0]) + 0.53 * np.sin(q[0] + q[1]), 0.53 * np.sin(q[0] + q[1])]
        np.testing.assert_allclose(g, paper, atol=6.17 * 5e-3)


@pytest.mark.parametrize("which", ["model2", "model3"])
def test_mass_matrix_symmetric_positive_definite(request, which, rng):
    m = request.getfixturevalue(which)
    f = named_function("M", {"q": m.q}, {"M": m.M})
    for q in rng.uniform(-np.pi, np.pi, (300, m.n)):
        M = np.array(f(q=q)["M"])
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M)[0] > 0


@pytest.mark.parametrize("which", ["model2", "model3"])
def test_gravity_is_gradient_of_potential_by_finite_differences(request, which, rng):
    m = request.getfixturevalue(which)
    f = named_function("U", {"q": m.q}, {"U_g": m.U_g, "g": m.g, "J_g": m.J_g})
    h = 1e-6
    for q in rng.uniform(-np.pi, np.pi, (100, m.n)):
        out = f(q=q)
        fd = np.array([(float(f(q=q + h * e)["U_g"]) - float(f(q=q - h * e)["U_g"])) / (2 * h) for e in np.eye(m.n)])
        np.testing.assert_allclose(np.array(out["g"]).ravel(), fd, rtol=1e-7, atol=1e-8)
        fd_j = np.column_stack([(np.array(f(q=q + h * e)["g"]) - np.array(f(q=q - h * e)["g"])).ravel() / (2 * h)
                                for e in np.eye(m.n)])
        np.testing.assert_allclose(np.array(out["J_g"]), fd_j, rtol=1e-6, atol=1e-7)


def test_plant_rhs_is_equation_1(model2, robot2, rng):
    m = model2
    tau, ext = ca.SX.sym("tau", 2), ca.SX.sym("ext", 2)
    f = named_function("rhs", {"x": m.state, "tau": tau, "ext": ext}, {"xdot": m.rhs(tau, ext)})
    K, J = robot2.vector("stiffness"), robot2.vector("motor_inertia")
    w = m.coulomb_width

    def fric(v, b, c):
        return b * v + c * np.tanh(v / w)

    for _ in range(200):
        q, th, dq, dth = rng.uniform(-2, 2, (4, 2))
        tm, te = rng.uniform(-10, 10, (2, 2))
        M, C, g, _ = hand_2dof(robot2, q, dq)
        ddq = np.linalg.solve(M, K * (th - q) - C @ dq - g - fric(dq, robot2.vector("link_viscous"),
                                                                  robot2.vector("link_coulomb")) + te)
        ddth = (tm - fric(dth, robot2.vector("motor_viscous"), robot2.vector("motor_coulomb")) - K * (th - q)) / J
        xdot = np.array(f(x=np.r_[q, th, dq, dth], tau=tm, ext=te)["xdot"]).ravel()
        np.testing.assert_allclose(xdot, np.r_[dq, dth, ddq, ddth], rtol=1e-11, atol=1e-11)


def test_symbolic_parameters_give_the_numeric_model(robot3, model3, rng):
    sym = build_model(robot3, symbolic=True)
    assert sym.params.numel() == len(sym.param_names) == sym.param_values.size
    a = named_function("a", {"q": model3.q, "dq": model3.dq}, {"M": model3.M, "C": model3.C, "g": model3.g})
    b = named_function("b", {"q": sym.q, "dq": sym.dq, "p": sym.params}, {"M": sym.M, "C": sym.C, "g": sym.g})
    for q, dq in zip(rng.uniform(-3, 3, (50, 3)), rng.uniform(-3, 3, (50, 3))):
        ra, rb = a(q=q, dq=dq), b(q=q, dq=dq, p=sym.param_values)
        for k in ("M", "C", "g"):
            np.testing.assert_allclose(np.array(ra[k]), np.array(rb[k]), rtol=1e-12, atol=1e-13)


DRIVES = [DriveSpec(stiffness=30.0, motor_inertia=0.05), DriveSpec(stiffness=25.0, motor_inertia=0.02)]


def _custom_terms():
    q = ca.SX.sym("q", 2)
    U = -4.0 * ca.cos(q[0]) - 0.5 * ca.cos(q[0] + q[1])
    M = ca.vertcat(ca.horzcat(0.3 + 0.02 * ca.cos(q[1]), 0.01), ca.horzcat(0.01, 0.02))
    return q, U, M


def test_custom_expressions_path(rng):
    q, U, M = _custom_terms()
    m = build_model_from_expressions("custom", q, U, M, DRIVES)
    assert m.n == 2 and m.jg_bound_method == "sampled"
    assert m.jg_bound <= 4.0 + 0.5 + 0.5 + 1e-9
    f = named_function("g", {"q": m.q}, {"g": m.g})
    x = rng.uniform(-3, 3, 2)
    expected = [4.0 * np.sin(x[0]) + 0.5 * np.sin(x[0] + x[1]), 0.5 * np.sin(x[0] + x[1])]
    np.testing.assert_allclose(np.array(f(q=x)["g"]).ravel(), expected, rtol=1e-12)
    m2 = build_model_from_expressions("custom", q, U, M, DRIVES, jg_bound=6.0)
    assert m2.jg_bound_method == "user" and m2.jg_bound == 6.0


def test_custom_refuses_indefinite_mass_matrix():
    q, U, _ = _custom_terms()
    M = ca.vertcat(ca.horzcat(0.1 * ca.cos(q[0]), 0.0), ca.horzcat(0.0, 0.02))
    with pytest.raises(FJRInputError, match="M: is not positive definite"):
        build_model_from_expressions("bad", q, U, M, DRIVES)


def test_custom_refuses_a1_violation_and_foreign_symbols():
    q, U, M = _custom_terms()
    with pytest.raises(FJRInputError, match="assumption A1"):
        build_model_from_expressions("soft", q, U, M, [DriveSpec(4.0, 0.05), DriveSpec(25.0, 0.02)])
    with pytest.raises(FJRInputError, match="U_g: depends on symbols other than q"):
        build_model_from_expressions("x", q, U + ca.SX.sym("m"), M, DRIVES)
    with pytest.raises(FJRInputError, match=r"drives\[2\].motor_inertia"):
        build_model_from_expressions("x", q, U, M, [DRIVES[0], DriveSpec(25.0, -1.0)])
    with pytest.raises(FJRInputError, match="jg_bound"):
        build_model_from_expressions("x", q, U, M, DRIVES, jg_bound=1.0)
