"""``fjr verify``: the table, the JSON file of issue 3, and the exit status."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import DATA

from fjr_symbolic.cli import main, verify_cmd
from fjr_symbolic.laws.common import LawOutput
from fjr_symbolic.laws.pbc_lse import pbc_lse
from fjr_symbolic.robot import builtin_robot_path
from fjr_symbolic.verify import obligation_names


def test_cli_table_and_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "verify.json"
    status = main(["verify", "--samples", "1000", "--json", str(out)])
    text = capsys.readouterr().out
    assert status == 0
    header = [line for line in text.splitlines() if line.startswith("obligation")][0]
    assert header.split() == ["obligation", "equation", "method", "max", "residual", "result", "seconds"]
    for name in obligation_names():
        assert f"\n{name} " in text
    assert "nankai-2dof: PASSED" in text
    doc = json.loads(out.read_text())
    assert list(doc)[:5] == ["robot", "obligations", "passed", "findings", "by_construction"] and doc["passed"] is True
    assert doc["not_applicable"] == ["single_precision"] and doc["unlimited_actuator_only"] is True
    assert [r["name"] for r in doc["obligations"]] == list(obligation_names())
    eq34 = next(r for r in doc["obligations"] if r["equation"] == "(34)")
    assert eq34["method"] == "exact" and eq34["passed"] is True and eq34["max_residual"] == 0.0


def test_cli_robot_file(capsys: pytest.CaptureFixture) -> None:
    assert main(["verify", "--robot", str(DATA / "planar_1dof.toml"), "--samples", "500", "--json", "-"]) == 0
    text = capsys.readouterr().out
    doc = json.loads(text[text.index("{"):])
    assert doc["robot"] == "pendulum-1dof"


def test_cli_exit_status_1_on_failure(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                      capsys: pytest.CaptureFixture) -> None:
    def broken(model, s, scheme):
        out = pbc_lse(model, s, scheme)
        return LawOutput(out.tau, 0.5 * out.z_dot, out.terms)

    real = verify_cmd.verify
    monkeypatch.setattr(verify_cmd, "verify", lambda robot, gains, options: real(robot, gains, options, law=broken))
    out = tmp_path / "v.json"
    assert main(["verify", "--samples", "500", "--json", str(out)]) == 1
    captured = capsys.readouterr()
    assert "FAIL" in captured.out and "proxy_solves_implicit FAILED" in captured.err
    doc = json.loads(out.read_text())
    assert doc["passed"] is False
    assert {r["name"] for r in doc["obligations"] if not r["passed"]} == {
        "proxy_solves_implicit", "lyapunov_rate", "lyapunov_nonincreasing", "proxy_discretisation", "proxy_rest",
        "bounded_signals", "invariant_set_rest", "lasalle_equilibrium", "a3_assumption", "actuator_bound",
        "single_precision"}        # the last three: two findings and the n/a row of a double build


@pytest.mark.parametrize("argv, field", [
    (["verify", "--samples", "0"], "--samples"),
    (["verify", "--seed", "-3"], "--seed"),
    (["verify", "--robot", "/no/such/robot.toml"], "<file>"),
    (["verify", "--dt", "0"], "--dt"),
    (["verify", "--dt", "nan"], "--dt"),
    (["verify", "--newton-max-iter", "0"], "--newton-max-iter"),
    (["verify", "--dtheta-max", "-1"], "--dtheta-max"),
    (["verify", "--qd", "0.1"], "--qd"),
])
def test_cli_bad_input_exit_2(argv: list, field: str, capsys: pytest.CaptureFixture) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("fjr verify: error:") and field in err and "Traceback" not in err


def test_cli_unwritable_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["verify", "--samples", "300", "--json", str(tmp_path / "no_dir" / "x.json")]) == 2
    assert "--json" in capsys.readouterr().err


def test_console_script_exit_status() -> None:
    """The installed entry point runs the same and returns 0."""
    proc = subprocess.run([sys.executable, "-m", "fjr_symbolic.cli", "verify", "--samples", "300"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "PASSED" in proc.stdout


def test_cli_discrete_options_and_exit_status(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Issue 16: 3 joints with S_min = 0.1 s: --dt 0.5 fails the proxy update (exit 1), --dt 0.001 passes;
    a cap of 1 with a fast motor fails the Newton obligation; A3 alone is a finding (exit 0)."""
    robot = str(builtin_robot_path("planar_3dof"))
    gains = str(DATA / "gains_3dof_smin.toml")
    out = tmp_path / "v.json"
    assert main(["verify", "--robot", robot, "--gains", gains, "--dt", "0.5", "--samples", "300",
                 "--json", str(out)]) == 1
    doc = json.loads(out.read_text())
    rec = {r["name"]: r for r in doc["obligations"]}
    assert rec["proxy_discretisation"]["passed"] is False and rec["proxy_discretisation"]["equation"] == "discrete"
    assert main(["verify", "--robot", robot, "--gains", gains, "--dt", "0.001", "--samples", "300",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["passed"] is True and doc["findings"] == ["a3_assumption", "actuator_bound"]
    err = capsys.readouterr().err
    assert "assumptions not met" in err and "A3 (44)" in err
    assert main(["verify", "--newton-max-iter", "1", "--dtheta-max", "1000", "--samples", "300",
                 "--json", str(out)]) == 1
    assert [r["name"] for r in json.loads(out.read_text())["obligations"] if not r["passed"]] == [
        "a3_assumption", "actuator_bound", "newton_cap", "single_precision"]


def test_cli_law_pbc(capsys: pytest.CaptureFixture) -> None:
    """Issue 25: --law pbc verifies PBC's own chain; PBC-LSE's K_H rows are shown as not applicable."""
    assert main(["verify", "--law", "pbc", "--samples", "300"]) == 0
    captured = capsys.readouterr()
    assert "PBC (28) gains" in captured.out and "lyapunov_rate_pbc" in captured.out and "FAILED" not in captured.err
    rows = {line.split()[0]: line for line in captured.out.splitlines() if line and line.split()[0] in
            ("lyapunov_rate", "lyapunov_nonincreasing", "lyapunov_positive", "energy_rate_term_dissipative")}
    assert len(rows) == 4 and all(" n/a " in line for line in rows.values())
    assert "PASSED" in captured.out and "5 not applicable" in captured.out


def test_cli_law_pbc_default_samples_exit_0() -> None:
    """The issue's case exactly: `fjr verify --law pbc` with the paper's gains on the built-in robot."""
    proc = subprocess.run([sys.executable, "-m", "fjr_symbolic.cli", "verify", "--law", "pbc"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "nankai-2dof: PASSED" in proc.stdout
