"""Issue 21's inconsistencies, each where it can fail: the study and gains for any arm, one budget,
robots numbered from 1, progress lines, no stray files at the repository root."""

from __future__ import annotations

import argparse
import io
import subprocess
import tomllib
import types

import numpy as np
import pytest
from repo_paths import REPO

from fjr_symbolic.cli import main
from fjr_symbolic.cli.common import load_inputs
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.progress import Ticker, listen, say, stage
from fjr_symbolic.robot import RobotDescription, builtin_robot_path
from fjr_symbolic.robot_gains import derived_gains
from fjr_symbolic.tune import failing_lines, load_study, parse_study, study_for_robot


def _static_torque(robot: RobotDescription, qd: np.ndarray) -> np.ndarray:
    """g(q) of a planar chain hanging at q = 0, by hand: g_i = sum_{k >= i} c_k sin(q_1 + ... + q_k)."""
    c, s = robot.gravity_coefficients(), np.cumsum(qd)
    return np.array([np.sum(c[i:] * np.sin(s[i:])) for i in range(robot.n)])


def test_study_init_writes_a_study_for_three_joints(tmp_path, capsys, robot2, robot3) -> None:
    out = tmp_path / "s.toml"
    assert main(["study", "init", "--robot", str(builtin_robot_path("planar_3dof")), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"study written to {out}" in text and "3 joints" in text and "budget 2000:" in text
    study = load_study(out)
    assert study.n == 3 and study.law.name == "pbc_lse"
    assert {sc.case.value for sc in study.scenarios} == {"nominal", "disturbance"}
    assert all(len(b.lower) == 3 for b in study.tune if b.name != "KH")
    qd = np.array(study.scenarios[0].qd)
    assert np.all(np.abs(_static_torque(robot3, qd)) <= 0.5 * robot3.vector("torque_limit"))
    # the paper's joint 2 bounds on Kp scaled by the stiffness ratio of each outer joint
    shipped = {b.name: b for b in load_study(None).tune}["Kp"]
    kp = {b.name: b for b in study.tune}["Kp"]
    paper_k = robot2.vector("stiffness")[1]
    np.testing.assert_allclose(kp.lower[2], shipped.lower[1] * robot3.vector("stiffness")[2] / paper_k, rtol=5e-3)


def test_study_init_refuses_a_law_it_cannot_scale(tmp_path, capsys) -> None:
    out = tmp_path / "s.toml"
    assert main(["study", "init", "--robot", str(builtin_robot_path("planar_3dof")), "--law", "lqr",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--law: a study can be generated for" in err and "Traceback" not in err and not out.exists()


def test_a_command_without_study_uses_the_generated_one_and_says_where(tmp_path, robot3) -> None:
    target = tmp_path / "g.study.toml"
    study, line = study_for_robot(robot3, None, target)
    assert target.exists() and str(target) in line and "generated" in line and study.n == 3
    target.write_text(target.read_text().replace("budget = 2000", "budget = 500"))  # the user edits it
    again, line = study_for_robot(robot3, None, target)
    assert again.budget == 500 and "earlier run or edited" in line


def test_a_budget_means_the_same_in_the_file_and_on_the_command_line() -> None:
    shipped = load_study(None)
    data = tomllib.loads((REPO / "fjr_symbolic" / "data" / "studies" / "paper_2dof.toml").read_text())
    data["budget"] = 30
    from_file = parse_study(data, "budget30.toml")
    from_cli = shipped.with_overrides(budget=30)
    dim = shipped.dimension
    assert from_file.optimiser.popsize == from_cli.optimiser.popsize == max(30 // (2 * dim), -(-5 // dim))
    assert from_file.optimiser.popsize < shipped.optimiser.popsize
    assert from_file.evaluations() == from_cli.evaluations() <= 30


def test_derived_gains_scale_the_papers_by_the_robot(robot2, robot3) -> None:
    assert derived_gains(robot2).pbc_lse == paper_gains(2).pbc_lse
    paper = paper_gains(2).pbc_lse
    g = derived_gains(robot3).pbc_lse
    k = robot3.vector("stiffness") / robot2.vector("stiffness")[[0, 1, 1]]
    np.testing.assert_allclose(g.Kp, np.array(paper.Kp)[[0, 1, 1]] * k, rtol=5e-3)
    t = robot3.vector("torque_limit") / robot2.vector("torque_limit")[[0, 1, 1]]
    np.testing.assert_allclose(g.Gamma, np.array(paper.Gamma)[[0, 1, 1]] * t, rtol=5e-3)
    assert g.Kp != paper_gains(3).pbc_lse.Kp  # not the padded copy


def test_the_gains_used_without_gains_are_named_on_stderr(capsys, robot3) -> None:
    args = argparse.Namespace(robot=str(robot3.source), gains=None, law_file=[])
    _, gains = load_inputs(args)
    err = capsys.readouterr().err
    assert "gains: no --gains given; the paper's gains scaled to planar-3dof" in err
    assert gains.pbc_lse == derived_gains(robot3).pbc_lse
    load_inputs(argparse.Namespace(robot=None, gains=None, law_file=[]))
    assert capsys.readouterr().err == ""  # the paper's arm: the documented default, no line


def test_failing_robots_are_numbered_from_one() -> None:
    res = types.SimpleNamespace(failures=((0, "amp"), (4, "t_s")),
                                robots=tuple(f"held-out {i}" if i else "nominal" for i in range(5)))
    assert failing_lines(res) == ["  robot 1 (nominal): amp", "  robot 5 (held-out 4): t_s"]  # type: ignore[arg-type]


def test_progress_lines_go_to_the_listener_only() -> None:
    stream = io.StringIO()
    say("unheard")
    with listen(stream, "fjr x"):
        say("hello")
        with stage("step"):
            pass
        tick = Ticker("loop", 10, interval=3600.0)
        for i in range(1, 11):
            tick(i, final=i == 10)
    say("unheard again")
    lines = stream.getvalue().splitlines()
    assert lines[0] == "fjr x: hello" and lines[1] == "fjr x: step ..." and lines[2].startswith("fjr x: step: done in")
    assert lines[3:] == ["fjr x: loop: 1/10", "fjr x: loop: 10/10"]  # rate-limited: the first and the last


def test_bad_gear_ratio_named_in_the_message(tmp_path) -> None:
    from fjr_symbolic.robot import load_robot
    path = tmp_path / "r.toml"
    path.write_text(builtin_robot_path("planar_3dof").read_text().replace("gear_ratio = 100", "gear_ratio = 0", 1))
    with pytest.raises(FJRInputError, match="gear_ratio"):
        load_robot(path)


def test_no_stray_files_at_the_repository_root() -> None:
    res = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip("not a git checkout")
    top = {p for p in res.stdout.splitlines() if "/" not in p}
    assert top <= {".gitignore", "Makefile", "README.md", "pyproject.toml", "LICENSE", ".pre-commit-config.yaml"}, top
