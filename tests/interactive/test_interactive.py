"""The tuning panel (fjr_symbolic.interactive): its callback, driven without a browser, against `fjr simulate`
and `fjr codegen`; the slider ranges against the study; the buttons."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

pytest.importorskip("ipywidgets")

from fjr_symbolic.cli import main
from fjr_symbolic.gains import LawName, load_gains, paper_gains, save_gains
from fjr_symbolic.interactive import TuningPanel, gains_with, shipped_tuned_gains_path, slider_specs
from fjr_symbolic.sim import law_modes
from fjr_symbolic.tune import default_study_path, load_study

RTOL_CSV = 1e-9      # the CSV has 10 significant digits
RTOL_JSON = 1e-12    # the JSON has Python's shortest repr of each index: the same run, the same numbers


@pytest.fixture(scope="module")
def panel(robot2, gains2, fresh_cache) -> TuningPanel:
    return TuningPanel(robot2, gains2, compare=LawName.PBC)


def _fjr_simulate(tmp_path: Path, gains_file: Path, law: str, flags: list[str]) -> tuple[np.ndarray, dict]:
    csv, js = tmp_path / f"{law}.csv", tmp_path / f"{law}.json"
    assert main(["simulate", "--law", law, "--gains", str(gains_file), "--csv", str(csv), "--json", str(js),
                 *flags]) == 0
    return np.loadtxt(csv, delimiter=",", skiprows=1), json.loads(js.read_text())


def _panel_lines(panel: TuningPanel, law: LawName) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, q (n, T), tau (n, T) as the figure holds them."""
    n = panel.robot.n
    q = np.array([panel.view.q_lines[law, i].get_ydata() for i in range(n)])
    tau = np.array([panel.view.tau_lines[law, i].get_ydata() for i in range(n)])
    return np.asarray(panel.view.q_lines[law, 0].get_xdata()), q, tau


def _assert_indexes_equal(got: dict, want: dict) -> None:
    assert got["saturated_fraction"] == pytest.approx(want["saturated_fraction"], rel=RTOL_JSON, abs=0)
    assert got["effort"] == pytest.approx(want["effort"], rel=RTOL_JSON, abs=0)
    for gj, wj in zip(got["joints"], want["joints"], strict=True):
        for key, value in wj.items():
            assert (gj[key] is None) == (value is None), key
            if value is not None:
                assert gj[key] == pytest.approx(value, rel=RTOL_JSON, abs=1e-15), key


@pytest.mark.parametrize("moves, flags", [
    ({"Kp[1]": 40.0}, []),
    ({"KH": 60.0, "qd[2]": 0.3}, ["--qd", "0.6,0.3"]),
    ({"Gamma[2]": 9.0, "disturbance": True}, ["--case", "disturbance"]),
    ({"rho[1]": 2.5, "encoders": False}, ["--ideal"]),
], ids=["Kp1", "KH-qd", "disturbance", "ideal"])
def test_callback_figure_and_indexes_equal_fjr_simulate(panel, gains2, tmp_path, moves, flags):
    panel.reset()
    panel.disturbance.value, panel.encoders.value = False, True
    panel.set("qd[1]", 0.6)
    panel.set("qd[2]", 0.5)
    before_q = _panel_lines(panel, LawName.PBC_LSE)[1].copy()
    before = panel.indexes.to_dict()
    for key, value in moves.items():
        if key in ("disturbance", "encoders"):
            getattr(panel, key).value = value
        else:
            panel.set(key, value)
    # the sliders moved the gains they name, and nothing else (checked against the paper's gains directly)
    want_gains = gains2.pbc_lse
    for key, value in moves.items():
        if m := re.fullmatch(r"(\w+)\[(\d)\]", key):
            if m[1] != "qd":
                vec = list(getattr(want_gains, m[1]))
                vec[int(m[2]) - 1] = value
                want_gains = dataclasses.replace(want_gains, **{m[1]: tuple(vec)})
        elif key not in ("disturbance", "encoders"):
            want_gains = dataclasses.replace(want_gains, **{key: value})
    assert panel.gains() == want_gains
    # the figure's data and the indexes changed
    after_q = _panel_lines(panel, LawName.PBC_LSE)[1]
    assert np.max(np.abs(after_q - before_q)) > 1e-4
    assert panel.indexes.to_dict() != before
    # and equal `fjr simulate` with a gains file holding those gains (written here, not by the panel)
    gains_file = tmp_path / "gains.toml"
    save_gains(dataclasses.replace(gains2, pbc_lse=want_gains), gains_file)
    for law in (LawName.PBC_LSE, LawName.PBC):
        table, indexes = _fjr_simulate(tmp_path, gains_file, law.value, flags)
        t, q, tau = _panel_lines(panel, law)
        n = panel.robot.n
        np.testing.assert_allclose(t, table[:, 0], rtol=RTOL_CSV, atol=1e-12)
        np.testing.assert_allclose(q, table[:, 1:1 + n].T, rtol=RTOL_CSV, atol=1e-12)
        np.testing.assert_allclose(tau, table[:, 1 + 4 * n:1 + 5 * n].T, rtol=RTOL_CSV, atol=1e-12)
        _assert_indexes_equal(panel.metrics[law].to_dict(), indexes)


def test_the_modes_are_the_law_modes_of_the_current_gains(panel, robot2):
    panel.reset()
    panel.set("Km[1]", 1.0)
    want = law_modes(robot2, LawName.PBC_LSE, panel.gains(), (panel.values()["qd[1]"], panel.values()["qd[2]"]))
    got = panel.modes[LawName.PBC_LSE]
    assert got is not None
    np.testing.assert_allclose([m.eigenvalue for m in got], [m.eigenvalue for m in want], rtol=1e-12, atol=1e-14)
    assert "decay rate" in panel.tables.value and f"{got[0].decay_rate:.4g}" in panel.tables.value


def test_save_button_writes_a_gains_file_fjr_codegen_accepts(panel, gains2, tmp_path):
    panel.reset()
    panel.set("Kp[1]", 40.0)
    panel.set("KH", 80.0)
    panel.path.value = str(tmp_path / "panel.toml")
    panel.save_button.click()
    saved = load_gains(tmp_path / "panel.toml")
    assert saved.pbc_lse == dataclasses.replace(gains2.pbc_lse, Kp=(40.0, gains2.pbc_lse.Kp[1]), KH=80.0)
    assert saved.pbc == gains2.pbc and saved.egc == gains2.egc and saved.pid == gains2.pid
    out = tmp_path / "c"
    assert main(["codegen", "--gains", str(tmp_path / "panel.toml"), "--out", str(out)]) == 0
    code = (out / "fjr_controller.c").read_text()
    assert re.search(r"p->Kp\[0\] = 40(\.0*)?;", code) and re.search(r"p->KH = 80(\.0*)?;", code)


def test_save_to_a_directory_is_a_status_line_not_a_traceback(panel, tmp_path):
    assert panel.save(tmp_path) is None
    assert "not saved" in panel.status.value and "directory" in panel.status.value


def test_reset_and_load_buttons(panel, gains2, robot2):
    panel.set("Kp[1]", 33.0)
    panel.load_button.click()
    tuned = load_gains(REPO / "tuning" / "paper_2dof_tuned_gains.toml")
    assert panel.gains() == dataclasses.replace(tuned.pbc_lse, source=panel.gains().source)
    assert panel.compare_gains == tuned.pbc
    assert panel.last_results[LawName.PBC].t.size and "loaded" in panel.status.value
    panel.reset_button.click()
    assert panel.gains() == paper_gains(robot2.n).pbc_lse and panel.compare_gains == gains2.pbc


def test_load_of_a_bad_file_is_a_status_line(robot2, gains2, tmp_path, fresh_cache):
    bad = tmp_path / "bad.toml"
    bad.write_text(re.sub(r"(?m)^Kp = .*$", "Kp = [1.0, -2.0]", gains2.pbc_lse.to_toml()))
    panel = TuningPanel(robot2, gains2, tuned=bad)
    before = panel.gains()
    panel.load_tuned()
    assert "not loaded" in panel.status.value and "Kp" in panel.status.value
    assert panel.gains() == before


def test_shipped_tuned_gains_are_the_repository_copy():
    assert shipped_tuned_gains_path().read_bytes() == (REPO / "tuning" / "paper_2dof_tuned_gains.toml").read_bytes()


def test_slider_ranges_are_the_study_bounds(gains2):
    study = load_study(default_study_path())
    specs = {s.key: s for s in slider_specs(LawName.PBC_LSE, gains2.pbc_lse, study)}
    for b in study.tune:
        for j, (lo, hi) in enumerate(zip(b.lower, b.upper)):
            s = specs[b.name if len(b.lower) == 1 and b.name == "KH" else f"{b.name}[{j + 1}]"]
            assert (s.lower, s.upper, s.log, s.from_study) == (lo, hi, b.log, True)
    assert "newton_tol" not in specs and "newton_max_iter" not in specs


def test_gains_outside_the_study_widen_the_slider(panel):
    lower = panel.specs["Kp[1]"].lower
    panel.set("Kp[1]", lower / 4)
    assert panel.specs["Kp[1]"].lower <= lower / 4 and panel.gains().Kp[0] == lower / 4
    assert panel.sliders["Kp[1]"].min <= math.log10(lower / 4)
    panel.reset()


def test_a_law_without_study_bounds_gets_a_decade_either_side(gains2):
    specs = slider_specs(LawName.PID, gains2.pid, None)
    ki = {s.key: s for s in specs}["Ki[1]"]
    assert ki.lower == pytest.approx(gains2.pid.Ki[0] / 10) and ki.upper == pytest.approx(gains2.pid.Ki[0] * 10)
    assert not ki.from_study and ki.log


def test_gains_with_refuses_an_unknown_slider(gains2):
    from fjr_symbolic.errors import FJRInputError
    with pytest.raises(FJRInputError, match="Ki"):
        gains_with(gains2.pbc_lse, {"Ki[1]": 1.0})
    with pytest.raises(FJRInputError, match="Kp"):
        gains_with(gains2.pbc_lse, {"Kp[1]": -1.0})


def test_a_diverging_loop_says_so_and_recovers(robot2, gains2, fresh_cache):
    # no torque limit and a motor damping far too stiff for the 1 kHz loop: the PID (53) run blows up
    free = dataclasses.replace(robot2, joints=tuple(
        dataclasses.replace(j, drive=dataclasses.replace(j.drive, torque_limit=math.inf)) for j in robot2.joints))
    panel = TuningPanel(free, gains2, law=LawName.PID)
    assert "diverged" not in panel.status.value and math.isfinite(panel.indexes.joints[0].amp)
    with np.errstate(all="ignore"):
        panel.set("Kd[1]", 1e4)
    assert all(math.isnan(j.amp) for j in panel.indexes.joints)
    assert "diverged" in panel.status.value and "NaN" in panel.tables.value
    panel.set("Kd[1]", gains2.pid.Kd[0])
    assert "diverged" not in panel.status.value and math.isfinite(panel.indexes.joints[0].amp)


def test_the_figure_is_a_png_of_the_current_run(panel):
    panel.reset()
    first = panel.png
    panel.set("Kd[1]", 2.0)
    assert panel.image.value == panel.png and panel.png[:8] == b"\x89PNG\r\n\x1a\n" and panel.png != first
    assert panel.last_seconds > 0


def test_the_cached_layers_give_the_pixels_of_a_full_render(robot2, gains2, fresh_cache, rng):
    """After any move the blitted canvas (axes layer, overlay, tuned lines) equals a fresh full render."""
    panel = TuningPanel(robot2, gains2, compare=LawName.PBC)
    keys = [*panel.specs, "qd[1]", "qd[2]"]
    partial = []
    original = panel.view._band
    panel.view._band = lambda ax: (partial.append(ax), original(ax))[1]
    try:
        for step in range(12):
            key = "qd[1]" if step == 0 else keys[rng.integers(len(keys))]
            if step == 0:
                panel.set(key, 1.4)  # past the q axis' limits: a partial render of that band
            elif key.startswith("qd"):
                panel.set(key, float(rng.uniform(0.2, 0.9)))
            else:
                s = panel.specs[key]
                panel.set(key, s.lower * (s.upper / s.lower) ** rng.uniform())
            blitted = np.asarray(panel.view.canvas.buffer_rgba()).copy()
            panel.view._axes_layer = None
            panel.view.draw()
            np.testing.assert_array_equal(blitted, np.asarray(panel.view.canvas.buffer_rgba()), err_msg=key)
    finally:
        panel.view._band = original
    assert partial, "no move changed an axis' limits: the partial render was not exercised"


def test_another_robot_gets_free_sliders_and_no_shipped_tuned_gains(robot3, fresh_cache, tmp_path):
    panel = TuningPanel(robot3, paper_gains(3))
    assert [k for k in panel.sliders if k.startswith("qd")] == ["qd[1]", "qd[2]", "qd[3]"]
    assert panel.scenario().qd == (0.6, 0.5, 0.4)          # fjr simulate's default set point for 3 joints
    assert not any(s.from_study for s in panel.specs.values()) and panel.tuned is None
    assert panel.last_result.q.shape[0] == 3 and all(math.isfinite(j.e_ss) for j in panel.indexes.joints)
    panel.path.value = str(tmp_path / "absent.toml")
    panel.load_tuned()
    assert "not loaded" in panel.status.value


def test_the_shipped_tuned_gains_only_for_the_built_in_robot(robot2, gains2, fresh_cache):
    assert TuningPanel(robot2, gains2).tuned == shipped_tuned_gains_path()
    softer = dataclasses.replace(robot2, joints=(robot2.joints[0], dataclasses.replace(
        robot2.joints[1], drive=dataclasses.replace(robot2.joints[1].drive, stiffness=0.9 * robot2.joints[1].drive.stiffness))))
    assert softer.name == robot2.name and TuningPanel(softer, gains2).tuned is None


def test_the_png_decodes_to_the_canvas_pixels(panel):
    import io

    from PIL import Image
    panel.set("Kd[2]", 0.7)
    decoded = np.asarray(Image.open(io.BytesIO(panel.png)).convert("RGB"))
    np.testing.assert_array_equal(decoded, np.asarray(panel.view.canvas.buffer_rgba())[..., :3])
    assert decoded.shape[:2] == panel.view.canvas.get_width_height()[::-1]
