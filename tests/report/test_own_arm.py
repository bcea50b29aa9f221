"""``fjr report --robot PRIOR --log A --validate B`` on a 3-joint arm never seen in development (issue 21).

The arm and its logs are ``tests/data/own_arm`` (made once by the simulator, seed 2101).  One run of
the whole path with a small budget: identify, study init, tune, verify, robustness, codegen; then
the files it wrote are checked from outside -- the identified robot keeps the prior's sensors,
each field's mark agrees with an independent rank test of the regressor, ``fjr verify`` passes
the tuned gains on the identified robot, and the generated folder builds on its own.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

from fjr_symbolic.cli import main
from fjr_symbolic.identify import build_regressor
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import load_study

ARM = REPO / "tests" / "data" / "own_arm"
PRIOR = ARM / "arm3_prior.toml"
BUDGET = 40
"""Two generations of the 19 PBC-LSE gains of a 3-joint arm (the smallest budget a study accepts is 38)."""


@pytest.fixture(scope="module")
def own_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("own_arm")
    status = main(["report", "--robot", str(PRIOR), "--log", str(ARM / "arm3_A.csv.gz"), "--validate",
                   str(ARM / "arm3_B.csv.gz"), "--budget", str(BUDGET), "--out", str(out)])
    assert status == 0
    return out


def test_the_report_has_every_stage(own_report: Path) -> None:
    md = (own_report / "report.md").read_text()
    for title in ("Identification from logs", "The tuning study (fjr study init)", "Gain tuning (fjr tune)",
                  "Verification of the stability proof", "Robustness of the tuned gains",
                  "The generated C", "Processor in the loop", "How long each stage took"):
        assert title in md, title
    assert "Table 1 - case 1" not in md  # the paper's comparison is about the paper's arm only
    # PIL (a float build) is printed beside what fjr verify --precision single says of that same build
    pil = md[md.index("## Processor in the loop"):]
    assert re.search(r"`fjr verify --precision single` on this float build: (NOT )?VERIFIED", pil), pil[:400]
    assert f"budget {BUDGET}:" in md
    for name in ("identified_robot.toml", "study.toml", "tuned_gains.toml", "index.html"):
        assert (own_report / name).exists(), name


def test_the_generated_study_is_for_three_joints_and_holds_its_set_point(own_report: Path) -> None:
    study = load_study(own_report / "study.toml")
    robot = load_robot(own_report / "identified_robot.toml")
    assert study.n == 3 and all(len(b.lower) in (1, 3) for b in study.tune)
    qd = np.array(study.scenarios[0].qd)
    # the static torque of a planar chain hanging at q = 0, by hand: g_i = sum_{k >= i} c_k sin(s_k)
    c = robot.gravity_coefficients()
    s = np.cumsum(qd)
    g = np.array([np.sum(c[i:] * np.sin(s[i:])) for i in range(3)])
    assert np.all(np.abs(g) <= 0.5 * robot.vector("torque_limit") + 1e-9)


def test_identified_file_keeps_the_sensors_and_the_measured_fields(own_report: Path) -> None:
    prior = tomllib.loads(PRIOR.read_text())
    ident = tomllib.loads((own_report / "identified_robot.toml").read_text())
    assert ident["sensors"] == prior["sensors"]
    assert ident["sensors"]["velocity_filter"] == 0.002
    assert ident["friction_model"] == prior["friction_model"] and ident["gravity"] == prior["gravity"]
    for a, b in zip(ident["joint"], prior["joint"]):
        for key in ("link_length", "torque_limit", "gear_ratio"):
            assert a[key] == b[key], key
    logs = ident["identification"]["log"]
    assert [entry["use"] for entry in logs] == ["fit", "validation"]
    for entry, name in zip(logs, ("arm3_A.csv.gz", "arm3_B.csv.gz")):
        assert entry["sha256"] == hashlib.sha256((ARM / name).read_bytes()).hexdigest()
        assert len(entry["nrmse"]) == 3 and max(entry["nrmse"]) < 0.01


def _estimable(names: tuple[str, ...], Y: np.ndarray) -> set[str]:
    """Parameters j with e_j in the row space of Y (an SVD, not the base-parameter QR): separately identifiable.

    A column at round-off level (a parameter that does not move the torques, e.g. the base link's mass of a
    planar chain, whose dynamics see only its first and second moments) is no direction of the row space.
    """
    norms = np.linalg.norm(Y, axis=0)
    live = norms > 1e-9 * norms.max()
    Ys = Y[:, live] / norms[live]
    _, sv, vt = np.linalg.svd(Ys, full_matrices=False)
    basis = vt[sv > 1e-8 * sv[0]]
    inside = np.linalg.norm(basis, axis=0) > 1 - 1e-6
    return {str(name) for name, ok in zip(np.array(names)[live], inside) if ok}


def test_each_fields_mark_agrees_with_a_rank_test(own_report: Path) -> None:
    prior = load_robot(PRIOR)
    reg = build_regressor(prior)
    rng = np.random.default_rng(21)
    N, n = 400, prior.n
    states = [rng.uniform(-np.pi, np.pi, (n, N)), rng.normal(size=(n, N)), rng.normal(size=(n, N)),
              rng.uniform(-np.pi, np.pi, (n, N)), rng.normal(size=(n, N)), rng.normal(size=(n, N))]
    Y = np.asarray(reg.evaluate(*states)).reshape(-1, reg.p)
    est = _estimable(reg.names, Y)
    marks = tomllib.loads((own_report / "identified_robot.toml").read_text())["identification"]["marks"]

    def expect(*lumped: str) -> str:
        return "identified" if all(x in est for x in lumped) else "not separately identifiable"

    seen = set()
    for k in range(1, n + 1):
        want = {"link_length": "prior", "torque_limit": "prior", "gear_ratio": "prior",
                "link_mass": expect(f"link_mass_{k}"),
                "link_com": expect(f"link_mass_{k}", f"link_first_moment_{k}"),
                "link_inertia": expect(f"link_mass_{k}", f"link_first_moment_{k}", f"link_joint_inertia_{k}")}
        for key in ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb"):
            want[key] = expect(f"{key}_{k}")
        for key, mark in want.items():
            assert marks[f"joint[{k}].{key}"] == mark, (k, key)
            seen.add(f"joint[{k}].{key}")
    assert {"identified", "not separately identifiable", "prior"} <= {marks[s] for s in seen}
    assert marks["sensors"] == "prior" and marks["friction_model"] == "prior" and marks["gravity"] == "prior"


def test_tuned_gains_pass_fjr_verify_on_the_identified_robot(own_report: Path, capsys) -> None:
    qd = ",".join(repr(x) for x in load_study(own_report / "study.toml").scenarios[0].qd)
    assert main(["verify", "--robot", str(own_report / "identified_robot.toml"), "--gains",
                 str(own_report / "tuned_gains.toml"), "--qd", qd]) == 0
    captured = capsys.readouterr()
    assert "verdict: VERIFIED" in captured.out
    assert "fjr verify: checking the obligations of pbc_lse on arm3-prior-identified" in captured.err  # progress


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_the_generated_folder_builds_with_cmake_on_its_own(own_report: Path, tmp_path: Path) -> None:
    fw = own_report / "fw"
    assert (fw / "arm-none-eabi-gcc.cmake").exists() and (own_report / "fw_build" / "libfjr_controller.so").exists()
    readme = (fw / "README.md").read_text()
    assert "cmake -S . -B build" in readme and "velocity_filter" in readme and "gear_ratio" in readme
    copy = tmp_path / "fw"
    shutil.copytree(fw, copy)
    for cmd in (["cmake", "-S", str(copy), "-B", str(tmp_path / "b")], ["cmake", "--build", str(tmp_path / "b")]):
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stdout + res.stderr
