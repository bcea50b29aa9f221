"""The identification core: regressor linearity, base parameters, consistency, the written file, bad input."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import casadi as ca
import numpy as np
import pytest
from identify_helpers import excitation_log

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.identify import (
    Bound,
    IdentifyOptions,
    base_parameters,
    build_regressor,
    estimate_derivatives,
    identify,
    linearity_residual,
    lumped_parameters,
    read_log,
    robot_from_lumped,
)
from fjr_symbolic.identify.estimate import condition_number, nrmse, stack
from fjr_symbolic.identify.regressor import random_states
from fjr_symbolic.identify.report import report_data
from fjr_symbolic.identify.robot_file import robot_toml
from fjr_symbolic.robot import SensorSpec, parse_robot


@pytest.fixture(scope="module")
def arm2(robot2):
    """The built-in 2-joint robot with the issue's encoders."""
    return dataclasses.replace(robot2, sensors=SensorSpec((1_600_000,) * 2, (65536,) * 2))


@pytest.fixture(scope="module")
def log2(arm2, tmp_path_factory):
    """A 30 s excitation log of ``arm2`` (unoptimised Fourier start: fast)."""
    return excitation_log(arm2, arm2, tmp_path_factory.mktemp("log") / "fit.csv", seed=0, max_iter=0)


@pytest.fixture(scope="module")
def result2(arm2, log2):
    return identify(arm2, [log2])


# ------------------------------------------------------------------ regressor and base parameters
def test_regressor_is_linear_in_the_lumped_parameters(any_robot):
    assert linearity_residual(build_regressor(any_robot)) < 1e-12


def test_linearity_check_catches_a_nonlinear_model(robot2):
    reg = build_regressor(robot2)
    inputs = {name: reg.residual.sx_in(i) for i, name in enumerate(reg.residual.name_in())}
    e = reg.residual.call(inputs)["e"]
    broken = named_function("fjr_residual", inputs, {"e": e + inputs["pi"][0] ** 2})  # m_1 enters squared
    assert linearity_residual(dataclasses.replace(reg, residual=broken)) > 1e-3


def test_regressor_reproduces_the_models_torques(robot3, rng):
    """Y pi equals M q'' + C q' + g + friction - K phi and J theta'' + ... from build_model of the same robot."""
    from fjr_symbolic.model import build_model

    reg = build_regressor(robot3)
    model = build_model(robot3)
    ddq, ddth = ca.SX.sym("ddq", 3), ca.SX.sym("ddth", 3)
    link = ca.mtimes(model.M, ddq) + ca.mtimes(model.C, model.dq) + model.g + model.tau_fl - model.tau_c(model.phi)
    motor = model.J * ddth + model.tau_fm + model.tau_c(model.phi)
    f = ca.Function("e", [model.q, model.dq, ddq, model.theta, model.dtheta, ddth], [ca.vertcat(link, motor)])
    states = random_states(3, 10, rng)
    Y = reg.evaluate(*states)
    pi = lumped_parameters(robot3)
    for k in range(10):
        expected = np.array(f(*(s[:, k] for s in states))).ravel()
        np.testing.assert_allclose(Y[k] @ pi, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("fixture", "r"), [("robot2", 16), ("robot3", 24)])
def test_base_parameters_of_a_planar_chain(request, fixture, r, rng):
    robot = request.getfixturevalue(fixture)
    reg = build_regressor(robot)
    base = base_parameters(reg)
    assert base.r == r
    assert [reg.names[j] for j in base.zero] == ["link_mass_1"]
    # textbook lumping: h_1 + l_1 (m_2 + ...), Izz_1 + l_1^2 (m_2 + ...)
    l1 = robot.joints[0].link_length
    row_h1 = base.independent.index(reg.names.index("link_first_moment_1"))
    row_i1 = base.independent.index(reg.names.index("link_joint_inertia_1"))
    m2 = reg.names.index("link_mass_2")
    assert base.E[row_h1, m2] == pytest.approx(l1, rel=1e-9)
    assert base.E[row_i1, m2] == pytest.approx(l1 ** 2, rel=1e-9)
    # Y pi = Y_b beta for any pi at fresh random states
    Y = reg.evaluate(*random_states(robot.n, 40, rng)).reshape(-1, reg.p)
    pi = rng.uniform(0.1, 2.0, reg.p)
    np.testing.assert_allclose(Y @ pi, Y[:, list(base.independent)] @ base.beta(pi), rtol=1e-10, atol=1e-10)
    assert "link_mass_2" in base.not_separately_identifiable()
    assert "stiffness_1" not in base.not_separately_identifiable()


def test_condition_number_of_normalised_columns():
    assert condition_number(np.eye(3) * np.array([1.0, 1e4, 1e-4])) == pytest.approx(1.0)
    assert condition_number(np.column_stack([np.ones(4), np.zeros(4)])) == np.inf


# ------------------------------------------------------------------ the identified robot file
def test_identified_file_is_valid_and_reproduces_the_base_parameters(result2, tmp_path):
    text = robot_toml(result2.robot, "test")
    path = tmp_path / "arm.toml"
    path.write_text(text)
    reloaded = parse_robot(tomllib.loads(text), str(path))  # validation, A1 included
    assert reloaded.a1_margin() > 0
    np.testing.assert_allclose(result2.base.beta(lumped_parameters(reloaded)), result2.beta, rtol=1e-12, atol=0)


def test_identification_recovers_the_robot(result2, arm2):
    beta_true = result2.base.beta(lumped_parameters(arm2))
    rel = np.abs(result2.beta - beta_true) / np.abs(beta_true)
    assert rel.max() < 0.05, dict(zip(result2.base.descriptions(), np.round(100 * rel, 2)))
    # the stated standard errors are of the size of the actual errors: the median |error| / SE is
    # 0.86 on this log (0.67 for exact SEs and Gaussian errors); SEs inflated by the square of the
    # bandwidth factor (11.3 here) give 0.26, SEs half the size 1.7
    z = np.abs(result2.beta_wls - beta_true) / result2.beta_se
    assert 0.4 < np.median(z) < 2.0, np.median(z)


def test_the_estimate_is_the_weighted_least_squares_of_the_docstring(result2, arm2, log2):
    """beta_wls against the estimator transcribed from the module docstring: an ordinary LS fit, each of
    the 2 n equations' residual RMS sigma_e, then LS with every row of equation e divided by sigma_e."""
    reg = build_regressor(arm2)
    data = stack(reg, [estimate_derivatives(log2, IdentifyOptions().cutoff, IdentifyOptions().snr_db)])
    Yb = data.Y[:, :, list(result2.base.independent)]
    N, rows, r = Yb.shape
    beta_ols = np.linalg.lstsq(Yb.reshape(-1, r), data.b.reshape(-1), rcond=None)[0]
    sigma = np.sqrt(np.mean((Yb @ beta_ols - data.b) ** 2, axis=0))
    np.testing.assert_allclose(result2.sigma, sigma, rtol=1e-9, atol=0)
    beta_wls = np.linalg.lstsq((Yb / sigma[:, None]).reshape(-1, r), (data.b / sigma).reshape(-1), rcond=None)[0]
    np.testing.assert_allclose(result2.beta_wls, beta_wls, rtol=1e-7, atol=1e-12 * np.abs(beta_wls).max())
    # the weighting matters on this log (measured: sigma_e spread 16.8, the unweighted estimate 2.8e-3
    # away), so the comparison above tells the two apart
    assert np.max(np.abs(beta_ols - beta_wls) / np.abs(beta_wls)) > 1e-3
    assert sigma.max() / sigma.min() > 8


def test_unidentifiable_parameters_come_from_the_prior(result2, arm2):
    """m_1 never enters (1): it is kept at the prior's value (the nearest point of the null space)."""
    j = result2.base.names.index("link_mass_1")
    assert result2.pi[j] == pytest.approx(arm2.joints[0].link_mass, rel=1e-4)


def test_report_lists_standard_errors_and_identifiability(result2):
    data = report_data(result2)
    assert len(data["base_parameters"]) == 16
    assert all(bp["standard_error"] > 0 for bp in data["base_parameters"])
    assert data["unidentifiable"] == ["link_mass_1"]
    assert "link_mass_2" in data["not_separately_identifiable"]
    stiff = next(p for p in data["parameters"] if p["name"] == "stiffness_1")
    assert stiff["identifiable"] and stiff["standard_error"] > 0


def test_consistency_constraints_hold(result2):
    r = result2.robot
    for j in r.joints:
        assert j.link_mass > 0 and j.link_inertia > 0 and 0 <= j.link_com <= j.link_length


def test_user_bound_is_respected(arm2, log2):
    res = identify(arm2, [log2], IdentifyOptions(bounds=(Bound("link_mass_2", 0.5, 0.6),)))
    assert 0.5 - 1e-7 <= res.robot.joints[1].link_mass <= 0.6 + 1e-7


def test_infeasible_bounds_name_the_bound(arm2, log2):
    bounds = (Bound("link_mass_2", 0.01, 0.02), Bound("link_first_moment_2", 1.0, 2.0))  # com beyond the link
    with pytest.raises(FJRInputError, match=r"bound link_mass_2 .*infeasible"):
        identify(arm2, [log2], IdentifyOptions(bounds=bounds))


def test_robot_from_lumped_refuses_an_inconsistent_vector(arm2):
    pi = lumped_parameters(arm2)
    pi[arm2.n * 2] = 0.5 * pi[arm2.n] ** 2 / pi[0]  # Izz_1 below h_1^2 / m_1: negative inertia about the com
    with pytest.raises(FJRInputError, match="link_inertia"):
        robot_from_lumped(arm2, pi)


# ------------------------------------------------------------------ bad input
def _write(tmp_path, name, header, rows):
    path = tmp_path / name
    path.write_text(header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")
    return path


GOOD = "t,q_1,q_2,theta_1,theta_2,tau_1,tau_2"


def _rows(N=50, dt=1e-3):
    return [[k * dt, 0.1, 0.2, 0.1, 0.2, 0.0, 0.0] for k in range(N)]


@pytest.mark.parametrize(("header", "field"), [
    ("t,q_1,q_2,theta_1,tau_1,tau_2", "theta_2"),          # missing column
    ("t,q_1,q_2,theta_1,theta_two,tau_1,tau_2", "theta_two"),  # misnamed column
    ("time,q_1,q_2,theta_1,theta_2,tau_1,tau_2", "time"),    # misnamed time
])
def test_bad_columns(tmp_path, header, field):
    rows = [r[:len(header.split(","))] for r in _rows()]
    with pytest.raises(FJRInputError, match=rf"bad\.csv: {field}: "):
        read_log(_write(tmp_path, "bad.csv", header, rows), 2)


def test_joint_count_disagrees(tmp_path):
    with pytest.raises(FJRInputError, match=r"the log has 2 joints, the prior robot 3"):
        read_log(_write(tmp_path, "bad.csv", GOOD, _rows()), 3)


def test_nan_is_refused_naming_the_column(tmp_path):
    rows = _rows()
    rows[7][3] = float("nan")
    with pytest.raises(FJRInputError, match=r"theta_1: non-finite value .* data row 8 \(line 9\)"):
        read_log(_write(tmp_path, "bad.csv", GOOD, rows), 2)


def test_non_increasing_time(tmp_path):
    rows = _rows()
    rows[10][0] = rows[9][0]
    with pytest.raises(FJRInputError, match=r"t: time must increase"):
        read_log(_write(tmp_path, "bad.csv", GOOD, rows), 2)


def test_uneven_time(tmp_path):
    rows = _rows()
    for r in rows[20:]:
        r[0] += 0.0004
    with pytest.raises(FJRInputError, match=r"t: unevenly spaced"):
        read_log(_write(tmp_path, "bad.csv", GOOD, rows), 2)


def test_fewer_samples_than_parameters(tmp_path, arm2):
    log = read_log(_write(tmp_path, "short.csv", GOOD, _rows(10)), 2)
    with pytest.raises(FJRInputError, match=r"short\.csv: t: 10 samples are fewer than the 16 parameters"):
        identify(arm2, [log])


def test_log_of_a_resting_arm_is_refused(tmp_path, arm2):
    log = read_log(_write(tmp_path, "still.csv", GOOD, _rows(6000)), 2)
    with pytest.raises(FJRInputError, match="cannot be identified"):
        identify(arm2, [log], IdentifyOptions(cutoff=5.0))


def test_joint_without_excitation_is_refused_naming_its_parameters(arm2, tmp_path):
    """Joint 2's motor held at 0 by its PD: its drive parameters cannot be identified."""
    from fjr_symbolic.identify import design_excitation, reference
    from fjr_symbolic.sim.excitation import rehearse

    reg = build_regressor(arm2)
    design = design_excitation(arm2, reg, base_parameters(reg), max_iter=0, seed=0)
    t, ref = reference(design.series, reg, arm2, 30.0, 1e-3)
    ref[1] = 0.0
    run = rehearse(arm2, t, ref, torque_noise=0.005, seed=3)
    header, table = run.log_table()
    path = tmp_path / "joint2_still.csv"
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
    with pytest.raises(FJRInputError) as info:
        identify(arm2, [read_log(path, 2)], regressor=reg)
    msg = str(info.value)
    assert "joint2_still.csv" in msg and "cannot be identified" in msg
    named = [p.strip() for p in info.value.field.split(",")]
    assert named and all(p.endswith("_2") for p in named), named
    assert "motor_inertia_2" in named or "motor_coulomb_2" in named or "motor_viscous_2" in named


def test_logged_velocities_are_used(tmp_path):
    header = "t,q_1,q_2,theta_1,theta_2,dq_1,dq_2,dtheta_1,dtheta_2,tau_1,tau_2"
    rows = [[k * 1e-3, 0.1, 0.2, 0.1, 0.2, 0.5, 0.6, 0.7, 0.8, 0.0, 0.0] for k in range(50)]
    log = read_log(_write(tmp_path, "vel.csv", header, rows), 2)
    np.testing.assert_array_equal(log.dtheta[:, 0], [0.7, 0.8])
    with pytest.raises(FJRInputError, match="dtheta_2: missing column"):
        read_log(_write(tmp_path, "vel2.csv", header.replace(",dtheta_2", ""), [r[:8] + r[9:] for r in rows]), 2)


@pytest.mark.parametrize(("kwargs", "field"), [({"kp": (1.0, 0.0), "kd": (1.0, 1.0)}, "kp"),
                                               ({"kp": (1.0, 1.0), "kd": (1.0, -1.0)}, "kd"),
                                               ({"kp": (1.0,), "kd": (1.0, 1.0)}, "kd")])
def test_pd_gains_are_validated(kwargs, field):
    from fjr_symbolic.sim.excitation import PDGains

    with pytest.raises(FJRInputError, match=rf"<api>: {field}: "):
        PDGains(**kwargs)


def test_excitation_respects_the_limits(arm2):
    from fjr_symbolic.identify import ExcitationLimits, design_excitation

    reg = build_regressor(arm2)
    limits = ExcitationLimits(q_max=0.5, dq_max=0.8, torque_fraction=0.5)
    d = design_excitation(arm2, reg, base_parameters(reg), limits=limits, max_iter=3)
    assert np.all(d.max_q <= 0.5 + 1e-9) and np.all(d.max_dq <= 0.8 + 1e-9)
    assert np.all(d.max_tau <= 0.5 * arm2.vector("torque_limit") + 1e-9)
    assert d.condition <= d.initial_condition
    q, dq, ddq = d.series.evaluate(np.array([0.0, d.series.period]))
    np.testing.assert_allclose(np.c_[q, dq, ddq], 0.0, atol=1e-12)  # every period starts and ends at rest


def test_robot_file_fields_not_identifiable(result2):
    from fjr_symbolic.identify.report import file_fields_not_identifiable

    # no link mass enters (1) on its own, so no link's com or inertia about the com is fixed either
    assert set(file_fields_not_identifiable(result2)) == {f"joint[{k}].{f}" for k in (1, 2)
                                                         for f in ("link_mass", "link_com", "link_inertia")}


def test_constraints_correct_an_inconsistent_estimate(arm2):
    """An unconstrained estimate with negative motor friction and a negative link-2 inertia (not a body)
    comes back consistent: the friction on its bound, the inertia positive, the other base parameters kept."""
    from fjr_symbolic.identify.consistency import constrained_fit

    reg = build_regressor(arm2)
    base = base_parameters(reg)
    pi_true = lumped_parameters(arm2)
    beta_bad = base.beta(pi_true)
    rows = {reg.names[j]: k for k, j in enumerate(base.independent)}
    beta_bad[rows["motor_viscous_1"]] = -0.05
    beta_bad[rows["link_joint_inertia_2"]] = -1e-3
    pi = constrained_fit(np.eye(base.r), beta_bad, base.E, arm2, reg)
    beta = base.beta(pi)
    assert -1e-9 <= beta[rows["motor_viscous_1"]] < 1e-5  # on its bound, to the solver tolerance
    assert beta[rows["link_joint_inertia_2"]] > 0
    robot_from_lumped(arm2, pi)  # a valid robot: positive inertias about the centres of mass, A1
    keep = [k for name, k in rows.items() if name.startswith(("stiffness", "motor_inertia", "link_coulomb"))]
    np.testing.assert_allclose(beta[keep], beta_bad[keep], rtol=1e-3)  # interior-point tolerance


def test_several_logs_are_stacked(arm2, log2, result2):
    """The same log given twice is the same least-squares problem: the same estimate, same fit."""
    twice = identify(arm2, [log2, log2])
    assert twice.samples == 2 * result2.samples
    np.testing.assert_allclose(twice.beta_wls, result2.beta_wls, rtol=1e-9)
    np.testing.assert_allclose(twice.beta, result2.beta, rtol=1e-4)
    assert len(twice.fit_traces) == 2


def test_planar_file_keeps_the_prior_and_records_the_identification(arm2, result2, log2, tmp_path):
    """The planar robot file: [sensors] whole, the friction law, the [identification] table and the marks."""
    import hashlib

    from fjr_symbolic.identify.robot_file import identified_files
    from fjr_symbolic.robot import FrictionSpec, load_robot

    prior = dataclasses.replace(arm2, sensors=dataclasses.replace(arm2.sensors, velocity_filter=0.003),
                                friction=FrictionSpec(model="stribeck", coulomb_width=0.02, breakaway_ratio=1.3,
                                                      stribeck_velocity=0.1))
    robot = dataclasses.replace(result2.robot, sensors=prior.sensors, friction=prior.friction)
    result = dataclasses.replace(result2, prior=prior, robot=robot)
    ((path, text),) = identified_files(result, tmp_path / "arm.toml")
    path.write_text(text)
    reloaded = load_robot(path)
    assert reloaded.sensors == prior.sensors and reloaded.friction == prior.friction
    doc = tomllib.loads(text)
    (log,) = doc["identification"]["log"]
    assert log["sha256"] == hashlib.sha256(open(log2.source, "rb").read()).hexdigest() and log["use"] == "fit"
    marks = doc["identification"]["marks"]
    assert marks["joint[1].link_mass"] == "not separately identifiable"
    assert marks["joint[2].link_length"] == "prior" and marks["joint[2].stiffness"] == "identified"
    assert marks["sensors"] == "prior" and marks["gravity"] == "prior"


def test_nrmse_by_hand():
    """Per joint rms(error) / rms(measured): joint 1 errors 0.5, -1.5, 0.5, -1.5 on |measured| 1 ->
    sqrt(1.25); joint 2 errors 1 on 2 -> 0.5."""
    measured = np.array([[1.0, -1.0, 1.0, -1.0], [2.0, 2.0, 2.0, 2.0]])
    predicted = np.array([[0.5, 0.5, 0.5, 0.5], [1.0, 1.0, 1.0, 1.0]])
    np.testing.assert_allclose(nrmse(measured, predicted), [math.sqrt(1.25), 0.5], rtol=1e-12, atol=0)


def test_stack_spans_and_bandwidth_ratio(arm2, log2):
    """Three logs stack one after the other; the standard-error inflation is fs_kept / (2 f_c): at
    f_c = 20 Hz the 1 kHz log keeps every floor(1000 / 400) = 2nd sample, 500 / 40 = 12.5; at 300 Hz
    it keeps all, 1000 / 600 = 1.67 (not clamped: only a ratio below 1 is)."""
    reg = build_regressor(arm2)
    d = estimate_derivatives(log2, 20.0)
    one, three = stack(reg, [d]), stack(reg, [d, d, d])
    N = one.Y.shape[0]
    assert three.spans == ((log2.source, 0, N), (log2.source, N, 2 * N), (log2.source, 2 * N, 3 * N))
    assert three.Y.shape[0] == 3 * N
    assert one.bandwidth_ratio == pytest.approx(12.5, rel=1e-12)
    assert stack(reg, [estimate_derivatives(log2, 300.0)]).bandwidth_ratio == pytest.approx(1000 / 600, rel=1e-12)
