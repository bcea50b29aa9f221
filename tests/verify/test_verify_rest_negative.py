"""Negative tests of the obligations of issue 16: a deliberately broken law, model, gains or dt makes
exactly the intended obligations fail (the broken step, plus the conclusions whose premise it is).

Each case names why every listed obligation fails; the sets are asserted exactly."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import pytest

from fjr_symbolic.gains import paper_gains
from fjr_symbolic.laws.common import LawOutput
from fjr_symbolic.laws.pbc_lse import pbc_lse
from fjr_symbolic.robot import load_robot
from fjr_symbolic.verify import verify

SAMPLES = 2000
LASALLE = {"bounded_signals", "invariant_set_rest", "lasalle_equilibrium"}
"""Conclusions that stand on (42) (through their premises)."""


# ---- broken laws -------------------------------------------------------------------------------
def torque_bias(model, s, scheme):
    """(29) plus a constant 0.05 Nm on every motor: not zero at rest."""
    out = pbc_lse(model, s, scheme)
    return LawOutput(out.tau + 0.05, out.z_dot, out.terms)


def proxy_drops_last_joint(model, s, scheme):
    """The proxy torque J_qbar^T Gamma y with the last joint's y dropped: J_qbar^T Gamma P y, P singular."""
    out = pbc_lse(model, s, scheme)
    y = out.terms["sat"]
    mask = ca.DM.ones(model.n)
    mask[model.n - 1] = 0
    wrong = ca.mtimes(model.J_c.T * 0 + ca.solve(model.J_t(s.qbar), model.J_c).T, s.gains["Gamma"] * y * mask)
    return LawOutput(out.tau - out.terms["proxy_torque"] + wrong, out.z_dot, out.terms)


def proxy_without_spring(model, s, scheme):
    """e_p' = Kd^-1 Gamma y: the proxy (25) without its -Kd^-1 Kp e_p term."""
    out = pbc_lse(model, s, scheme)
    return LawOutput(out.tau, s.gains["Gamma"] * out.terms["sat"] / s.gains["Kd"], out.terms)


# ---- broken models -----------------------------------------------------------------------------
def motor_inertia_negative(m):
    return replace(m, J=-m.J)


def no_link_friction(m):
    return replace(m, tau_fl=ca.SX.zeros(m.n))


CASES = {
    # name: (verify keyword arguments, failing obligations)
    # J < 0: the term 1/2 theta'^T J theta' of (35) is not >= 0, and the linearised plant is unstable
    "motor_inertia_negative": ({"model_variant": motor_inertia_negative},
                               {"lyapunov_positive", "bounded_signals", "lasalle_equilibrium", "sampled_data_stable"}),
    # without link friction V' = 0 no longer forces q' = 0, and the linearised loop loses its only link damping
    # (the K_H H terms of (29) are quadratic at (51))
    "no_link_friction": ({"model_variant": no_link_friction},
                         {"invariant_set_rest", "lasalle_equilibrium", "sampled_data_stable"}),
    # a torque at rest: (46)-(47) is not an identity, the field does not vanish at (51), and theta'^T 0.05
    # enters V' ((36)-(40), (42)); (48)-(50) and LaSalle lose their premise
    "torque_bias": ({"law": torque_bias}, {"rest_balance", "equilibrium", "lyapunov_rate", "lyapunov_nonincreasing",
                                           "sat_zero", "proxy_rest"} | LASALLE),
    # J_qbar^T Gamma P y with P singular: the torque no longer determines sat (48), (47) and (40) break
    "proxy_drops_last_joint": ({"law": proxy_drops_last_joint},
                               {"sat_zero", "rest_balance", "lyapunov_rate", "lyapunov_nonincreasing",
                                "proxy_rest"} | LASALLE),
    # e_p' = Kd^-1 Gamma y: at sat = 0 the proxy no longer returns e_p to 0 (49); (25) does not solve (24); its
    # discrete rates are not those of (25); the proxy is a pure integrator in the linear loop
    "proxy_without_spring": ({"law": proxy_without_spring},
                             {"proxy_rest", "proxy_solves_implicit", "lyapunov_rate", "lyapunov_nonincreasing",
                              "proxy_discretisation", "sampled_data_stable"} | LASALLE),
    "dt_above_proxy_limit": ({"dt": 0.07}, {"proxy_discretisation", "sampled_data_stable"}),
    "dt_above_loop_limit": ({"dt": 0.01}, {"sampled_data_stable"}),
    "cap_1_fast_motor": ({"newton_max_iter": 1, "dtheta_max": 1000.0}, {"newton_cap"}),
    # a float build with K_H = 10^5: the cancellation in H (30) moves the links by more than a count
    "huge_kh": ({"gains": replace(paper_gains(2).pbc_lse, KH=1e5), "precision": "single"}, {"single_precision"}),
}


@pytest.fixture(scope="module")
def reports():
    robot = load_robot(None)
    cache = {}

    def get(case: str):
        if case not in cache:
            kw = dict(CASES[case][0])
            gains = kw.pop("gains", None)
            cache[case] = verify(robot, gains, samples=SAMPLES, **kw)
        return cache[case]
    return get


@pytest.mark.parametrize("case", sorted(CASES))
def test_broken_variant_fails_exactly_the_intended_obligations(reports, case: str) -> None:
    report = reports(case)
    failed = {o.name for o in report.failed}
    assert failed == CASES[case][1], report.failure_message()


def test_every_new_obligation_has_a_negative_test() -> None:
    """Each obligation of issue 16 is failed by at least one case here (A3 (44) in test_verify_rest.py)."""
    new = {"lyapunov_positive", "bounded_signals", "invariant_set_rest", "rest_balance", "sat_zero", "proxy_rest",
           "lasalle_equilibrium", "proxy_discretisation", "newton_cap", "sampled_data_stable", "single_precision"}
    covered = set().union(*(expected for _, expected in CASES.values()))
    assert new <= covered
