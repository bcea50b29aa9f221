"""The generated controller on the emulated Cortex-M4F (MPS2-AN386) in closed loop with the host plant (issue 14).

Skipped cleanly without ``qemu-system-arm`` or ``arm-none-eabi-gcc`` (``.ci/run`` installs both).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fjr_symbolic.cli import main
from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.gains import GainSet, paper_gains, save_gains
from fjr_symbolic.robot import builtin_robot_path
from fjr_symbolic.sim import Scenario, Simulator
from fjr_symbolic.target import Board, TargetSession, Transport, build_firmware
from fjr_symbolic.target.pil import match_tolerance, run_pil

pytestmark = pytest.mark.needs_qemu

QD3 = (0.6, 0.5, 0.4)


@pytest.fixture(scope="module")
def gains3() -> GainSet:
    return paper_gains(3)


@pytest.fixture(scope="module")
def host3(robot3, gains3):
    """The host simulation of the CLI's run, computed here independently of fjr_symbolic.target.pil."""
    scenario = Scenario(qd=QD3, ideal_sensors=True, duration=1.0)
    return Simulator(robot3, "pbc_lse", scenario).run(gains3.pbc_lse)


def test_cli_pil_on_cortex_m4_matches_the_host_simulation(tmp_path, robot3, gains3, host3, capsys):
    gfile, csv = tmp_path / "g3.toml", tmp_path / "pil.csv"
    save_gains(gains3, gfile)
    status = main(["simulate", "--pil", "cortex-m4", "--ideal", "--robot", str(builtin_robot_path("planar_3dof")),
                   "--gains", str(gfile), "--duration", "1", "--csv", str(csv), "--json", str(tmp_path / "p.json")])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "match" in out and "mps2-an386" in out
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    q_pil = table[:, 1:4].T
    assert q_pil.shape == host3.q.shape == (3, 1001)
    diff = np.max(np.abs(q_pil - host3.q), axis=1)
    assert np.all(diff < match_tolerance(robot3)), diff          # one link count of its 65536-count encoders
    # the arm moved (a comparison of two runs at rest would prove nothing)
    assert np.all(np.abs(host3.q[:, -1]) > 0.3)
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["pil"]["matches"] and doc["pil"]["board"] == "cortex-m4" and doc["pil"]["precision"] == "single"
    np.testing.assert_allclose(doc["pil"]["max_abs_q_difference"], diff, rtol=0, atol=1e-9)  # CSV: 10 digits


def test_a_wrong_gain_on_the_target_is_caught(robot3, gains3):
    wrong = dataclasses.replace(gains3, pbc_lse=dataclasses.replace(gains3.pbc_lse, Kp=(55.0 * 1.1, 16.0, 16.0)))
    scenario = Scenario(qd=QD3, ideal_sensors=True, duration=1.0)
    result = run_pil(robot3, gains3, "pbc_lse", scenario, target_gains=wrong)
    assert not result.matches()
    assert result.max_q_difference[0] > 1e-3 > match_tolerance(robot3)[0]


def test_pil_with_encoders_on_the_builtin_robot_matches(robot2, gains2):
    scenario = Scenario(qd=(0.6, 0.5), duration=0.5)
    result = run_pil(robot2, gains2, "pbc_lse", scenario)
    assert result.matches(), result.max_q_difference
    assert set(np.unique(result.codes)) <= {0, 4}


@pytest.fixture(scope="module")
def firmware2(tmp_path_factory, robot2, gains2):
    d = tmp_path_factory.mktemp("pil_fw")
    write_files(generate(robot2, gains2, CodegenOptions(precision="single")), d / "ctl")
    return build_firmware(d / "ctl", d / "fw", Board.CORTEX_M4)


def test_fault_campaign_on_the_target_keeps_the_contract(firmware2):
    with TargetSession(firmware2) as target:
        report = target.campaign(20000, seed=7)
    assert report["violations"] == 0, report
    assert all(report["codes"][c] > 0 for c in report["codes"]), report  # every code was reached
    assert sum(report["codes"].values()) == 20000


def test_fault_campaign_sees_a_controller_without_saturation(tmp_path, robot2, gains2):
    """Negative: break the law's saturation in the generated C; the campaign must report it."""
    ctl = tmp_path / "ctl"
    write_files(generate(robot2, gains2, CodegenOptions(precision="single")), ctl)
    src = (ctl / "fjr_controller.c").read_text()
    line = "tau[i] = raw[i] > lim ? lim : (raw[i] < -lim ? -lim : raw[i]);"
    assert line in src
    (ctl / "fjr_controller.c").write_text(src.replace(line, "tau[i] = raw[i]; (void)lim;"))
    with TargetSession(build_firmware(ctl, tmp_path / "fw")) as target:
        report = target.campaign(5000, seed=7)
    assert report["violations"] > 0
    assert report["first_bad_code"] in (0, 4)


def test_compare_pil_runs_every_compared_law(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert main(["compare", "--pil", "cortex-m4", "--ideal", "--duration", "0.3", "--case", "nominal",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())["pil"]["nominal"]
    assert set(doc) == {"egc", "pid", "pbc", "pbc_lse"} and all(r["matches"] for r in doc.values())


def test_codegen_measure_prints_the_cost_on_both_boards(tmp_path, capsys):
    assert main(["codegen", "--precision", "single", "--out", str(tmp_path / "c"), "--measure"]) == 0
    out = capsys.readouterr().out
    assert "cortex-m4 (FPU)" in out and "cortex-m3 (soft float)" in out
    assert "instructions per fjr_step" in out and "painted" in out and "flash" in out


def test_the_uart_transport_gives_the_same_ticks(firmware2, tmp_path, robot2, gains2, rng):
    """The byte-wise UART link (what a board without a probe has) returns what the semihosting one does."""
    uart = build_firmware(firmware2.work.parent / "ctl", tmp_path / "uart", Board.CORTEX_M4, Transport.UART)
    states = rng.uniform(-1, 1, (40, 4, 2))
    runs = []
    for fw in (firmware2, uart):
        with TargetSession(fw) as target:
            assert target.reset(np.zeros(2), np.zeros(2)) == 0
            runs.append([target.step(*x) for x in states])
    for (rc_a, it_a, tau_a), (rc_b, it_b, tau_b) in zip(*runs):
        assert (rc_a, it_a) == (rc_b, it_b)
        np.testing.assert_array_equal(tau_a, tau_b)
