"""``fjr simulate`` and ``fjr compare``: outputs (CSV, JSON, plots) and clear errors for bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import fjr_symbolic.cli as cli
from fjr_symbolic.sim.compare import LAW_ORDER, PAPER_TABLES

SHORT = ["--duration", "0.5"]


pytestmark = pytest.mark.usefixtures("fresh_cache")


def main(argv: list[str]) -> int:
    """The real ``fjr`` entry point."""
    return cli.main(argv)


def test_simulate_writes_csv_json_plot(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out_csv, out_json, out_png = tmp_path / "run.csv", tmp_path / "run.json", tmp_path / "run.png"
    status = main(["simulate", "--law", "pbc", "--case", "disturbance", *SHORT, "--csv", str(out_csv),
                   "--json", str(out_json), "--plot", str(out_png)])
    assert status == 0
    text = capsys.readouterr().out
    assert "pbc, case disturbance" in text and "overshoot" in text
    with out_csv.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "q_1", "q_2", "theta_1", "theta_2", "dq_1", "dq_2", "dtheta_1", "dtheta_2",
                       "tau_1", "tau_2"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (501, 11)                      # one row per tick, t = 0 included
    np.testing.assert_allclose(data[:, 0], np.arange(501) * 1e-3, rtol=0, atol=1e-12)
    assert np.all(data[0, 1:9] == 0.0)                  # starts at rest at q = theta = 0
    doc = json.loads(out_json.read_text())
    assert doc["law"] == "pbc" and doc["case"] == "disturbance"
    assert len(doc["joints"]) == 2
    assert set(doc["joints"][0]) == {"amp", "e_ss", "t_s", "overshoot_pct", "peak_torque"}
    assert doc["effort"] > 0
    assert out_png.read_bytes()[:4] == b"\x89PNG"


def test_simulate_options_change_the_run(tmp_path: Path) -> None:
    docs = {}
    for label, extra in (("base", []), ("qd", ["--qd", "0.3,0.2"]), ("ideal", ["--ideal"]),
                         ("implicit", ["--scheme", "implicit"]), ("filter", ["--velocity-filter", "0.005"]),  # the robot file says 0.002
                         ("q0", ["--q0", "0.1,0.1"]), ("dt", ["--dt", "0.002"])):
        path = tmp_path / f"{label}.csv"
        assert main(["simulate", "--law", "pbc_lse", *SHORT, "--csv", str(path), *extra]) == 0
        docs[label] = np.loadtxt(path, delimiter=",", skiprows=1)
    for label in ("qd", "ideal", "implicit", "filter", "q0"):
        assert docs[label].shape == docs["base"].shape
        assert np.max(np.abs(docs[label][:, 1:] - docs["base"][:, 1:])) > 1e-6, label
    assert docs["dt"].shape[0] == 251
    assert docs["q0"][0, 1] == pytest.approx(0.1)


@pytest.mark.parametrize("argv, needle", [
    (["--qd", "0.6"], "--qd"),
    (["--qd", "0.6,zero"], "--qd"),
    (["--qd", "0.6,nan"], "--qd"),
    (["--q0", "1,2,3"], "--q0"),
    (["--dt", "0"], "--dt"),
    (["--dt", "-0.001"], "--dt"),
    (["--duration", "-1"], "--duration"),
    (["--dt", "0.5", "--duration", "0.1"], "dt"),
    (["--velocity-filter", "-1"], "--velocity-filter"),
    (["--csv", "/nonexistent-dir/x.csv"], "--csv"),
    (["--robot", "/nonexistent.toml"], "nonexistent"),
])
def test_simulate_bad_input_is_one_clear_line(argv: list[str], needle: str, capsys: pytest.CaptureFixture) -> None:
    status = main(["simulate", *argv])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith("fjr simulate: error:") and needle in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_compare_tables_json_plots(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out_json, plots = tmp_path / "cmp.json", tmp_path / "plots"
    assert main(["compare", "--case", "all", "--duration", "1.0", "--json", str(out_json),
                 "--plots", str(plots)]) == 0
    text = capsys.readouterr().out
    for title in ("Table 1", "Table 2", "Table 3"):
        assert title in text
    # the paper's numbers are printed beside the simulated ones
    assert f"{PAPER_TABLES['table1'][LAW_ORDER[0]]['overshoot_pct']:.3f}" in text
    doc = json.loads(out_json.read_text())
    assert set(doc) == {"nominal", "disturbance", "modes", "ablation", "laws", "setup", "orderings"}
    assert set(doc["laws"]) == {"pbc_lse", "pbc", "egc", "pid"} and doc["setup"]["duration"] == 1.0
    # the hardware's ordering of Table 1's Amp, from the paper, beside the simulation's
    amp1 = next(r for r in doc["orderings"] if r["table"] == "table1" and r["index"] == "Amp")
    assert amp1["paper"] == "pbc_lse < pbc < pid < egc"
    for case in (doc["nominal"], doc["disturbance"]):
        assert set(case) == {"pbc_lse", "pbc", "egc", "pid"}
        assert len(case["pbc_lse"]["joints"]) == 2
    names = sorted(p.name for p in plots.iterdir())
    expected = [f"case{c}_{s}.png" for c in (1, 2) for s in ("q1", "q2", "tau1", "tau2")] + ["comparison.png"]
    assert names == sorted(expected)
    assert all((plots / name).read_bytes()[:4] == b"\x89PNG" for name in names)
    # the disturbance changes joint 2's overshoot, the nominal run is unchanged by it
    assert doc["disturbance"]["pbc"]["joints"][1]["overshoot_pct"] != doc["nominal"]["pbc"]["joints"][1]["overshoot_pct"]


def test_compare_single_case(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out_json = tmp_path / "c.json"
    assert main(["compare", "--case", "nominal", "--duration", "1.0", "--json", str(out_json)]) == 0
    assert "Table 3" not in capsys.readouterr().out
    doc = json.loads(out_json.read_text())
    assert set(doc) == {"nominal", "modes", "ablation", "laws", "setup", "orderings"}
    assert {r["case"] for r in doc["ablation"]} == {"nominal"}


def test_compare_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["compare", "--plots", str(blocker)]) == 2
    assert "--plots" in capsys.readouterr().err
    assert main(["compare", "--qd", "1,2,3"]) == 2
    assert "--qd" in capsys.readouterr().err


@pytest.mark.parametrize("has_cc", [True, False])
def test_commands_say_which_backend_ran(has_cc: bool, monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture) -> None:
    """No silent fallback: compare (like tune and report) names the backend once, and why."""
    from fjr_symbolic.sim import compiled
    compiled.backend_status.cache_clear()
    if not has_cc:
        monkeypatch.setattr(compiled, "find_compiler", lambda: None)
    try:
        assert main(["compare", "--case", "nominal", "--duration", "0.05", "--ideal"]) == 0
    finally:
        compiled.backend_status.cache_clear()
    err = capsys.readouterr().err
    assert err.count("simulator backend:") == 1
    if has_cc:
        assert "simulator backend: compiled C (" in err
    else:
        assert "INTERPRETED" in err and "no C compiler found" in err
