"""``fjr excitation`` -> ``fjr simulate --reference`` -> ``fjr identify``: files, report, errors (exit 2, nothing written)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from repo_paths import DATA, TUNING

import fjr_symbolic.cli as cli
from fjr_symbolic.identify import lumped_parameters
from fjr_symbolic.robot import load_robot

DATA = DATA / "identify"
TRUE = DATA / "heldout_2dof.toml"
PRIOR = DATA / "heldout_2dof_prior.toml"


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """A fit and a validation log made through the CLI (excitation on the prior, rehearsal on the true robot)."""
    d = tmp_path_factory.mktemp("cli")
    for name, seed in (("fit", 0), ("check", 1)):
        assert cli.main(["excitation", "--robot", str(PRIOR), "--duration", "30", "--max-iter", "2",
                         "--seed", str(seed), "--out", str(d / f"{name}_ref.csv")]) == 0
        assert cli.main(["simulate", "--robot", str(TRUE), "--reference", str(d / f"{name}_ref.csv"),
                         "--torque-noise", "0.005", "--seed", str(seed), "--csv", str(d / f"{name}.csv")]) == 0
    return d


def test_reference_and_log_layout(work):
    assert (work / "fit_ref.csv").read_text().splitlines()[0] == "t,theta_ref_1,theta_ref_2"
    assert (work / "fit.csv").read_text().splitlines()[0] == "t,q_1,q_2,theta_1,theta_2,tau_1,tau_2"
    data = np.loadtxt(work / "fit.csv", delimiter=",", skiprows=1)
    assert data.shape == (30001, 7)
    # encoder readings: link positions on the 65,536-count grid
    steps = data[:, 1] / (2 * np.pi / 65536)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-4)


def test_identify_writes_robot_json_and_plot(work, capsys):
    out, js, plot = work / "arm.toml", work / "arm.json", work / "arm.png"
    assert cli.main(["identify", "--robot", str(PRIOR), "--log", str(work / "fit.csv"), "--validate",
                     str(work / "check.csv"), "--out", str(out), "--json", str(js), "--plot", str(plot)]) == 0
    text = capsys.readouterr().out
    assert "base parameters" in text and "not separately identifiable" in text and "validation" in text
    arm = load_robot(out)
    true = load_robot(TRUE)
    k_rel = np.abs(arm.vector("stiffness") - true.vector("stiffness")) / true.vector("stiffness")
    assert k_rel.max() < 0.01
    data = json.loads(js.read_text())
    assert set(data) >= {"base_parameters", "parameters", "not_separately_identifiable", "fit_nrmse",
                         "validation_nrmse", "condition_number", "cutoff_hz"}
    assert max(data["validation_nrmse"][str(work / "check.csv")]) < 0.05
    assert plot.stat().st_size > 10_000 and plot.read_bytes()[:4] == b"\x89PNG"
    # the JSON's base parameters are those of the written file
    from fjr_symbolic.identify import base_parameters, build_regressor
    base = base_parameters(build_regressor(load_robot(PRIOR)))
    np.testing.assert_allclose(base.beta(lumped_parameters(arm)), [b["value"] for b in data["base_parameters"]],
                               rtol=1e-12)


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda lines: [lines[0].replace("theta_2", "theta2")] + lines[1:], "theta2: unknown column"),
    (lambda lines: [lines[0]] + [lines[1].replace(lines[1].split(",")[1], "nan", 1)] + lines[2:], "non-finite"),
    (lambda lines: lines[:12], "fewer than the 16 parameters"),
])
def test_bad_log_exit_2_nothing_written(work, tmp_path, capsys, mutate, message):
    lines = (work / "fit.csv").read_text().splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(mutate(lines)) + "\n")
    out = tmp_path / "arm.toml"
    assert cli.main(["identify", "--robot", str(PRIOR), "--log", str(bad), "--out", str(out),
                     "--json", str(tmp_path / "a.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and message in err
    assert not out.exists() and not (tmp_path / "a.json").exists()


def test_joint_count_disagrees_exit_2(work, tmp_path, capsys):
    out = tmp_path / "arm.toml"
    prior3 = DATA / "heldout_3dof_a_prior.toml"
    assert cli.main(["identify", "--robot", str(prior3), "--log", str(work / "fit.csv"), "--out", str(out)]) == 2
    assert "the log has 2 joints, the prior robot 3" in capsys.readouterr().err
    assert not out.exists()


def test_bad_bound_and_reference(work, tmp_path, capsys):
    assert cli.main(["identify", "--robot", str(PRIOR), "--log", str(work / "fit.csv"), "--out",
                     str(tmp_path / "a.toml"), "--bound", "link_mass_2=3:1"]) == 2
    assert "--bound" in capsys.readouterr().err
    assert cli.main(["identify", "--robot", str(PRIOR), "--log", str(work / "fit.csv"), "--out",
                     str(tmp_path / "a.toml"), "--bound", "link_centre_2=0:1"]) == 2
    err = capsys.readouterr().err
    assert "--bound: unknown parameter 'link_centre_2'" in err and "link_com_2" in err  # the names offered
    assert cli.main(["identify", "--robot", str(PRIOR), "--log", str(work / "fit.csv"), "--out",
                     str(tmp_path / "a.toml"), "--bound", "torque_limit_1=0:1"]) == 2
    assert "torque_limit_1: torque_limit comes from the prior" in capsys.readouterr().err
    assert cli.main(["identify", "--robot", str(PRIOR), "--log", str(work / "fit.csv"), "--out",
                     str(tmp_path / "a.toml"), "--bound", "link_inertia_2=0:1"]) == 2
    assert "only a lower bound is convex" in capsys.readouterr().err
    assert not (tmp_path / "a.toml").exists()
    ref = tmp_path / "ref.csv"
    ref.write_text("t,theta_ref_1\n0,0\n0.001,0\n0.002,0\n")
    assert cli.main(["simulate", "--robot", str(TRUE), "--reference", str(ref), "--csv", str(tmp_path / "l.csv")]) == 2
    assert "theta_ref_2: missing column" in capsys.readouterr().err


@pytest.mark.slow
def test_report_with_logs_runs_on_the_identified_robot(work, tmp_path):
    out = tmp_path / "report"
    study = TUNING / "tiny_2dof.toml"
    assert cli.main(["report", "--robot", str(PRIOR), "--log", str(work / "fit.csv"), "--validate",
                     str(work / "check.csv"), "--study", str(study), "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert "Identification from logs (fjr identify)" in md
    assert "heldout_2dof-prior-identified" in md  # the later stages use the identified robot
    assert "NRMSE joint 2" in md and (out / "fig_identify_torques.png").exists()


@pytest.mark.parametrize(("args", "flag"), [(["--harmonics", "1"], "--harmonics"), (["--duration", "-1"], "--duration"),
                                            (["--torque-fraction", "2"], "--torque-fraction")])
def test_excitation_bad_options(tmp_path, capsys, args, flag):
    out = tmp_path / "ref.csv"
    assert cli.main(["excitation", "--robot", str(PRIOR), "--out", str(out), *args]) == 2
    assert flag in capsys.readouterr().err
    assert not out.exists()
