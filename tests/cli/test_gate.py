"""The gate between tuning and firmware (issue 25): fjr codegen, simulate --pil and report consult fjr verify.

The case of the issue: a 3-joint arm and gains whose Kd_i/Kp_i is below dt/2 on every joint.  fjr verify
rejects them (proxy_discretisation), and now every command that would build firmware from them refuses too,
with one line naming the obligation, its figure and the fix, exit status 2, nothing written; with
--allow-unverified the C is written with an UNVERIFIED banner.  Verified gains get the record (both
SHA-256 digests, computed here with hashlib from the files) in the header."""

from __future__ import annotations

import hashlib
import time
from dataclasses import replace
from pathlib import Path

import pytest

from fjr_symbolic.cli import main
from fjr_symbolic.gains import load_gains, paper_gains, save_gains
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.verify import verdict

ROBOT3 = builtin_robot_path("planar_3dof")
pytestmark = pytest.mark.usefixtures("fresh_cache")        # the verdicts of this module, and only those


def _bad(tmp_path_factory, n: int) -> Path:
    """The paper's gains on n joints with Kd_i / Kp_i = 3.6e-4, 3.1e-4, ... s < dt/2 = 5e-4 s on every joint."""
    g = paper_gains(n)
    lse = replace(g.pbc_lse, Kd=(0.02,) + (0.005,) * (n - 1))
    path = tmp_path_factory.mktemp("gate") / f"bad{n}.toml"
    save_gains(g.with_gains(lse), path)
    return path


@pytest.fixture(scope="module")
def bad_gains(tmp_path_factory) -> Path:
    """The case of the issue: 3 joints."""
    return _bad(tmp_path_factory, 3)


@pytest.fixture(scope="module")
def bad2(tmp_path_factory) -> Path:
    """The same on the built-in 2-joint robot (cheaper to verify, for the other commands)."""
    return _bad(tmp_path_factory, 2)


@pytest.fixture(scope="module")
def good_gains(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("gate") / "good3.toml"
    save_gains(paper_gains(3), path)
    return path


def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _first_comment(header: str) -> str:
    return header[:header.index("*/")]


def test_verify_rejects_them(bad_gains, capsys) -> None:
    assert main(["verify", "--robot", str(ROBOT3), "--gains", str(bad_gains)]) == 1
    err = capsys.readouterr().err
    assert "proxy_discretisation FAILED" in err and "Kd_2/Kp_2" in err and "--scheme implicit" in err


def test_codegen_refuses_them_and_writes_nothing(bad_gains, tmp_path, capsys) -> None:
    out = tmp_path / "c"
    assert main(["codegen", "--robot", str(ROBOT3), "--gains", str(bad_gains), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if "error:" in x]
    assert len(line) == 1 and "proxy_discretisation" in line[0] and str(bad_gains) in line[0]
    assert "contraction factor" in line[0] and "dt/2 = 0.0005 s" in line[0] and "--allow-unverified" in line[0]
    assert not out.exists()
    # an existing directory is left untouched
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["codegen", "--robot", str(ROBOT3), "--gains", str(bad_gains), "--out", str(out)]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_allow_unverified_writes_with_the_banner(bad_gains, tmp_path, capsys) -> None:
    out = tmp_path / "c"
    assert main(["codegen", "--robot", str(ROBOT3), "--gains", str(bad_gains), "--out", str(out),
                 "--allow-unverified"]) == 0
    first = _first_comment((out / "fjr_controller.h").read_text())
    assert first.startswith("/* UNVERIFIED") and "proxy_discretisation" in first
    assert "NOT VERIFIED" in first and _sha(bad_gains) in first and _sha(ROBOT3) in first
    readme = (out / "README.md").read_text()
    assert readme.startswith("> **UNVERIFIED") and "proxy_discretisation" in readme.split("\n#")[0]
    assert "UNVERIFIED" in capsys.readouterr().err


def test_verified_gains_carry_the_record(good_gains, tmp_path) -> None:
    out = tmp_path / "c"
    assert main(["codegen", "--robot", str(ROBOT3), "--gains", str(good_gains), "--out", str(out)]) == 0
    first = _first_comment((out / "fjr_controller.h").read_text())
    assert "UNVERIFIED" not in first
    assert f"robot file SHA-256 {_sha(ROBOT3)}" in first and f"gains file SHA-256 {_sha(good_gains)}" in first
    assert "law pbc_lse, dt 0.001 s, precision double, sensors encoders" in first
    assert "result: VERIFIED" in first
    assert _sha(good_gains) in (out / "README.md").read_text()


def test_the_verdict_is_cached_and_the_same(bad_gains) -> None:
    robot, gains = load_robot(ROBOT3), load_gains(bad_gains)
    first = verdict(robot, gains)                      # recorded by fjr verify above (if it ran), read by codegen
    t0 = time.perf_counter()
    v = verdict(robot, gains)
    assert v.cached and time.perf_counter() - t0 < 2.0 and v.to_dict() == first.to_dict()
    assert not v.passed and "proxy_discretisation" in [f.name for f in v.failed]
    assert v.gains_sha256 == _sha(bad_gains) and v.robot_sha256 == _sha(ROBOT3)


def test_the_cache_returns_what_a_recomputation_gives(bad2) -> None:
    robot, gains = load_robot(None), load_gains(bad2)
    first = verdict(robot, gains)
    again = verdict(robot, gains)
    fresh = verdict(robot, gains, cache=False)
    assert not first.cached and again.cached and not fresh.cached
    assert first.to_dict() == again.to_dict() == fresh.to_dict()
    # another key (the control period) is another record
    assert verdict(robot, gains, dt=2e-4).passed and not first.passed


def test_pil_refuses_them_before_building(bad2, tmp_path, capsys) -> None:
    """No QEMU needed: the gate comes first; no CSV is written."""
    csv = tmp_path / "pil.csv"
    assert main(["simulate", "--pil", "cortex-m4", "--gains", str(bad2), "--duration", "0.2", "--csv",
                 str(csv)]) == 2
    assert "proxy_discretisation" in capsys.readouterr().err and not csv.exists()


def test_report_refuses_them_before_writing(bad2, tmp_path, capsys) -> None:
    out = tmp_path / "rep"
    assert main(["report", "--gains", str(bad2), "--out", str(out), "--budget", "130"]) == 2
    assert "proxy_discretisation" in capsys.readouterr().err and not out.exists()
