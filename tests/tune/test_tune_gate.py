"""fjr tune proposes only what fjr verify accepts (issue 25).

On the built-in robot, the shipped 3-joint arm and the 4-joint test arm, a small study whose search box
contains gains fjr verify rejects (Kd_i/Kp_i below dt/2, loops that are not Schur stable at 1 ms; on the
4-joint arm the paper's start gains themselves) writes gains that pass ``fjr verify`` (exit 0); when no
candidate can meet the obligations, tune says which binds and where in the box, and writes nothing."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from repo_paths import DATA, TUNING

from fjr_symbolic.cli import main
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import builtin_robot_path
from fjr_symbolic.tune.constraints import tomei_margin

ROBOTS = {2: None, 3: builtin_robot_path("planar_3dof"), 4: DATA / "planar_4dof.toml"}
STUDIES = DATA / "tuning"


def _robot_args(n: int) -> list[str]:
    return [] if ROBOTS[n] is None else ["--robot", str(ROBOTS[n])]


@pytest.mark.parametrize("n", [2, 3, 4])
def test_tuned_gains_pass_verify(n: int, tmp_path: Path, capsys) -> None:
    out = tmp_path / f"tuned{n}.toml"
    assert main(["tune", *_robot_args(n), "--study", str(STUDIES / f"gate_{n}dof.toml"), "--out", str(out),
                 "--workers", "1", "--no-plot", "--quiet"]) == 0
    text = capsys.readouterr().out
    broke = re.search(r"(\d+) of (\d+) candidates broke fjr verify's discrete obligations", text)
    assert broke is not None and int(broke.group(1)) > 0, text      # the box holds gains verify rejects
    assert main(["verify", *_robot_args(n), "--gains", str(out), "--samples", "2000"]) == 0, capsys.readouterr().err


def test_paper_gains_on_four_joints_are_rejected_by_verify(tmp_path: Path, capsys) -> None:
    """The start of the 4-joint study is infeasible: its loop has spectral radius 1.000009 at 1 ms (the paper's
    gains continued to 4 joints, given explicitly: without --gains a non-paper arm gets gains derived from it)."""
    gains = tmp_path / "paper4.toml"
    gains.write_text(paper_gains(4).pbc_lse.to_toml())
    assert main(["verify", *_robot_args(4), "--gains", str(gains), "--samples", "500"]) == 1
    assert "sampled_data_stable FAILED" in capsys.readouterr().err


def test_a_box_without_feasible_gains_says_what_binds_and_writes_nothing(tmp_path: Path, capsys) -> None:
    text = (STUDIES / "gate_2dof.toml").read_text()
    text = text.replace("[tune.Kd]\nlower = [0.01, 0.01]\nupper = [8.0, 8.0]",
                        "[tune.Kd]\nlower = [0.001, 0.001]\nupper = [0.01, 0.01]")
    text = text.replace("[tune.Kp]\nlower = [5.0, 5.0]", "[tune.Kp]\nlower = [100.0, 100.0]")
    assert "upper = [0.01, 0.01]" in text and "lower = [100.0, 100.0]" in text
    study = tmp_path / "tight.toml"
    study.write_text(text)
    out = tmp_path / "none.toml"
    assert main(["tune", "--study", str(study), "--out", str(out), "--workers", "1", "--no-plot", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "proxy_discretisation binds everywhere in the box" in err
    assert "joint 1" in err and "2 min(0.31, 0.01/100)" in err and "tune.Kd" in err
    assert not out.exists()


def test_tomei_margin_is_the_smallest_eigenvalue_of_the_block_matrix() -> None:
    """The closed form the search uses equals numpy's eigenvalues of [[K, -K], [-K, K + Kp]] minus zeta_2."""
    K, zeta2 = np.array([21.02, 17.75]), 6.7434
    for Kp in ([9.6, 10.6], [32.0, 28.0], [17.0, 300.0]):
        k, kp = np.diag(K), np.diag(Kp)
        expected = float(np.linalg.eigvalsh(np.block([[k, -k], [-k, k + kp]])).min()) - zeta2
        assert tomei_margin(K, np.array(Kp), zeta2) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("law", ["pd_cgc", "torque_fb"])
def test_tuned_gains_meet_the_law_s_own_condition(law: str, tmp_path: Path, capsys) -> None:
    """A box with gains that break Tomei's condition (pd_cgc) or the dissipative torque damping (torque_fb):
    the tuned gains pass ``fjr verify --law L``, the law's condition included."""
    out = tmp_path / f"{law}.toml"
    assert main(["tune", "--study", str(STUDIES / "gate_conditions_2dof.toml"), "--laws", law, "--out", str(out),
                 "--workers", "1", "--no-plot", "--quiet"]) == 0
    text = capsys.readouterr().out
    broke = re.search(r"(\d+) of (\d+) candidates broke fjr verify's discrete obligations", text)
    assert broke is not None and int(broke.group(1)) > 0, text      # the box holds gains the condition rejects
    assert main(["verify", "--law", law, "--gains", str(out), "--samples", "2000"]) == 0, capsys.readouterr().err


@pytest.mark.parametrize("law", ["egc", "pid", "pbc", "pbc_lse", "pd_cgc", "pd_ogc", "pd_qbar", "torque_fb", "lqr"])
def test_the_shipped_tuned_gains_of_every_law_pass_verify(law: str, capsys) -> None:
    """``tuning/all_laws_2dof_tuned_gains.toml`` (the comparison's gains) passes ``fjr verify --law L`` for every law."""
    gains = TUNING / "all_laws_2dof_tuned_gains.toml"
    assert main(["verify", "--law", law, "--gains", str(gains), "--samples", "2000"]) == 0, capsys.readouterr().err
