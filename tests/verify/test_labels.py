"""Honest method labels (issue 25): every obligation's label says what its check is.

``exact`` and ``proof`` only where the argument is complete (its premises are other rows), ``local`` for
the one linearisation, ``sampled (N)`` with its count otherwise, ``n/a`` for a row that does not apply.
The lists below are the labels of the built-in robot with the paper's gains; the tests after them show
that a label follows the argument (it drops to ``sampled`` where a certificate is missing)."""

from __future__ import annotations

import casadi as ca
import pytest

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.model import build_model_from_expressions
from fjr_symbolic.robot import DriveSpec, load_robot
from fjr_symbolic.verify import Method, obligation_names, verify

SAMPLES = 1000
PROOF = ("inertia_positive", "total_hessian_positive", "friction_dissipative", "sat_sgn", "energy_nonnegative",
         "energy_rate_term_dissipative", "sign_lemma", "lyapunov_nonincreasing", "lyapunov_positive",
         "bounded_signals", "a3_assumption", "invariant_set_rest", "sat_zero", "proxy_rest", "lasalle_equilibrium",
         "proxy_discretisation", "newton_cap")
EXACT = ("gravity_gradient", "spring_gradient", "gravity_hessian", "spring_hessian", "inertia_symmetric",
         "skew_symmetry", "total_hessian", "static_gradient", "energy_rate", "lyapunov_rate", "equilibrium",
         "rest_balance")
LOCAL = ("sampled_data_stable",)
SAMPLED = ("newton_fixed_point", "implicit_derivative", "proxy_solves_implicit", "actuator_bound",
           "single_precision")
"""PBC-LSE (29), a float build: the label of every row (``single_precision``: the closed-loop float32 run)."""

PBC_NA = ("energy_rate_term_dissipative", "lyapunov_rate", "lyapunov_nonincreasing", "lyapunov_positive")
PBC_OWN = {"lyapunov_positive_pbc": "proof", "lyapunov_rate_pbc": "exact", "lyapunov_nonincreasing_pbc": "proof"}


def expected(law: LawName, precision: str) -> dict[str, str]:
    out = {**{k: "proof" for k in PROOF}, **{k: "exact" for k in EXACT}, **{k: "local" for k in LOCAL},
           **{k: "sampled" for k in SAMPLED}}
    if precision == "double":
        out["single_precision"] = "n/a"
    if law is LawName.PBC:
        out.update({k: "n/a" for k in PBC_NA}, **PBC_OWN)
    return out


@pytest.fixture(scope="module")
def reports():
    robot = load_robot(None)
    return {(law, precision): verify(robot, paper_gains(2), samples=SAMPLES, law_name=law, precision=precision)
            for law, precision in ((LawName.PBC_LSE, "single"), (LawName.PBC_LSE, "double"), (LawName.PBC, "double"))}


def test_the_lists_cover_every_row() -> None:
    for law in (LawName.PBC_LSE, LawName.PBC):
        assert set(expected(law, "single")) == set(obligation_names(law))


@pytest.mark.parametrize("law, precision", [(LawName.PBC_LSE, "single"), (LawName.PBC_LSE, "double"),
                                            (LawName.PBC, "double")])
def test_every_label_is_the_listed_one(reports, law: LawName, precision: str) -> None:
    rep = reports[(law, precision)]
    labels = {o.name: o.method.value for o in rep.obligations}
    assert labels == expected(law, precision)
    table = rep.table()
    for o in rep.obligations:
        if o.method is Method.SAMPLED:        # a sampled row states its count, in the table and the JSON
            assert o.samples > 0 and f"sampled ({o.samples})" in table and o.to_dict()["samples"] == o.samples
        else:
            assert o.samples == 0 and "samples" not in o.to_dict()
    assert rep.passed, rep.failure_message()


def test_the_float_run_counts_its_ticks(reports) -> None:
    rec = reports[(LawName.PBC_LSE, "single")]["single_precision"]
    assert rec.samples == 2001 and "2001 ticks" in rec.detail


def test_labels_follow_the_argument_on_a_model_without_certificates() -> None:
    """An arm given by expressions: no P1 certificate (m_M sampled), no exact friction form: (35) and (45)
    then rest on samples, and say so; sat_zero's argument needs only P4, (5), (26) and (46)-(47)."""
    q = ca.SX.sym("q", 2)
    U_g = -6.0 * ca.cos(q[0]) - 0.5 * ca.cos(q[0] + q[1])
    M = ca.vertcat(ca.horzcat(0.3 + 0.05 * ca.cos(q[1]), 0.02), ca.horzcat(0.02, 0.05))
    drives = [DriveSpec(stiffness=20.0, motor_inertia=0.1, motor_viscous=0.1, link_viscous=0.01),
              DriveSpec(stiffness=18.0, motor_inertia=0.03, motor_viscous=0.05, link_viscous=0.005)]
    model = build_model_from_expressions("expr-arm", q, U_g, M, drives, samples=500)
    rep = verify(model, paper_gains(2), samples=SAMPLES)
    assert rep["lyapunov_positive"].method is Method.SAMPLED
    assert rep["friction_dissipative"].method is Method.SAMPLED
    assert rep["invariant_set_rest"].method is Method.SAMPLED
    assert rep["inertia_positive"].method is Method.SAMPLED
    assert rep["sampled_data_stable"].method is Method.LOCAL


def test_invariant_set_rest_is_exact_from_the_friction_form() -> None:
    rec = verify(load_robot(None), samples=SAMPLES, only=("friction_dissipative", "invariant_set_rest"))
    assert rec["invariant_set_rest"].method is Method.PROOF and "b + F" in rec["invariant_set_rest"].detail
    # without the friction certificate (its premise not run) the strictness is sampled
    alone = verify(load_robot(None), samples=SAMPLES, only=("invariant_set_rest",))["invariant_set_rest"]
    assert alone.method is Method.SAMPLED and alone.samples == SAMPLES + 200
