"""Identification of URDF chains: the regressor against adam's model, base parameters, consistency in 3-D,
the identified URDF and robot file, excitation within URDF limits, bad input.

Developed on ``tests/data/identify_urdf/dev_yse`` (a yaw-shoulder-elbow arm) and the SO-100 of
example-robot-data; the held-out arms are in test_identify_urdf_accuracy.py.
"""

from __future__ import annotations

import dataclasses
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from identify_helpers import DATA_URDF, excitation_log, pinocchio_model_errors
from urdf_helpers import write_panda_robot, write_so100_prior, write_so100_robot

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.identify import (
    IdentifyOptions,
    base_parameters,
    build_regressor,
    design_excitation,
    excitation_bounds,
    identify,
    lumped_parameters,
    read_log,
    reference,
    regressor_residual,
    robot_from_lumped,
)
from fjr_symbolic.identify.consistency import constrained_fit, pseudo_inertia
from fjr_symbolic.identify.regressor import random_states
from fjr_symbolic.identify.robot_file import Mark, check_files, field_marks, identified_files
from fjr_symbolic.identify.urdf_file import chain_bodies, relocate_files
from fjr_symbolic.identify.urdf_regressor import body_columns
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import UrdfRobotDescription, load_robot
from fjr_symbolic.sim.excitation import rehearse, static_equilibrium


@pytest.fixture(scope="module")
def yse():
    """(true, prior) of the development arm."""
    return load_robot(DATA_URDF / "dev_yse.toml"), load_robot(DATA_URDF / "dev_yse_prior.toml")


@pytest.fixture(scope="module")
def yse_reg(yse):
    return build_regressor(yse[1])


@pytest.fixture(scope="module")
def yse_log(yse, yse_reg, tmp_path_factory):
    """A 30 s log of the development arm: excitation designed on the prior (2 SLSQP iterations), the issue's
    encoders, 0.5 % torque noise, no velocities."""
    true, prior = yse
    return excitation_log(prior, true, tmp_path_factory.mktemp("yse") / "fit.csv", seed=1, max_iter=2,
                          regressor=yse_reg)


@pytest.fixture(scope="module")
def yse_result(yse, yse_reg, yse_log):
    return identify(yse[1], [yse_log], regressor=yse_reg)


@pytest.fixture(scope="module")
def so100(tmp_path_factory):
    """(true, prior) of the SO-100's first 3 joints (the prior's inertials 0.7-1.4 times off)."""
    folder = tmp_path_factory.mktemp("so100")
    return load_robot(write_so100_robot(folder, joints=3, sensors=True)), load_robot(write_so100_prior(folder))


# ------------------------------------------------------------------ the regressor
@pytest.mark.parametrize("which", ["dev_yse", "so100", "panda"])
def test_regressor_reproduces_the_urdf_models_inverse_dynamics(which, tmp_path):
    """Y pi (Pinocchio's link regressor + the drive columns) equals (1) of adam's model of the same robot."""
    robot = {"dev_yse": lambda: load_robot(DATA_URDF / "dev_yse.toml"),
             "so100": lambda: load_robot(write_so100_robot(tmp_path, joints=3)),
             "panda": lambda: load_robot(write_panda_robot(tmp_path))}[which]()
    residual = regressor_residual(build_regressor(robot), robot, samples=40, seed=3)
    print(f"{which}: regressor vs adam's model {residual:.2g}")
    assert residual < 1e-10


def test_regressor_check_catches_a_wrong_regressor(yse):
    """Negative test: a regressor built with gravity 1 % off, or with two bodies' columns swapped, is caught."""
    true, _ = yse
    heavier = dataclasses.replace(true, gravity_vector=(0.0, 0.0, -9.81 * 1.01))
    assert regressor_residual(build_regressor(heavier), true, samples=20) > 1e-3
    reg = build_regressor(true)

    class Swapped:
        """The regressor with the columns of bodies 2 and 3 exchanged."""

        def evaluate(self, *states):
            Y = reg.evaluate(*states)
            a, b = body_columns(3, 1), body_columns(3, 2)
            Y[:, :, a + b] = Y[:, :, b + a]
            return Y

    assert regressor_residual(Swapped(), true, samples=20) > 1e-3


def test_potential_coefficients_give_the_models_a1_bound(yse_reg, yse):
    """B = sum_a |d_a| |a| |a|^T from Pinocchio's potential regressor: lambda_max(B) is the model's trig bound."""
    D, A = yse_reg.potential_coefficients()
    for robot in yse:
        d = np.abs(D @ lumped_parameters(robot))
        bound = np.linalg.eigvalsh((np.abs(A) * d) @ np.abs(A).T)[-1]
        assert bound == pytest.approx(build_model(robot).jg_bound, rel=1e-9)


# ------------------------------------------------------------------ base parameters
def test_base_parameters_of_a_yaw_shoulder_elbow_arm(yse_reg, rng):
    base = base_parameters(yse_reg)
    names = yse_reg.names
    # the first link turns about the vertical: only its inertia about that axis (z of its frame) enters (1)
    assert {names[j] for j in base.zero} == {f"{k}_1" for k in ("link_mass", "link_mx", "link_my", "link_mz",
                                                                  "link_ixx", "link_ixy", "link_iyy", "link_ixz",
                                                                  "link_iyz")}
    assert base.r == 33 and base.neglected < 1e-12
    # every drive parameter is a base parameter on its own, no link mass is
    sep = base.not_separately_identifiable()
    assert not [s for s in sep if not s.startswith("link_")]
    assert {f"link_mass_{k}" for k in (1, 2, 3)} <= set(sep)
    Y = yse_reg.evaluate(*random_states(3, 40, rng)).reshape(-1, yse_reg.p)
    pi = rng.uniform(-1.0, 1.0, yse_reg.p) * yse_reg.scale
    np.testing.assert_allclose(Y @ pi, Y[:, list(base.independent)] @ base.beta(pi), rtol=0,
                               atol=1e-10 * np.abs(Y @ pi).max())


def test_rounded_geometry_is_treated_as_exact(so100):
    """The SO-100's URDF writes pi/2 as 1.57079: the shoulder's centre-of-mass offsets then move the torques
    by 1e-7 of the largest contribution; the pivoted QR's tolerance (1e-5) drops them instead of making
    badly conditioned base parameters of them, and no spurious coefficient ties a drive parameter to them."""
    _, prior = so100
    reg = build_regressor(prior)
    base = base_parameters(reg)
    assert {"link_mx_1", "link_mz_1"} <= {reg.names[j] for j in base.zero}
    assert 1e-8 < base.neglected < 1e-6
    drives = [k for k, row in enumerate(base.E) if reg.names[base.independent[k]].startswith(("stiffness", "motor"))]
    assert all(np.count_nonzero(base.E[k]) == 1 for k in drives)
    strict = base_parameters(reg, rank_tol=1e-9)   # without the tolerance the rounding becomes parameters
    assert strict.r > base.r


# ------------------------------------------------------------------ physical consistency in 3-D
def test_constrained_fit_makes_an_inconsistent_estimate_a_body(yse, yse_reg):
    """An unconstrained estimate whose body 3 has a negative inertia about a joint axis and whose springs are
    below the A1 bound comes back with every pseudo-inertia positive definite and A1 holding."""
    true, prior = yse
    base = base_parameters(yse_reg)
    pi_true = lumped_parameters(true)
    beta_bad = base.beta(pi_true)
    rows = {yse_reg.names[j]: k for k, j in enumerate(base.independent)}
    beta_bad[rows["link_iyy_3"]] = -0.5 * abs(beta_bad[rows["link_iyy_3"]])
    zeta = build_model(true).jg_bound
    for i in (1, 2, 3):
        beta_bad[rows[f"stiffness_{i}"]] = 0.5 * zeta
    pi = constrained_fit(np.eye(base.r), beta_bad, base.E, prior, yse_reg)
    for k in range(3):
        assert np.linalg.eigvalsh(pseudo_inertia(pi[body_columns(3, k)]).value)[0] > 0
    robot = robot_from_lumped(prior, pi)
    model = build_model(robot)   # M positive definite and A1 against the trigonometric bound
    assert robot.vector("stiffness").min() > model.jg_bound


def test_pseudo_inertia_test_is_the_physical_validity_of_an_inertial():
    """J(m, h, I) > 0 iff m > 0 and the inertia about the centre of mass obeys the triangle inequalities."""
    def params(m, c, Ic):
        Io = Ic + m * (c @ c * np.eye(3) - np.outer(c, c))   # about the frame origin
        return np.r_[m, m * c, Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]]
    c = np.array([0.1, -0.05, 0.2])
    ok = params(2.0, c, np.diag([0.02, 0.03, 0.04]))
    rod_violating = params(2.0, c, np.diag([0.01, 0.01, 0.03]))   # 0.01 + 0.01 < 0.03
    assert np.linalg.eigvalsh(pseudo_inertia(ok).value)[0] > 0
    assert np.linalg.eigvalsh(pseudo_inertia(rod_violating).value)[0] < 0


# ------------------------------------------------------------------ the identified files
def test_identified_files_reproduce_the_base_parameters_and_keep_the_geometry(yse, yse_result, tmp_path):
    true, prior = yse
    files = identified_files(yse_result, tmp_path / "arm.toml", prior_file=DATA_URDF / "dev_yse_prior.toml")
    assert [p.name for p, _ in files] == ["arm.urdf", "arm.toml"]
    assert check_files(yse_result, files) < 1e-10
    for path, text in files:
        path.write_text(text)
    arm = load_robot(tmp_path / "arm.toml")
    assert isinstance(arm, UrdfRobotDescription) and arm.urdf == (tmp_path / "arm.urdf").resolve()
    beta = yse_result.base.beta(lumped_parameters(arm))   # Pinocchio reading the written URDF
    np.testing.assert_allclose(beta, yse_result.beta, rtol=1e-10, atol=0)
    # everything but the inertials is the prior's URDF, element for element
    def strip(root):
        for link in root.findall("link"):
            for el in link.findall("inertial"):
                link.remove(el)
        return ET.tostring(root)
    assert strip(ET.parse(tmp_path / "arm.urdf").getroot()) == strip(ET.parse(prior.urdf).getroot())
    assert build_model(arm).jg_bound < arm.vector("stiffness").min()


def test_identified_file_records_provenance_marks_and_the_sensors(yse, yse_result, yse_log, tmp_path):
    _, prior = yse
    prior_with_filter = dataclasses.replace(prior, sensors=dataclasses.replace(prior.sensors, velocity_filter=0.002))
    result = dataclasses.replace(yse_result, prior=prior_with_filter,
                                 robot=dataclasses.replace(yse_result.robot, sensors=prior_with_filter.sensors))
    (_, urdf_text), (_, text) = identified_files(result, tmp_path / "arm.toml")
    doc = tomllib.loads(text)
    assert doc["sensors"] == {"motor_counts_per_rev": [1_600_000] * 3, "link_counts_per_rev": [65536] * 3,
                              "velocity_filter": 0.002}
    ident = doc["identification"]
    assert ident["base_parameters"] == 33 and ident["workbench_version"]
    (log,) = ident["log"]
    import hashlib
    assert log["sha256"] == hashlib.sha256(open(yse_log.source, "rb").read()).hexdigest()
    assert log["use"] == "fit" and 1 < log["cutoff_hz"] < 50 and max(log["nrmse"]) < 0.05
    marks = ident["marks"]
    assert marks["joint[2].stiffness"] == "identified" and marks["joint[2].torque_limit"] == "prior"
    assert marks["link.link2.inertia"] == "not separately identifiable" and marks["gravity"] == "prior"
    assert "  # identified" in text.split("[[joint]]")[1]


def test_marks_follow_the_base_parameters(yse_result):
    """A field is 'identified' exactly when all its lumped parameters are base parameters on their own."""
    marks = field_marks(yse_result)
    sep = yse_result.separately_identified()
    for key, mark in marks.items():
        if key.startswith("joint[") and not key.endswith("torque_limit"):
            k, kind = key[6:].split("].")
            assert (mark is Mark.IDENTIFIED) == (f"{kind}_{k}" in sep)


def test_rigidly_attached_links_are_lumped_into_the_chain_body(so100, tmp_path):
    """SO-100, 3 joints: wrist, gripper and jaw ride on the lower arm; their inertials move into it."""
    true, _ = so100
    bodies = chain_bodies(true)
    assert bodies[2].link == "lower_arm" and set(bodies[2].merged) == {"wrist", "gripper", "jaw"}
    pi = lumped_parameters(true)
    copy = robot_from_lumped(true, pi)
    text = copy.urdf_text
    root = ET.fromstring(text)
    links = {link.get("name"): link for link in root.findall("link")}
    assert all(links[name].find("inertial") is None for name in ("wrist", "gripper", "jaw"))
    assert "lumped into link 'lower_arm'" in text
    np.testing.assert_allclose(lumped_parameters(copy), pi, rtol=1e-12, atol=1e-15)
    assert max(pinocchio_model_errors(copy, true, samples=20)) < 1e-12


def test_relative_mesh_files_follow_the_copy(tmp_path):
    text = ('<robot name="r"><link name="a"><visual><geometry><mesh filename="meshes/a.stl"/></geometry>'
            '</visual><visual><geometry><mesh filename="package://pkg/b.stl"/></geometry></visual></link></robot>')
    (tmp_path / "src").mkdir()
    (tmp_path / "out").mkdir()
    moved = relocate_files(text, tmp_path / "src", tmp_path / "out")
    assert 'filename="../src/meshes/a.stl"' in moved and 'filename="package://pkg/b.stl"' in moved
    assert relocate_files(text, tmp_path / "src", tmp_path / "src") == text


def test_robot_loaders_accept_and_ignore_an_identification_table(tmp_path):
    planar = tmp_path / "p.toml"
    src = (DATA_URDF.parent / "identify" / "heldout_2dof.toml").read_text()
    planar.write_text(src + '\n[identification]\nworkbench_version = "x"\n[identification.marks]\n"g" = "prior"\n')
    assert load_robot(planar) == load_robot(DATA_URDF.parent / "identify" / "heldout_2dof.toml")
    urdf = (DATA_URDF / "dev_yse.toml").read_text().replace('urdf = "dev_yse.urdf"',
                                                            f'urdf = "{DATA_URDF / "dev_yse.urdf"}"')
    (tmp_path / "u.toml").write_text(urdf + '\n[identification]\nbase_parameters = 3\n')
    assert load_robot(tmp_path / "u.toml").digest == load_robot(DATA_URDF / "dev_yse.toml").digest
    (tmp_path / "v.toml").write_text(urdf + '\n[identifcation]\n')
    with pytest.raises(FJRInputError, match="identifcation: unknown field"):
        load_robot(tmp_path / "v.toml")


# ------------------------------------------------------------------ excitation and rehearsal
def test_excitation_within_the_urdf_limits(so100):
    """SO-100: shoulder_lift in [0, 3.5], elbow_flex in [-3.14158, 0], 1 rad/s: the periods start and end at
    rest in the middle of those ranges and stay inside, joint 1 about 0."""
    _, prior = so100
    bounds = excitation_bounds(prior)
    np.testing.assert_allclose(bounds.center, [0.0, 1.75, -1.57079], atol=1e-9)
    np.testing.assert_allclose(bounds.dq_max, 1.0, rtol=1e-12)             # the URDF's velocity, below 2 rad/s
    np.testing.assert_allclose(bounds.tau_max, 0.7 * 3.0, rtol=1e-12)      # the robot file's 3 Nm, below 35
    reg = build_regressor(prior)
    d = design_excitation(prior, reg, base_parameters(reg), max_iter=1, seed=0)
    assert np.all(d.q_range[:, 0] >= bounds.q_lower - 1e-9) and np.all(d.q_range[:, 1] <= bounds.q_upper + 1e-9)
    assert np.all(bounds.q_lower >= [-2.0, 0.0, -3.14158]) and np.all(bounds.q_upper <= [2.0, 3.5, 0.0])
    assert np.all(d.max_dq <= 1.0 + 1e-9) and np.all(d.max_tau <= 0.7 * 3.0 + 1e-9)
    q, dq, _ = d.series.evaluate(np.array([0.0, d.series.period]))
    np.testing.assert_allclose(q, np.c_[bounds.center, bounds.center], atol=1e-12)
    np.testing.assert_allclose(dq, 0.0, atol=1e-12)


def test_rehearsal_starts_in_static_equilibrium(so100):
    true, _ = so100
    theta = np.array([0.3, 1.5, -1.2])
    q = static_equilibrium(true, theta)
    model = build_model(true)
    import casadi as ca
    g = np.array(ca.Function("g", [model.q], [model.g])(q)).ravel()
    np.testing.assert_allclose(true.vector("stiffness") * (theta - q), g, rtol=0, atol=1e-12)
    assert np.abs(theta - q).max() > 1e-3   # gravity does deflect the springs here


# ------------------------------------------------------------------ bad input
def test_log_of_another_joint_count_is_refused(yse, tmp_path):
    header = "t,q_1,q_2,theta_1,theta_2,tau_1,tau_2"
    (tmp_path / "two.csv").write_text(header + "\n" + "\n".join(f"{k * 1e-3},0,0,0,0,0,0" for k in range(50)) + "\n")
    with pytest.raises(FJRInputError, match=r"two\.csv: q_2: the log has 2 joints, the prior robot 3"):
        read_log(tmp_path / "two.csv", yse[1].n)


def test_log_without_excitation_of_one_joint_names_its_parameters(yse, yse_reg, tmp_path):
    """Joint 3's motor held at its start by the PD: joint 3 is named, and the parameters its motion would
    separate (link 3's inertias from link 2's)."""
    true, prior = yse
    design = design_excitation(prior, yse_reg, base_parameters(yse_reg), max_iter=0, seed=0)
    t, ref = reference(design.series, yse_reg, prior, 30.0, 1e-3)
    ref[2] = ref[2, 0]
    run = rehearse(true, t, ref, torque_noise=0.005, seed=3)
    header, table = run.log_table()
    path = tmp_path / "joint3_still.csv"
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
    with pytest.raises(FJRInputError) as info:
        identify(prior, [read_log(path, 3)], regressor=yse_reg)
    msg = str(info.value)
    assert "joint3_still.csv" in msg and "cannot be identified" in msg and "of their joints, 3 moved least" in msg
    named = [p.strip() for p in info.value.field.split(",")]
    assert named and all(p.endswith(("_2", "_3")) for p in named) and any(p.endswith("_3") for p in named), named


def test_prior_whose_axis_contradicts_the_log_is_refused(yse, yse_log, tmp_path):
    """The prior's URDF with joint 2 turning about the vertical (the arm's turns about y): the link side of
    the fit fails, and the refusal names the joints, their axes and what those axes keep out of (1)."""
    _, prior = yse
    text = prior.urdf_source()
    old = text[text.index('<joint name="j2"'):]
    old = old[:old.index("</joint>")]
    (tmp_path / "wrong.urdf").write_text(text.replace(old, old.replace('<axis xyz="0.0 1.0 0.0"/>',
                                                                       '<axis xyz="0.0 0.0 1.0"/>')))
    toml = (DATA_URDF / "dev_yse_prior.toml").read_text().replace('urdf = "dev_yse_prior.urdf"', 'urdf = "wrong.urdf"')
    (tmp_path / "wrong.toml").write_text(toml)
    wrong = load_robot(tmp_path / "wrong.toml")
    with pytest.raises(FJRInputError) as info:
        identify(wrong, [yse_log])
    msg = str(info.value)
    assert "wrong.toml" in msg and "joint[2]" in info.value.field and "unexplained" in msg
    assert "(0, 0, 1)" in msg and "turning about the vertical" in msg and "link_mz_2" in msg


def test_fit_on_the_right_prior_explains_the_link_side(yse_result):
    """The check above cannot fire on a good fit: the link-side NRMSE is far below its 20 % limit."""
    (trace,) = yse_result.fit_traces
    assert np.all(trace.link_nrmse < 0.01)
    assert IdentifyOptions().max_link_nrmse == 0.2


def test_so100_identification_without_its_inertials(so100, tmp_path):
    """The SO-100's prior has inertials 0.7-1.4 times off: identified M and g within 2 % and 1 %."""
    true, prior = so100
    reg = build_regressor(prior)
    log = excitation_log(prior, true, tmp_path / "so.csv", seed=0, max_iter=2, regressor=reg)
    result = identify(prior, [log], regressor=reg)
    files = identified_files(result, tmp_path / "so.toml")
    for path, text in files:
        path.write_text(text)
    err_m, err_g = pinocchio_model_errors(load_robot(tmp_path / "so.toml"), true)
    assert err_m < 0.02 and err_g < 0.01, (err_m, err_g)


@pytest.mark.slow
def test_parallel_filtering_of_the_regressor_removes_the_filter_bias(yse, yse_reg, tmp_path):
    """Exact positions and torques (no encoders, no noise): the regressor of the motion filtered at the cut-off
    puts the small inertial base parameters far off (the filter does not commute with the products in (1)),
    the regressor of the wide-band motion filtered like the torque does not (fjr_symbolic/identify/log.py)."""
    from fjr_symbolic.identify import estimate_derivatives
    from fjr_symbolic.identify.estimate import filtered_regressor

    true, prior = yse
    base = base_parameters(yse_reg)
    design = design_excitation(prior, yse_reg, base, max_iter=2, seed=1)
    t, ref = reference(design.series, yse_reg, prior, 30.0, 1e-3)
    run = rehearse(dataclasses.replace(true, sensors=None), t, ref, seed=2)
    header, table = run.log_table()
    np.savetxt(tmp_path / "exact.csv", table, delimiter=",", header=header, comments="", fmt="%.17g")
    d = estimate_derivatives(read_log(tmp_path / "exact.csv", 3), cutoff=10.0)
    beta_true = base.beta(lumped_parameters(true))
    inertial = [k for k, j in enumerate(base.independent) if yse_reg.names[j].startswith("link_i")]

    def worst(Y):
        tau = d.tau[:, d.keep]
        A = Y[:, :, list(base.independent)].reshape(-1, base.r)
        beta, *_ = np.linalg.lstsq(A, np.concatenate([np.zeros_like(tau), tau]).T.reshape(-1), rcond=None)
        return float(np.max(np.abs(beta - beta_true)[inertial] / np.abs(beta_true)[inertial]))

    naive = worst(yse_reg.evaluate(*(x[:, d.keep] for x in d.states())))
    parallel = worst(filtered_regressor(yse_reg, d))
    print(f"worst inertial base parameter, exact positions, 10 Hz: filtered motion {100 * naive:.1f} %, "
          f"filtered columns {100 * parallel:.2f} %")
    assert naive > 0.2 and parallel < 0.01


def test_urdf_limit_that_is_not_a_range_is_refused(yse, tmp_path, capsys):
    """``fjr excitation`` reads each chain joint's <limit>: one whose lower bound is not below its upper bound
    is bad input (one line, exit 2, nothing written)."""
    from fjr_symbolic.cli import main

    _, prior = yse
    text = prior.urdf_source()
    j2 = text[text.index('<joint name="j2"'):]
    j2 = j2[:j2.index("</joint>")]
    lower = j2[j2.index('lower="'):].split('"')[1]
    upper = j2[j2.index('upper="'):].split('"')[1]
    swapped = j2.replace(f'lower="{lower}"', f'lower="{upper}"').replace(f'upper="{upper}"', f'upper="{lower}"')
    (tmp_path / "swapped.urdf").write_text(text.replace(j2, swapped))
    (tmp_path / "swapped.toml").write_text((DATA_URDF / "dev_yse_prior.toml").read_text().replace(
        'urdf = "dev_yse_prior.urdf"', 'urdf = "swapped.urdf"'))
    out = tmp_path / "ref.csv"
    assert main(["excitation", "--robot", str(tmp_path / "swapped.toml"), "--max-iter", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "swapped.toml: joint[2].name: URDF joint 'j2' has lower limit" in err, err
    assert not out.exists()
