"""Friction (issue 10): the robot-file fields, the Stribeck option's dissipation, and a
linearisation that does not count the Coulomb smoothing as damping."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from docs_figures import page, printed_tolerance, quoted
from scipy.optimize import minimize_scalar

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.model import build_model, rk4_hold
from fjr_symbolic.robot import FrictionModel, FrictionSpec, RobotDescription, builtin_robot_path, load_robot
from fjr_symbolic.sim.modes import law_modes

QD = (0.6, 0.5)
BUILTIN = builtin_robot_path().read_text()
WIDTH_LINE = "coulomb_width = 0.01   # [rad/s], the default\n"


def _with_friction(robot: RobotDescription, **changes: object) -> RobotDescription:
    return dataclasses.replace(robot, friction=dataclasses.replace(robot.friction, **changes))


def test_robot_file_fields(tmp_path):
    path = tmp_path / "r.toml"
    assert WIDTH_LINE in BUILTIN
    path.write_text('coulomb_width = 0.1\nfriction_model = "stribeck"\nbreakaway_ratio = 2.0\n'
                    + BUILTIN.replace(WIDTH_LINE, ""))
    robot = load_robot(path)
    assert robot.friction == FrictionSpec(FrictionModel.STRIBECK, 0.1, 2.0, 0.05)
    assert build_model(robot).coulomb_width == 0.1
    assert load_robot(None).friction.coulomb_width == 0.01  # default


@pytest.mark.parametrize("line, field", [("coulomb_width = 0.0", "coulomb_width"),
                                          ("coulomb_width = -1.0", "coulomb_width"),
                                          ('coulomb_width = "wide"', "coulomb_width"),
                                          ('friction_model = "lugre"', "friction_model"),
                                          ("breakaway_ratio = 0.5", "breakaway_ratio"),
                                          ("stribeck_velocity = 0", "stribeck_velocity")])
def test_bad_friction_fields(tmp_path, line, field):
    path = tmp_path / "r.toml"
    path.write_text(line + "\n" + BUILTIN.replace(WIDTH_LINE, ""))
    with pytest.raises(FJRInputError) as err:
        load_robot(path)
    assert err.value.field == field and str(path) in str(err.value)


def test_stribeck_breakaway_and_pointwise_dissipation(robot2):
    robot = _with_friction(robot2, model=FrictionModel.STRIBECK, breakaway_ratio=2.0, stribeck_velocity=0.05)
    m = build_model(robot)
    f = ca.Function("f", [m.dq], [m.tau_fl])
    fc, b = robot.vector("link_coulomb")[0], robot.vector("link_viscous")[0]
    # independent: the formula written in numpy
    v = np.linspace(-3, 3, 6001)
    expect = b * v + fc * (1 + np.exp(-(v / 0.05) ** 2)) * np.tanh(v / 0.01)
    got = np.array([float(f(np.array([x, 0.0]))[0]) for x in v])
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-15)
    assert np.all(v * got >= 0)
    near = np.abs(v) < 0.2
    assert 1.7 * fc < got[near].max() < 2 * fc + 0.2 * b  # breakaway near rest, close to F_s = 2 F_c
    assert got[-1] == pytest.approx(fc + 3 * b, rel=1e-9)  # F_c + b v far from rest


@pytest.mark.parametrize("model", list(FrictionModel))
def test_unforced_arm_loses_energy(robot2, model):
    """E = 1/2 dq^T M dq + 1/2 J dtheta^2 + U_g + U_c never rises along the unforced plant (1)."""
    robot = _with_friction(robot2, model=model, breakaway_ratio=3.0)
    m = build_model(robot)
    zero = ca.SX.zeros(m.n)
    rhs = ca.Function("rhs", [m.state], [m.rhs(zero)])
    energy = 0.5 * ca.dot(m.dq, ca.mtimes(m.M, m.dq)) + 0.5 * ca.dot(m.J * m.dtheta, m.dtheta) + m.U_t(m.q, m.theta)
    efn = ca.Function("E", [m.state], [energy])
    x_sym = ca.SX.sym("x", 4 * m.n)
    step = ca.Function("step", [x_sym], [rk4_hold(lambda x: rhs(x), x_sym, 1e-4, 10)])
    x = np.array([0.6, 0.5, 0.8, 0.2, 0.0, 0.0, 0.0, 0.0])
    e = [float(efn(x))]
    for _ in range(2000):  # 2 s
        x = np.array(step(x)).ravel()
        e.append(float(efn(x)))
    e = np.array(e)
    assert np.max(np.diff(e)) < 1e-9 * abs(e[0])
    assert e[-1] < e[0] - 0.05  # and it does dissipate


@pytest.mark.parametrize("law", ["egc", "pid", "pbc", "pbc_lse"])
def test_modes_do_not_depend_on_the_coulomb_width(robot2, gains2, law):
    """The issue's "Done when": modes agree within 1 % between w = 0.01 and w = 0.1 rad/s."""
    a = law_modes(_with_friction(robot2, coulomb_width=0.01), law, gains2.for_law(law), QD)
    b = law_modes(_with_friction(robot2, coulomb_width=0.1), law, gains2.for_law(law), QD)
    assert len(a) == len(b)
    for ma, mb in zip(a, b):
        assert mb.decay_rate == pytest.approx(ma.decay_rate, rel=1e-2, abs=1e-9)
        assert mb.damping == pytest.approx(ma.damping, rel=1e-2, abs=1e-9)
        assert mb.frequency == pytest.approx(ma.frequency, rel=1e-2, abs=1e-9)


def test_linear_link_mode_of_pbc_lse_is_light(robot2, gains2):
    """Without the Coulomb slope the link mode of PBC-LSE at the paper's gains is lightly damped
    (link viscous friction and the proxy only): the honest small-signal picture."""
    ms = law_modes(robot2, "pbc_lse", gains2.pbc_lse, QD)
    slow = ms[0]
    assert slow.dominant == "link" and slow.damping < 0.05 and slow.decay_rate < 0.5


def test_verify_proves_the_stribeck_model_dissipative(robot2):
    from fjr_symbolic.verify import verify
    rep = verify(_with_friction(robot2, model=FrictionModel.STRIBECK, breakaway_ratio=2.0), samples=500)
    rec = rep["friction_dissipative"]
    assert rec.passed and rec.method.value == "proof" and "stribeck" in rec.detail


def _stribeck_peak_by_hand(w: float, vs: float, rs: float) -> tuple[float, float]:
    """The formula written in numpy and maximised by scipy (independent of FrictionSpec.breakaway_peak)."""
    def level(v: float) -> float:
        return float((1 + (rs - 1) * np.exp(-(v / vs) ** 2)) * np.tanh(v / w))

    v = np.linspace(1e-6, 5 * (w + vs), 200_001)
    k = int(np.argmax([level(x) for x in v[::100]])) * 100
    best = minimize_scalar(lambda x: -level(x), bounds=(v[max(k - 100, 0)], v[min(k + 100, v.size - 1)]),
                           method="bounded", options={"xatol": 1e-12})
    return -best.fun, best.x


def test_stribeck_peak_is_below_the_breakaway_ratio_unless_w_is_small() -> None:
    """Issue 23: with the defaults the breakaway peak is 1.38 F_c at 0.022 rad/s, not r_s F_c = 1.5 F_c; the
    docs page states it (and the rule for w) and the test derives both from the friction formula."""
    spec = FrictionSpec(FrictionModel.STRIBECK)
    peak, at = spec.breakaway_peak()
    want_peak, want_at = _stribeck_peak_by_hand(spec.coulomb_width, spec.stribeck_velocity, spec.breakaway_ratio)
    assert peak == pytest.approx(want_peak, rel=1e-9) and at == pytest.approx(want_at, rel=1e-4)
    text = page("guide/robot-file.md")
    doc_peak, doc_at = quoted(text, r"the peak is (\d\.\d+) F_c"), quoted(text, r"F_c at (\d\.\d+) rad/s")
    assert peak == pytest.approx(float(doc_peak), abs=printed_tolerance(doc_peak))
    assert at == pytest.approx(float(doc_at), abs=printed_tolerance(doc_at))
    assert peak < 0.95 * spec.breakaway_ratio
    ratio = float(quoted(text, r"`w <= v_s / (\d+)` gives a peak within 1 %"))
    small = FrictionSpec(FrictionModel.STRIBECK, coulomb_width=spec.stribeck_velocity / ratio)
    assert small.breakaway_peak()[0] == pytest.approx(_stribeck_peak_by_hand(small.coulomb_width, 0.05, 1.5)[0], rel=1e-9)
    assert 0.99 * 1.5 < small.breakaway_peak()[0] < 1.5
    twice = FrictionSpec(FrictionModel.STRIBECK, coulomb_width=2 * spec.stribeck_velocity / ratio)
    assert twice.breakaway_peak()[0] < 0.99 * 1.5          # the rule is not loose by a factor of 2
    assert FrictionSpec().breakaway_peak() == (1.0, float("inf"))


def test_fjr_model_prints_the_stribeck_peak(tmp_path, capsys) -> None:
    path = tmp_path / "r.toml"
    path.write_text('friction_model = "stribeck"\n' + BUILTIN)
    assert main(["model", "--robot", str(path)]) == 0
    assert "breakaway peak 1.38 F_c at 0.0218 rad/s" in capsys.readouterr().out
