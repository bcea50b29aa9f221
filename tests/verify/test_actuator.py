"""The actuator bound (issue 25): |tau_m| within torque_limit on the sublevel set {V <= V(0)} of the step.

Expected values are computed by hand from the robot file and the gains (V(0) = ||Gamma q_d||_1 for the step
from rest at q = 0; on {V <= V(0)} the motor speed reaches sqrt(2 V(0) / J_i) with everything else at rest)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot
from fjr_symbolic.verify import Method, VerifyOptions, verify
from fjr_symbolic.verify.actuator import closed_form_bound, sampled_search
from fjr_symbolic.verify.context import Context, load_gainset

SAMPLES = 2000


def _torque_floor_joint2(gains) -> float:
    """A state of {V <= V(0)}: the equilibrium with theta'_2 = sqrt(2 V(0) / J_2) (V = V(0) exactly).  There
    |tau_2| >= Km_2 theta'_2 - max|g_2| - ||J_qbar|| ||Gamma||, with max|g_2| = c_2 (planar chain) and
    ||J_qbar|| <= 1 / (1 - zeta_2 / min K) (both from the robot file)."""
    robot = load_robot(None)
    v0 = float(np.dot(gains.Gamma, [0.6, 0.5]))
    J2 = robot.vector("motor_inertia")[1]
    c = robot.gravity_coefficients()
    a = 1 / (1 - robot.gravity_hessian_bound() / robot.vector("stiffness").min())
    return gains.Km[1] * math.sqrt(2 * v0 / J2) - abs(c[1]) - a * float(np.linalg.norm(gains.Gamma))


def test_the_paper_gains_ask_for_more_than_the_actuator_gives():
    gains = paper_gains(2).pbc_lse
    floor = _torque_floor_joint2(gains)
    limit = load_robot(None).vector("torque_limit")[1]
    assert floor > limit  # by hand: the set holds a state whose torque exceeds the limit
    rep = verify(load_robot(None), samples=SAMPLES, only=("actuator_bound",))
    rec = rep["actuator_bound"]
    assert not rec.passed and not rec.required and rec in rep.findings and rep.passed
    assert rec.method is Method.SAMPLED and rec.samples > SAMPLES
    peak = float(rec.detail.split("max |tau_m| per joint ")[1].split(",")[1].split()[0])
    assert peak >= floor - 1e-6, (peak, floor)              # the search reaches the state of the hand computation
    assert rec.max_residual >= peak - limit                  # the largest excess over the joints [Nm]
    assert rep.unlimited_actuator_only and "unlimited actuator only" in rep.scope_note()
    assert "torque_limit" in rec.fix


def test_pbc_too() -> None:
    rep = verify(load_robot(None), samples=SAMPLES, law_name=LawName.PBC, only=("actuator_bound",))
    rec = rep["actuator_bound"]
    assert rec.applies and not rec.passed and "V(0)" in rec.detail


def test_an_actuator_strong_enough_is_proven() -> None:
    """torque_limit 10^5 Nm: the closed-form bound (a proof) is below it; the record says so."""
    robot = load_robot(None)
    strong = replace(robot, joints=tuple(replace(j, drive=replace(j.drive, torque_limit=1e5)) for j in robot.joints))
    rec = verify(strong, samples=SAMPLES, only=("actuator_bound", "inertia_positive", "total_hessian_positive")
                 )["actuator_bound"]
    assert rec.passed and rec.method is Method.PROOF and "closed-form bound" in rec.detail
    # without its premises (P1's and P4's certificates) the bound is not a proof
    rec = verify(strong, samples=SAMPLES, only=("actuator_bound",))["actuator_bound"]
    assert rec.method is Method.SAMPLED


@pytest.mark.parametrize("law", [LawName.PBC_LSE, LawName.PBC])
def test_the_closed_form_bound_is_above_every_sampled_torque(law: LawName) -> None:
    """The bound of (43) is a bound: no sampled state of the set has a larger torque (a missing term fails)."""
    robot = load_robot(None)
    options = VerifyOptions(samples=SAMPLES, law_name=law)
    ctx = Context(name=robot.name, numeric=build_model(robot), symbolic=build_model(robot, symbolic=True),
                  gains=load_gainset(paper_gains(2), 2, law), options=options)
    pre = verify(robot, samples=SAMPLES, law_name=law, only=("inertia_positive", "total_hessian_positive"))
    done = {o.name: o for o in pre.obligations}
    from fjr_symbolic.verify.proof_rest import step_bounds
    v0 = step_bounds(ctx)["V0"]
    bound, cert, _, terms = closed_form_bound(ctx, done, v0)
    assert cert
    ga = ctx.gain_values()
    J = robot.vector("motor_inertia")
    H = v0 if law is LawName.PBC else math.sqrt(2 * v0 / ga["KH"][0])
    scales = {"dq_rel": np.full(2, 0.9 * math.sqrt(2 * H / 11.0)), "dq": np.full(2, math.sqrt(2 * H / 0.0025)),
              "es": v0 / ga["Gamma"], "dtheta": np.sqrt(2 * v0 / J), "ep": np.sqrt(2 * v0 / ga["Kp"])}
    peak, _, kept = sampled_search(ctx, v0, scales)
    assert kept > 100
    assert np.all(peak <= bound), (peak, bound)
    assert np.all(terms["Km theta'"] == pytest.approx(ga["Km"] * np.sqrt(2 * v0 / J), rel=1e-12))
