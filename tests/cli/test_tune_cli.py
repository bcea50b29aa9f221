"""``fjr tune`` end to end on the tiny study: files, report, resume, and refused input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from repo_paths import TUNING

from fjr_symbolic.cli import main
from fjr_symbolic.gains import load_gains, paper_gains

TINY = str(TUNING / "tiny_2dof.toml")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("tune")
    assert main(["tune", "--study", TINY, "--out", str(d / "g.toml"), "--quiet", "--budget", "64"]) == 0
    return d


def test_writes_gains_report_plot_and_checkpoint(run_dir: Path) -> None:
    gains = load_gains(run_dir / "g.toml")
    paper = paper_gains(2)
    assert gains.pbc_lse != paper.pbc_lse
    assert (gains.pbc, gains.egc, gains.pid) == (paper.pbc, paper.egc, paper.pid)  # other tables kept
    assert gains.pbc_lse.Kd == paper.pbc_lse.Kd and gains.pbc_lse.KH == paper.pbc_lse.KH  # untuned: kept
    assert gains.pbc_lse.Kp != paper.pbc_lse.Kp
    report = (run_dir / "g.md").read_text()
    for needle in ("held-out", "certified decay", "paper/tuning", "tuned/held-out", "amp [rad]", "lives in",
                   "scope of the certificate: local", "blind to K_H and rho"):
        assert needle in report
    assert (run_dir / "g.png").stat().st_size > 10_000
    with np.load(run_dir / "g.toml.pbc_lse.ckpt.npz") as d:
        assert int(d["sizes"].sum()) == 64


def test_the_tuned_gains_file_feeds_the_simulator(run_dir: Path) -> None:
    assert main(["simulate", "--gains", str(run_dir / "g.toml"), "--duration", "0.2"]) == 0


def test_truncated_checkpoint_resumes_to_the_same_gains(run_dir: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    """A run killed after its first batch leaves a one-batch checkpoint; --resume completes it."""
    ck = tmp_path / "g.toml.pbc_lse.ckpt.npz"
    with np.load(run_dir / "g.toml.pbc_lse.ckpt.npz") as d:
        first = int(d["sizes"][0])
        np.savez(ck, X=d["X"][:first], F=d["F"][:first], sizes=d["sizes"][:1], meta=d["meta"])
    capsys.readouterr()
    assert main(["tune", "--study", TINY, "--out", str(tmp_path / "g.toml"), "--quiet", "--budget", "64",
                 "--resume", "--no-plot"]) == 0
    assert f"({first} replayed from the checkpoint)" in capsys.readouterr().out
    assert (tmp_path / "g.toml").read_text() == (run_dir / "g.toml").read_text()


def test_resume_of_another_run_is_refused(run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    shutil.copy(run_dir / "g.toml.pbc_lse.ckpt.npz", tmp_path / "g.toml.pbc_lse.ckpt.npz")
    status = main(["tune", "--study", TINY, "--out", str(tmp_path / "g.toml"), "--quiet", "--budget", "64",
                   "--seed", "8", "--resume", "--no-plot"])
    assert status == 2
    assert "another run" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "message"), [
    (["--budget", "0"], "--budget"),
    (["--budget", "8"], "budget"),           # less than two generations even of the smallest population
    (["--workers", "0"], "--workers"),
    (["--seed", "-1"], "--seed"),
    (["--out", "/nonexistent/dir/g.toml"], "--out"),
])
def test_bad_arguments_exit_2(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tune", "--study", TINY, "--quiet", "--no-plot", *args]) == 2
    assert message in capsys.readouterr().err


def test_bad_study_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "s.toml"
    bad.write_text((TUNING / "tiny_2dof.toml").read_text().replace("budget = 32", "budget = 32\ncolour = 1"))
    assert main(["tune", "--study", str(bad), "--out", str(tmp_path / "g.toml"), "--quiet"]) == 2
    assert "colour" in capsys.readouterr().err
