"""The `fjr` command: help, `fjr model`, and clean errors (no traceback, non-zero exit)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fjr_symbolic.cli import main
from fjr_symbolic.robot import builtin_robot_path


def run_fjr(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fjr_symbolic.cli", *args], capture_output=True, text=True,
                          timeout=300)


def test_help_lists_model():
    res = run_fjr("--help")
    assert res.returncode == 0 and "model" in res.stdout


def test_model_summary_builtin(capsys):
    assert main(["model"]) == 0
    out = capsys.readouterr().out
    assert "nankai-2dof" in out and "A1 (7)" in out and "theta_d (51) = [0.78816, 0.5266 ]" in out


def test_model_three_joints(capsys):
    assert main(["model", "--robot", str(builtin_robot_path("planar_3dof")), "--qd", "0.3,0.2,0.1"]) == 0
    assert "n = 3" in capsys.readouterr().out


@pytest.mark.parametrize("args, expected", [
    (["model", "--robot", "/nonexistent.toml"], "/nonexistent.toml: <file>: cannot be read"),
    (["model", "--qd", "0.6"], "--qd: must be 2 comma-separated"),
    (["model", "--qd", "a,b"], "--qd: must be 2 comma-separated"),
])
def test_bad_input_is_one_line_and_exit_2(args, expected):
    res = run_fjr(*args)
    assert res.returncode == 2
    assert expected in res.stderr
    assert "Traceback" not in res.stderr


def test_a1_violation_from_cli(tmp_path):
    path = tmp_path / "soft.toml"
    path.write_text(builtin_robot_path().read_text().replace("stiffness = 17.75", "stiffness = 5.0"))
    res = run_fjr("model", "--robot", str(path))
    assert res.returncode == 2 and "assumption A1 (7) fails" in res.stderr and str(path) in res.stderr
    assert "Traceback" not in res.stderr
