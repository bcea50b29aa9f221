"""Gains files: the paper's defaults, round trip, and every bad-input case."""

from __future__ import annotations

import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName, load_gains, paper_gains, save_gains


def test_paper_gains_are_the_papers():
    g = paper_gains(2)
    assert g.pbc_lse.Kp == (55.0, 16.0) and g.pbc_lse.KH == 125.0 and g.pbc_lse.rho == (0.8, 0.8)
    assert g.pbc_lse.Kd == (4.3, 0.5) and g.pbc_lse.S == (0.31, 0.13) and g.pbc_lse.Gamma == (16.0, 14.0)
    assert g.pbc_lse.Km == (3.2, 1.6) and g.pbc_lse.newton_tol == 0.001
    assert g.pbc.Kp == (85.0, 45.0) and g.pbc.Gamma == (16.0, 10.0) and g.pbc.Km == (3.6, 1.8)
    assert g.egc.Kp == (32.0, 28.0) and g.egc.Kd == (3.0, 1.8)
    assert g.pid.Kp == (17.0, 18.0) and g.pid.Ki == (8.0, 8.0) and g.pid.Kd == (1.5, 1.8)


def test_extension_to_more_joints():
    g = paper_gains(3)
    assert g.pbc.Kp == (85.0, 45.0, 45.0)
    assert paper_gains(1).pid.Ki == (8.0,)


def test_round_trip(tmp_path):
    path = tmp_path / "g.toml"
    save_gains(paper_gains(2), path)
    assert load_gains(path) == paper_gains(2)
    assert not path.with_name("g.toml.tmp").exists()


BAD = {
    "negative": ("[pbc]\nKp=[-1.0, 2.0]\nKd=[1.0,1.0]\nS=[1.0,1.0]\nGamma=[1.0,1.0]\nKm=[1.0,1.0]\n", "pbc.Kp", "> 0"),
    "zero scalar": ("[pbc_lse]\nKp=[1.0]\nKd=[1.0]\nS=[1.0]\nGamma=[1.0]\nKm=[1.0]\nrho=[1.0]\nKH=0\n", "pbc_lse.KH",
                    "> 0"),
    "nan": ("[egc]\nKp=[nan, 1.0]\nKd=[1.0, 1.0]\n", "egc.Kp", "finite"),
    "unknown table": ("[lqrr]\nK=[1.0]\n", "lqrr", "unknown table"),
    "unknown lqr weight": ("[lqr]\nK=[1.0]\n", "lqr.K", "unknown gain"),
    "negative damping": ("[torque_fb]\nKp=[1.0]\nKd=[1.0]\nB=[1.0]\nD=[-0.1]\n", "torque_fb.D", ">= 0"),
    "Q not 4n": ("[lqr]\nQ=[1.0, 1.0, 1.0]\nR=[1.0]\n", "lqr", "per-state gains have 4 entries"),
    "unknown gain": ("[egc]\nKp=[1.0]\nKd=[1.0]\nKi=[1.0]\n", "egc.Ki", "unknown gain"),
    "missing gain": ("[pid]\nKp=[1.0]\nKd=[1.0]\n", "pid.Ki", "missing"),
    "scalar for vector": ("[egc]\nKp=1.0\nKd=[1.0]\n", "egc.Kp", "one entry per joint"),
    "ragged": ("[egc]\nKp=[1.0, 2.0]\nKd=[1.0]\n", "egc", "different lengths"),
    "bad newton iter": ("[pbc]\nKp=[1.0]\nKd=[1.0]\nS=[1.0]\nGamma=[1.0]\nKm=[1.0]\nnewton_max_iter=0\n",
                        "pbc.newton_max_iter", "integer"),
    "string": ("[egc]\nKp=['a']\nKd=[1.0]\n", "egc.Kp", "must be a number"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_gains_refused(tmp_path, case):
    text, field, reason = BAD[case]
    path = tmp_path / "g.toml"
    path.write_text(text)
    with pytest.raises(FJRInputError) as info:
        load_gains(path)
    msg = str(info.value)
    assert msg.startswith(str(path)) and field in msg and reason in msg


def test_wrong_length_for_robot_and_missing_law(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text("[egc]\nKp=[1.0, 2.0, 3.0]\nKd=[1.0, 1.0, 1.0]\n")
    gains = load_gains(path)
    with pytest.raises(FJRInputError, match="has 3 entries but the robot has 2 joints"):
        gains.for_law(LawName.EGC, 2)
    with pytest.raises(FJRInputError, match=r"no \[pid\] table"):
        gains.for_law("pid", 3)
