"""The SO-100 (first 3 joints, its URDF with drives added) through ``fjr excitation`` -> ``fjr simulate
--reference`` -> ``fjr identify`` -> ``fjr tune`` -> ``fjr codegen``, the report's identification stage with a
URDF prior, and the command line's bad input for URDF priors (exit 2, one line, nothing written)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from identify_helpers import pinocchio_model_errors
from repo_paths import DATA
from urdf_helpers import write_so100_prior, write_so100_robot

import fjr_symbolic.cli as cli
from fjr_symbolic.robot import UrdfRobotDescription, load_robot

URDF_DATA = DATA / "urdf"
QD = "0.3,1.2,-1.0"


@pytest.fixture(scope="module")
def so100(tmp_path_factory):
    """A fit and a validation log of the SO-100 made through the CLI: excitation designed on the prior,
    rehearsed on the true arm (the issue's encoders, 0.5 % torque noise)."""
    d = tmp_path_factory.mktemp("so100")
    true, prior = write_so100_robot(d, joints=3, sensors=True), write_so100_prior(d)
    for name, seed in (("fit", 0), ("check", 1)):
        assert cli.main(["excitation", "--robot", str(prior), "--duration", "30", "--max-iter", "2",
                         "--seed", str(seed), "--out", str(d / f"{name}_ref.csv")]) == 0
        assert cli.main(["simulate", "--robot", str(true), "--reference", str(d / f"{name}_ref.csv"),
                         "--torque-noise", "0.005", "--seed", str(seed), "--csv", str(d / f"{name}.csv")]) == 0
    return d, true, prior


def test_excitation_and_rehearsal_of_a_urdf_arm(so100, capsys):
    d, true, prior = so100
    assert (d / "fit_ref.csv").read_text().splitlines()[0] == "t,theta_ref_1,theta_ref_2,theta_ref_3"
    assert (d / "fit.csv").read_text().splitlines()[0] == "t,q_1,q_2,q_3,theta_1,theta_2,theta_3,tau_1,tau_2,tau_3"
    data = np.loadtxt(d / "fit.csv", delimiter=",", skiprows=1)
    assert data.shape == (30001, 10)
    steps = data[:, 1:4] / (2 * np.pi / 65536)        # link encoders
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-4)
    # the URDF's joint limits (shoulder_lift in [0, 3.5], elbow_flex in [-3.14158, 0]) hold
    assert data[:, 2].min() > 0 and data[:, 3].max() < 0


@pytest.mark.slow
@pytest.mark.needs_cc
def test_so100_identify_tune_codegen(so100, tmp_path, capsys):
    from fjr_symbolic.gains import LawName, load_gains
    from fjr_symbolic.laws import build_law_function
    from fjr_symbolic.model import build_model
    from fjr_symbolic.target.host import ControllerLib, compile_shared

    d, true, prior = so100
    out, js = tmp_path / "arm.toml", tmp_path / "arm.json"
    assert cli.main(["identify", "--robot", str(prior), "--log", str(d / "fit.csv"), "--validate",
                     str(d / "check.csv"), "--out", str(out), "--json", str(js)]) == 0
    text = capsys.readouterr().out
    assert "robot file written" in text and "arm.urdf" in text
    arm = load_robot(out)
    assert isinstance(arm, UrdfRobotDescription) and arm.urdf == (tmp_path / "arm.urdf").resolve()
    true_robot = load_robot(true)
    err_m, err_g = pinocchio_model_errors(arm, true_robot)
    assert err_m < 0.02 and err_g < 0.01, (err_m, err_g)
    k_rel = np.abs(arm.vector("stiffness") - true_robot.vector("stiffness")) / true_robot.vector("stiffness")
    assert k_rel.max() < 0.01
    report = json.loads(js.read_text())
    assert max(report["validation_nrmse"][str(d / "check.csv")]) < 0.05
    assert max(report["validation_link_nrmse"][str(d / "check.csv")]) < 0.05
    # the identified arm is a robot file like any other: tune and codegen take it
    tuned = tmp_path / "tuned.toml"
    assert cli.main(["tune", "--robot", str(out), "--gains", str(URDF_DATA / "so100_3_gains.toml"), "--study",
                     str(URDF_DATA / "so100_study.toml"), "--out", str(tuned), "--no-plot", "--quiet",
                     "--workers", "1"]) == 0
    assert "certified decay rate" in capsys.readouterr().out
    c_dir = tmp_path / "c"
    assert cli.main(["codegen", "--robot", str(out), "--gains", str(tuned), "--qd", QD, "--out", str(c_dir)]) == 0
    lib = ControllerLib(compile_shared(c_dir, c_dir / "libfjr.so"), 3, "pbc_lse")
    gains = load_gains(tuned).pbc_lse
    law = build_law_function(build_model(arm), LawName.PBC_LSE, newton_cap=8)
    p = lib.default_params()
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(-1, 1, 3)
        args = (q, q + rng.uniform(-0.05, 0.05, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3),
                rng.uniform(-0.1, 0.1, 3), q)
        _, _, tau, _ = lib.law_call(p, *args)
        inputs = {"q": args[0], "theta": args[1], "dq": args[2], "dtheta": args[3], "z": args[4], "qbar0": args[5],
                  "qd": np.array([float(x) for x in QD.split(",")]),
                  **{k: np.asarray(v, dtype=float) for k, v in gains.arrays().items()}, "KH": gains.KH,
                  "newton_tol": gains.newton_tol, "newton_max_iter": gains.newton_max_iter}
        ref = law.call({k: v for k, v in inputs.items() if k in law.name_in()})
        np.testing.assert_allclose(tau, np.array(ref["tau"]).ravel(), rtol=1e-10, atol=1e-10)


def test_report_identification_stage_with_a_urdf_prior(so100, tmp_path):
    """``fjr report --log`` with a URDF prior: the stage identifies, writes the identified files into the
    report folder and hands the later stages the identified URDF arm."""
    from fjr_symbolic.report.identification import identification_section

    d, _, prior = so100
    section, robot = identification_section(load_robot(prior), [d / "fit.csv"], [d / "check.csv"], tmp_path)
    assert isinstance(robot, UrdfRobotDescription) and robot.name == "so100-prior-identified"
    assert (tmp_path / "identified_robot.toml").exists() and (tmp_path / "identified_robot.urdf").exists()
    assert load_robot(tmp_path / "identified_robot.toml").digest == robot.digest
    assert "the URDF's geometry" in section.blocks[0].text and "identified_robot.urdf" in section.blocks[0].text


@pytest.mark.parametrize(("case", "message"), [
    ("two_joint_log", "the log has 2 joints, the prior robot 3"),
    ("out_over_prior_urdf", "is a file of the prior"),
    ("planar_bound_name", "unknown parameter 'link_first_moment_2' (one of link_mass_1"),
])
def test_bad_input_exit_2_nothing_written(so100, tmp_path, capsys, case, message):
    d, _, prior = so100
    log = d / "fit.csv"
    out = tmp_path / "arm.toml"
    extra: list[str] = []
    if case == "two_joint_log":
        log = tmp_path / "two.csv"
        log.write_text("t,q_1,q_2,theta_1,theta_2,tau_1,tau_2\n" + "".join(f"{k * 1e-3},0,0,0,0,0,0\n"
                                                                          for k in range(50)))
    elif case == "out_over_prior_urdf":
        out = prior     # its URDF beside it would be the prior's URDF
    else:
        extra = ["--bound", "link_first_moment_2=0:1"]
    before = {p: p.stat().st_mtime_ns for p in d.iterdir()}
    assert cli.main(["identify", "--robot", str(prior), "--log", str(log), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    if case != "out_over_prior_urdf":
        assert not out.exists() and not out.with_suffix(".urdf").exists()
    assert {p: p.stat().st_mtime_ns for p in d.iterdir()} == before
