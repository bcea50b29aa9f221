"""fjr verify: every obligation passes, with the right method, on 1- to 4-joint robots;
the report, its JSON form and the pytest helper."""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from repo_paths import DATA

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.laws.common import LawOutput
from fjr_symbolic.laws.pbc_lse import pbc_lse
from fjr_symbolic.model import build_model_from_expressions
from fjr_symbolic.robot import DriveSpec, builtin_robot_path, load_robot
from fjr_symbolic.verify import Method, VerificationReport, VerifyOptions, assert_verified, obligation_names, verify

EXPECTED_METHOD = {
    "gravity_gradient": "exact", "spring_gradient": "exact", "gravity_hessian": "exact",
    "spring_hessian": "exact", "inertia_symmetric": "exact", "inertia_positive": "proof",
    "skew_symmetry": "exact", "total_hessian": "exact", "total_hessian_positive": "proof",
    "static_gradient": "exact", "newton_fixed_point": "sampled", "implicit_derivative": "sampled",
    "friction_dissipative": "proof", "sat_sgn": "proof", "proxy_solves_implicit": "sampled",
    "energy_nonnegative": "proof", "energy_rate_term_dissipative": "proof", "energy_rate": "exact",
    "lyapunov_rate": "exact", "sign_lemma": "proof", "lyapunov_nonincreasing": "proof", "equilibrium": "exact",
    # the rest of the proof and the discrete-time controller
    "lyapunov_positive": "proof", "bounded_signals": "proof", "a3_assumption": "proof",
    # the paper's gains: the closed-form bound exceeds the limit, so the set is searched (a counterexample)
    "actuator_bound": "sampled",
    "invariant_set_rest": "proof", "rest_balance": "exact", "sat_zero": "proof", "proxy_rest": "proof",
    "lasalle_equilibrium": "proof", "proxy_discretisation": "proof", "newton_cap": "proof",
    # one linearisation at one set point; a double build (the default) has no float32 check
    "sampled_data_stable": "local", "single_precision": "n/a",
}
"""The method each obligation must report on a valid planar robot: exact wherever the identity is, proof only
where the argument is complete, local for the linearisation, sampled (with its count) otherwise
(the full list of labels and what each means: tests/verify/test_labels.py)."""

EQUATIONS = {"(4)", "(5)", "P1", "P2", "(8)", "P4", "(10)", "(9)-(11)", "(13)-(14)", "A2 (15)", "(26)", "(25)",
             "(31)", "(33)", "(34)", "(36)-(40)", "(41)", "(42)", "(51)", "(35)", "(43)", "A3 (44)", "(43), Remark 2",
             "(45)", "(46)-(47)", "(48)", "(49)-(50)", "(50)-(51)", "discrete"}
FINDING_4DOF = {"sampled_data_stable"}
"""The 4-joint test robot with the paper's gains continued: not Schur stable at 1 ms (largest dt 0.33 ms;
tests/verify/test_verify_rest.py)."""


def robot_path(name: str) -> Path:
    """Robot files: the two shipped ones and the 1- and 4-joint test robots."""
    return {"builtin2": builtin_robot_path(), "builtin3": builtin_robot_path("planar_3dof"),
            "one": DATA / "planar_1dof.toml", "four": DATA / "planar_4dof.toml"}[name]


@pytest.fixture(scope="module")
def report2() -> VerificationReport:
    """The full report for the built-in robot and the paper's gains (10^4 samples)."""
    return verify(load_robot(None), paper_gains(2))


def test_every_obligation_named_once() -> None:
    names = obligation_names()
    assert len(names) == len(set(names)) == len(EXPECTED_METHOD)
    assert set(names) == set(EXPECTED_METHOD)


def test_builtin_robot_passes_all(report2: VerificationReport) -> None:
    assert report2.passed, report2.failure_message()
    assert report2.samples == 10_000
    assert {o.equation for o in report2.obligations} == EQUATIONS
    for o in report2.obligations:
        assert o.method.value == EXPECTED_METHOD[o.name], (o.name, o.detail)
        if o.required:
            assert o.max_residual <= 1e-5, (o.name, o.max_residual)
    # the paper's gains violate A3, and ask for more than the torque limit on {V <= V(0)} (findings)
    assert [o.name for o in report2.findings] == ["a3_assumption", "actuator_bound"]
    assert report2.unlimited_actuator_only and "unlimited actuator only" in report2.table()


@pytest.mark.parametrize("name, samples", [("one", 10_000), pytest.param("builtin3", 10_000, marks=pytest.mark.slow),
                                           ("four", 2_000)])
def test_robots_of_one_to_four_joints_pass_all(name: str, samples: int) -> None:
    robot = load_robot(robot_path(name))
    report = verify(robot, paper_gains(robot.n), samples=samples)
    if name == "four":
        assert {o.name for o in report.failed} == FINDING_4DOF, report.failure_message()
    else:
        assert report.passed, report.failure_message()
    methods = {o.name: o.method.value for o in report.obligations}
    assert methods == EXPECTED_METHOD


def test_other_gains_and_seed_pass() -> None:
    """The identities hold for any positive gains; a different seed draws different points."""
    robot = load_robot(None)
    g = paper_gains(2).pbc
    gains = paper_gains(2).pbc_lse
    from dataclasses import replace
    other = replace(gains, Kp=g.Kp, Kd=g.Kd, S=g.S, Gamma=g.Gamma, Km=g.Km, KH=3.0, rho=(0.1, 5.0))
    report = verify(robot, other, samples=2000, seed=7)
    assert report.passed, report.failure_message()
    assert report.seed == 7


def test_failure_message_names_failing_obligation() -> None:
    def law(model, s, scheme):
        out = pbc_lse(model, s, scheme)
        return LawOutput(out.tau + 0.5 * s.dtheta, out.z_dot, out.terms)   # anti-damping

    robot = load_robot(None)
    with pytest.raises(AssertionError) as info:
        assert_verified(robot, samples=1000, law=law)
    text = str(info.value)
    assert "(36)-(40) lyapunov_rate FAILED" in text
    assert "gravity_gradient" not in text
    report = verify(robot, samples=1000, law=law)
    assert not report.passed
    assert "lyapunov_rate" in str(report)
    assert report["lyapunov_rate"].method is Method.EXACT


def test_assert_verified_returns_report_when_passing() -> None:
    report = assert_verified(load_robot(DATA / "planar_1dof.toml"), samples=500)
    assert report.passed and report.failure_message() == ""


def test_json_format(report2: VerificationReport) -> None:
    doc = json.loads(report2.to_json())
    assert list(doc) == ["robot", "obligations", "passed", "findings", "by_construction", "not_applicable",
                         "unlimited_actuator_only", "law", "not_checked"]
    assert doc["law"] == "pbc_lse" and doc["not_checked"] == []
    assert doc["robot"] == "nankai-2dof" and doc["passed"] is True
    assert doc["findings"] == ["a3_assumption", "actuator_bound"] and doc["unlimited_actuator_only"] is True
    # FJRModel builds the linear spring from K: these two are shown, not counted as checks
    assert doc["by_construction"] == ["spring_gradient", "spring_hessian"]
    assert doc["not_applicable"] == ["single_precision"]          # a double build
    assert len(doc["obligations"]) == len(EXPECTED_METHOD)
    for rec in doc["obligations"]:
        assert list(rec)[:8] == ["name", "equation", "method", "max_residual", "passed", "required",
                                 "by_construction", "seconds"]
        assert set(rec) - set(list(rec)[:8]) <= {"samples", "figure", "fix"}
        # the flags say what the verdict counts: a finding or an n/a row is not required
        assert rec["required"] is (rec["name"] not in ("a3_assumption", "actuator_bound", "single_precision"))
        assert rec["by_construction"] is (rec["name"] in doc["by_construction"])
        assert rec["method"] in ("exact", "proof", "local", "sampled", "n/a")
        assert ("samples" in rec) is (rec["method"] == "sampled")
        assert isinstance(rec["seconds"], float)
        assert rec["max_residual"] is None if rec["method"] == "n/a" else isinstance(rec["max_residual"], float)
        assert rec["passed"] is (rec["name"] not in ("a3_assumption", "actuator_bound", "single_precision"))
    assert {r["equation"] for r in doc["obligations"]} >= {"(34)", "(36)-(40)", "(41)", "(42)", "P4"}


def test_table_lists_every_obligation(report2: VerificationReport) -> None:
    table = report2.table()
    lines = table.splitlines()
    assert lines[0].split() == ["obligation", "equation", "method", "max", "residual", "result", "seconds"]
    for name in EXPECTED_METHOD:
        assert any(line.startswith(name + " ") for line in lines), name
    assert "FAIL" not in table and lines[-2].startswith("nankai-2dof: PASSED")
    assert any(line.startswith("newton_fixed_point") and "sampled (10000)" in line for line in lines)


def test_only_runs_subset_and_missing_premise_fails() -> None:
    robot = load_robot(None)
    rep = verify(robot, only=("skew_symmetry", "lyapunov_nonincreasing"), samples=500)
    assert [o.name for o in rep.obligations] == ["skew_symmetry", "lyapunov_nonincreasing"]
    assert rep["P2"].passed
    assert not rep["lyapunov_nonincreasing"].passed
    assert "not run" in rep["lyapunov_nonincreasing"].detail


def test_numeric_only_mode() -> None:
    rep = verify(load_robot(None), samples=1000, exact=False)
    assert rep.passed, rep.failure_message()
    assert "exact" not in {o.method.value for o in rep.obligations}


def test_model_from_expressions_sampled_bound() -> None:
    """A non-planar-chain model: P4 is then numeric with a sampled bound, the rest still checks."""
    q = ca.SX.sym("q", 2)
    U_g = -6.0 * ca.cos(q[0]) - 0.5 * ca.cos(q[0] + q[1])
    M = ca.vertcat(ca.horzcat(0.3 + 0.05 * ca.cos(q[1]), 0.02), ca.horzcat(0.02, 0.05))
    drives = [DriveSpec(stiffness=20.0, motor_inertia=0.1, motor_viscous=0.1, link_viscous=0.01),
              DriveSpec(stiffness=18.0, motor_inertia=0.03, motor_viscous=0.05, link_viscous=0.005)]
    model = build_model_from_expressions("expr-arm", q, U_g, M, drives, samples=500)
    rep = verify(model, paper_gains(2), samples=1000)
    assert rep.passed, rep.failure_message()
    assert rep["P4"].method is Method.SAMPLED and "sampled" in rep["P4"].detail
    # the lower bound m_M of M(q) is sampled for such a model: (35) rests on samples, and says so
    assert rep["lyapunov_positive"].method is Method.SAMPLED and "not a certificate" in rep["lyapunov_positive"].detail


@pytest.mark.parametrize("kwargs, field", [
    ({"samples": 0}, "samples"), ({"seed": -1}, "seed"), ({"bogus": 1}, "options"),
    ({"only": ("no_such",)}, "only"),
])
def test_bad_options_raise_input_error(kwargs: dict, field: str) -> None:
    with pytest.raises(FJRInputError) as info:
        verify(load_robot(None), **kwargs)
    assert info.value.field == field


def test_gains_for_wrong_joint_count_raise() -> None:
    with pytest.raises(FJRInputError, match="robot has 2 joints"):
        verify(load_robot(None), paper_gains(3))
    with pytest.raises(FJRInputError) as info:
        verify("not a robot")
    assert info.value.field == "robot_or_model"


def test_options_dataclass_is_validated() -> None:
    with pytest.raises(FJRInputError):
        VerifyOptions(samples=True)
    assert VerifyOptions().samples >= 10_000


def test_report_lookup_and_nonfinite_residual_json() -> None:
    from fjr_symbolic.verify.report import ObligationResult
    rec = ObligationResult("x", "(1)", "claim", Method.SAMPLED, float("inf"), False, 0.1, "why", samples=3)
    rep = VerificationReport("r", (rec,))
    assert rep["(1)"] is rec and not rep.passed
    assert json.loads(rep.to_json())["obligations"][0]["max_residual"] is None
    with pytest.raises(KeyError):
        rep["nothing"]
    assert np.isinf(rep.failed[0].max_residual)


def test_paper_form_of_sat_is_proven_too() -> None:
    """(17) written as z / max(1, |z|) is recognised as the clip; a smooth imitation is not."""
    robot = load_robot(None)
    rep = verify(robot, only=("sat_sgn",), samples=1000, sat=lambda z: z / ca.fmax(1, ca.fabs(z)))
    assert rep.passed and rep["sat_sgn"].method is Method.PROOF
    rep = verify(robot, only=("sat_sgn",), samples=1000, sat=ca.tanh)
    assert not rep.passed and rep["sat_sgn"].method is Method.SAMPLED


def test_numeric_model_passed_directly() -> None:
    """A numeric model (no parameter symbols): identities that SymPy cannot close with float
    constants fall back to the samples, and everything still passes."""
    from fjr_symbolic.model import build_model
    rep = verify(build_model(load_robot(None)), samples=1000)
    assert rep.passed, rep.failure_message()
    assert rep["P4"].method is Method.PROOF and "not re-checked" in rep["P4"].detail
