"""A real spatial arm (SO-100 of example-robot-data, 5 joints) through the fjr commands (issue 12).

The slow test runs model, verify, simulate and codegen on the 5-joint SO-100 and tune (tiny
budget) on its first 3 joints; it takes about a minute with the C compiles.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from repo_paths import DATA
from urdf_helpers import write_panda_robot, write_planar_urdf_robot, write_so100_robot

from fjr_symbolic.cli import main
from fjr_symbolic.gains import LawName, load_gains
from fjr_symbolic.laws import build_law_function
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import builtin_robot_path, load_robot

DATA = DATA / "urdf"
SO100_QD = "0.3,-0.4,0.5,0.3,0.2"


def test_model_cli_panda_prints_both_a1_bounds(tmp_path, capsys):
    robot = write_panda_robot(tmp_path)
    assert main(["model", "--robot", str(robot), "--qd", "0.3,-0.4,0.2,-1.8,0.1,1.5,0.5"]) == 0
    out = capsys.readouterr().out
    assert "rigorous trigonometric bound" in out and "(sampled)" in out
    assert "locked at 0: panda_finger_joint1, panda_finger_joint2" in out


def test_compare_cli_accepts_a_urdf_robot(tmp_path, capsys):
    """The four laws on the planar chain written as a URDF (short, interpreted)."""
    robot = write_planar_urdf_robot(load_robot(builtin_robot_path("nankai_2dof")), tmp_path)
    assert main(["compare", "--robot", str(robot), "--case", "nominal", "--duration", "0.3",
                 "--backend", "interpreted"]) == 0
    assert "pbc_lse" in capsys.readouterr().out.lower()


@pytest.mark.slow
@pytest.mark.needs_cc
def test_so100_through_model_verify_simulate_tune_codegen(tmp_path, capsys, fresh_cache):
    from fjr_symbolic.target.host import ControllerLib, compile_shared

    robot = str(write_so100_robot(tmp_path))
    gains = str(DATA / "so100_gains.toml")
    assert main(["model", "--robot", robot, "--qd", SO100_QD]) == 0
    assert main(["verify", "--robot", robot, "--gains", gains, "--samples", "300"]) == 0
    assert "PASSED" in capsys.readouterr().out
    sim_json = tmp_path / "sim.json"
    assert main(["simulate", "--robot", robot, "--gains", gains, "--qd", SO100_QD, "--duration", "1.0",
                 "--json", str(sim_json)]) == 0
    doc = json.loads(sim_json.read_text())
    assert max(j["e_ss"] for j in doc["joints"]) < 0.1  # it moves towards q_d
    # tune on the first 3 joints (the common-Lyapunov LMI of the 5-joint loop costs minutes)
    tuned = tmp_path / "tuned.toml"
    robot3 = str(write_so100_robot(tmp_path, joints=3))
    assert main(["tune", "--robot", robot3, "--gains", str(DATA / "so100_3_gains.toml"), "--study",
                 str(DATA / "so100_study.toml"), "--out", str(tuned), "--no-plot", "--quiet", "--workers", "1"]) == 0
    assert "certified decay rate" in capsys.readouterr().out
    assert load_gains(tuned).pbc_lse.Kp != load_gains(DATA / "so100_3_gains.toml").pbc_lse.Kp
    out = tmp_path / "c"
    assert main(["codegen", "--robot", robot, "--gains", gains, "--qd", SO100_QD, "--out", str(out)]) == 0
    lib = ControllerLib(compile_shared(out, out / "libfjr.so"), 5, "pbc_lse")
    # the generated C law equals the CasADi law of the same model at random states
    g = load_gains(gains).pbc_lse
    law = build_law_function(build_model(load_robot(robot)), LawName.PBC_LSE, newton_cap=8)
    p = lib.default_params()
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(-1, 1, 5)
        args = (q, q + rng.uniform(-0.05, 0.05, 5), rng.uniform(-1, 1, 5), rng.uniform(-1, 1, 5),
                rng.uniform(-0.1, 0.1, 5), q)
        _, qbar, tau, _ = lib.law_call(p, *args)
        ref = law.call({k: v for k, v in {"q": args[0], "theta": args[1], "dq": args[2], "dtheta": args[3], "z": args[4],
                        "qbar0": args[5], "qd": np.array([float(x) for x in SO100_QD.split(",")]),
                        **{k: np.asarray(v, dtype=float) for k, v in g.arrays().items()}, "KH": g.KH,
                        "newton_tol": g.newton_tol, "newton_max_iter": g.newton_max_iter}.items()
                        if k in law.name_in()})
        np.testing.assert_allclose(tau, np.array(ref["tau"]).ravel(), rtol=1e-10, atol=1e-10)
