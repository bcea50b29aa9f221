"""fjr verify for every law other than PBC-LSE and PBC: the stability conditions of the practitioners' laws and
what any law gets, each with a negative test that breaks the LAW (``VerifyOptions.law``), not a helper."""

from __future__ import annotations

import casadi as ca
import pytest
from repo_paths import REPO

from fjr_symbolic.energy import theta_d
from fjr_symbolic.gains import default_gains
from fjr_symbolic.laws import LawOutput, law_registry
from fjr_symbolic.verify import obligation_names, verify
from fjr_symbolic.verify.general import USER_NOT_CHECKED

SAMPLES = 300


def _run(robot, law, gains=None, broken=None, only=None, **options):
    return verify(robot, gains if gains is not None else default_gains(robot.n), law_name=law, samples=SAMPLES,
                  exact=False, law=broken, only=only, **options)


def _g(m, q):
    return m.at(m.g, q=q)


def _pd(m, s, kp_scale=1.0, kd_sign=1.0):
    return kp_scale * s.gains["Kp"] * (theta_d(m, s.qd) - s.theta) - kd_sign * s.gains["Kd"] * s.dtheta


def _out(m, tau):
    return LawOutput(tau=tau, z_dot=ca.SX.zeros(m.n), terms={})


CONDITION = {"pd_cgc": "tomei_condition", "pd_ogc": "deluca_condition", "pd_qbar": "ott_condition",
             "torque_fb": "shaping_condition"}
BROKEN = {
    # Tomei's Kp revealed as a tenth of the gains file's: lambda_min([[K, -K], [-K, K + Kp]]) < zeta_2
    "pd_cgc": lambda m, s, sc: _out(m, _pd(m, s, kp_scale=0.1) + _g(m, s.qd)),
    # gravity at theta instead of theta - K^-1 g(q_d): not a PD around the on-line compensation
    "pd_ogc": lambda m, s, sc: _out(m, _pd(m, s) + _g(m, s.theta)),
    # gravity at theta instead of q_bar(theta)
    "pd_qbar": lambda m, s, sc: _out(m, _pd(m, s) + _g(m, s.theta)),
    # (I + J B^-1) where (I - J B^-1) belongs: the revealed B is negative
    "torque_fb": lambda m, s, sc: _out(m, m.J / s.gains["B"] * (_pd(m, s) + _g(m, s.qbar))
                                       + (1 + m.J / s.gains["B"]) * (m.K * (s.theta - s.q))),
}


@pytest.mark.parametrize("law", sorted(CONDITION))
def test_condition_holds_for_the_law_and_fails_when_the_law_breaks(robot2, law):
    name = CONDITION[law]
    assert name in obligation_names(law)
    good = _run(robot2, law, only=(name,))[name]
    assert good.passed and good.required, good.detail
    bad = _run(robot2, law, broken=BROKEN[law], only=(name,))[name]
    assert not bad.passed, bad.detail


def test_tomei_condition_fails_for_gains_below_its_bound(robot2):
    """lambda_min([[K, -K], [-K, K + Kp]]) > zeta_2 needs Kp > zeta_2 (2 K - zeta_2) / (K - zeta_2), about
    17.6 Nm/rad on joint 2 of the built-in robot: 15 fails, 20 passes."""
    base = default_gains(2)
    for kp, ok in ((15.0, False), (20.0, True)):
        g = base.with_gains(base.pd_cgc.with_values(Kp=(kp, kp)))
        assert _run(robot2, "pd_cgc", g, only=("tomei_condition",))["tomei_condition"].passed is ok


def test_the_whole_verification_of_each_practitioners_law_passes(robot2):
    for law in ("pd_cgc", "pd_ogc", "pd_qbar", "torque_fb", "lqr"):
        report = _run(robot2, law)
        assert report.passed, report.failure_message()
        assert report.law == law
        # the starting gains saturate the drives at the step (a finding, not a failure), except the LQR's
        assert ("actuator_bound" in {o.name for o in report.findings}) is (law != "lqr")


def test_equilibrium_fails_for_a_law_with_a_torque_offset(robot2):
    broken = lambda m, s, sc: _out(m, _pd(m, s) + _g(m, s.qd) + 0.5)  # noqa: E731
    res = _run(robot2, "pd_cgc", broken=broken, only=("equilibrium_qd",))["equilibrium_qd"]
    assert not res.passed and res.max_residual > 1e-3


def test_sampled_data_loop_fails_for_a_law_that_pumps_energy(robot2):
    broken = lambda m, s, sc: _out(m, _pd(m, s, kd_sign=-1.0) + _g(m, s.qd))  # noqa: E731
    res = _run(robot2, "pd_cgc", broken=broken, only=("sampled_data_stable",))["sampled_data_stable"]
    assert not res.passed and "spectral radius" in res.detail


def test_single_precision_fails_for_a_law_that_cancels_in_float32(robot2):
    # theta through 1e6: in float32 its spacing there is 0.0625 rad (CasADi keeps the detour: fmax is not folded)
    broken = lambda m, s, sc: _out(m, s.gains["Kp"] * (theta_d(m, s.qd) - (ca.fmax(s.theta + 1e6, 0) - 1e6))  # noqa
                                   - s.gains["Kd"] * s.dtheta + _g(m, s.qd))
    # the precision criterion of every law: the reference step with the law's tick in double and in float32
    assert _run(robot2, "pd_cgc", only=("single_precision",), precision="single")["single_precision"].passed
    res = _run(robot2, "pd_cgc", broken=broken, only=("single_precision",), precision="single")["single_precision"]
    assert not res.passed, res.detail
    assert _run(robot2, "pd_cgc", only=("single_precision",))["single_precision"].method.value == "n/a"


def test_a_user_law_gets_the_general_obligations_and_says_what_is_not_checked(robot2, model2):
    registry = law_registry([REPO / "docs" / "examples" / "my_tomei.py"], model2)
    spec = registry.get("my_tomei")
    gains = default_gains(2).with_gains(spec.gains_class(Kp=(32.0, 28.0), Kd=(3.0, 1.8)))
    report = _run(robot2, spec, gains)
    names = {o.name for o in report.obligations}
    assert {"equilibrium_qd", "sampled_data_stable", "single_precision", "actuator_bound"} <= names
    assert not names & set(CONDITION.values()) and "newton_cap" not in names
    assert report.passed and report.not_checked == USER_NOT_CHECKED
    assert "not checked for my_tomei: global stability" in report.table()
    assert report.to_dict()["not_checked"] == list(USER_NOT_CHECKED)
