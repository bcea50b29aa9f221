"""The package as a user installs it: package data, a non-editable install used from elsewhere, bad files."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from repo_paths import REPO

from fjr_symbolic.cli import main
from fjr_symbolic.tune import default_study_path, load_study


def test_shipped_study_is_the_tuning_copy() -> None:
    """The package-data study is byte-identical to the user-facing copy in tuning/."""
    assert default_study_path().read_bytes() == (REPO / "tuning" / "paper_2dof.toml").read_bytes()
    import fjr_symbolic
    package = Path(fjr_symbolic.__file__).resolve().parent
    assert default_study_path().resolve().is_relative_to(package)   # package data, not the source tree's tuning/


def test_non_utf8_study_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "latin1_study.toml"
    bad.write_bytes((REPO / "tuning" / "tiny_2dof.toml").read_bytes() + b"\n# caf\xe9\n")
    assert main(["tune", "--study", str(bad), "--out", str(tmp_path / "g.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"fjr: {bad}: <file>: is not UTF-8 text"] or (len(err) == 1 and "is not UTF-8 text" in err[0])
    assert "Traceback" not in "\n".join(err)
    assert not list(tmp_path.glob("g.toml*"))


def test_small_budget_shrinks_the_population_and_keeps_two_generations() -> None:
    study = load_study(None)
    small = study.with_overrides(budget=30)
    assert small.optimiser.popsize * small.dimension * 2 <= 30 < study.optimiser.popsize * study.dimension * 2
    assert study.with_overrides(budget=5000).optimiser == study.optimiser


@pytest.mark.slow
def test_non_editable_install_runs_tune_and_report_from_elsewhere(tmp_path: Path) -> None:
    """``pip install .`` (not editable) into a fresh venv; ``fjr tune`` and ``fjr report`` from another directory.

    The venv reuses this environment's third-party packages through a ``.pth`` line (no network),
    but gets its own, non-editable copy of fjr-workbench built from the repository.
    """
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    vpy = venv / "bin" / "python"
    site = Path(subprocess.run([str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "parent_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    build = tmp_path / "src"
    subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(REPO), str(build)], check=True) \
        if (REPO / ".git").exists() and _clean(REPO) else _copy_tree(REPO, build)
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1",
           "FJR_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("PYTHONPATH", None)
    subprocess.run([str(vpy), "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", str(build)],
                   check=True, env=env, cwd=tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run([str(vpy), "-c", "import fjr_symbolic; print(fjr_symbolic.__file__)"], check=True,
                           capture_output=True, text=True, cwd=work, env=env).stdout.strip()
    assert Path(where).is_relative_to(venv), where          # the installed copy, not the source tree
    fjr = venv / "bin" / "fjr"
    tune = subprocess.run([str(fjr), "tune", "--budget", "30", "--workers", "1", "--quiet", "--no-plot"],
                          capture_output=True, text=True, cwd=work, env=env, timeout=600)
    assert tune.returncode == 0, tune.stderr
    assert (work / "tuned_gains.toml").exists() and "simulator backend:" in tune.stderr
    report = subprocess.run([str(fjr), "report", "--budget", "30", "--out", "rep"], capture_output=True, text=True,
                            cwd=work, env=env, timeout=900)
    assert report.returncode == 0, report.stderr[-3000:]
    assert (work / "rep" / "index.html").exists() and (work / "rep" / "report.md").exists()


def _clean(repo: Path) -> bool:
    """True when the work tree has no uncommitted changes (then a clone is what would be installed)."""
    out = subprocess.run(["git", "-C", str(repo), "status", "--porcelain"], capture_output=True, text=True)
    return out.returncode == 0 and not out.stdout.strip()


def _copy_tree(src: Path, dst: Path) -> None:
    """The source files a build needs (the work tree, uncommitted changes included; no venv or caches)."""
    import shutil
    skip_top = {".venv", ".git", "build", "report", ".pytest_cache"}

    def ignore(directory: str, names: list[str]) -> set[str]:
        top = Path(directory) == src
        return {n for n in names if (top and n in skip_top) or n == "__pycache__" or n.endswith(".egg-info")}

    shutil.copytree(src, dst, ignore=ignore)
