"""The optimiser driver on cheap analytic objectives: convergence, determinism, executors,
checkpoints, and a run killed mid-way then resumed to the same answer."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.tune.optimise import CheckpointMismatch, SearchSpace, load_checkpoint, optimise
from fjr_symbolic.tune.study import OptimiserSettings

TARGET = np.array([3.0, 0.2, 40.0])
SPACE = SearchSpace((0.1, 0.01, 1.0), (100.0, 10.0, 1000.0), (True, True, False))
SETTINGS = OptimiserSettings(popsize=6, polish="nelder-mead", polish_budget=60)


def bowl(X: np.ndarray) -> np.ndarray:
    """A separable bowl with its minimum (0) at TARGET; log-scaled in the first two scalars."""
    X = np.atleast_2d(X)
    u = np.c_[np.log10(X[:, :2]), X[:, 2] / 100.0]
    t = np.r_[np.log10(TARGET[:2]), TARGET[2] / 100.0]
    return np.sum((u - t) ** 2, axis=1) + 0.1 * np.sum(np.abs(u - t), axis=1)


def with_nan(X: np.ndarray) -> np.ndarray:
    f = bowl(X)
    f[X[:, 0] > 30] = np.nan
    return f


def test_search_space_round_trip_and_validation() -> None:
    x = np.array([[2.0, 0.5, 300.0], [0.1, 10.0, 1.0]])
    np.testing.assert_allclose(SPACE.to_physical(SPACE.to_internal(x)), x, rtol=1e-14)
    assert SPACE.internal_bounds()[0] == pytest.approx((-1.0, 2.0)) and SPACE.internal_bounds()[2] == (1.0, 1000.0)
    with pytest.raises(FJRInputError, match="space"):
        SearchSpace((1.0,), (0.5,), (False,))
    with pytest.raises(FJRInputError, match="log"):
        SearchSpace((0.0,), (1.0,), (True,))


def test_converges_on_an_analytic_objective() -> None:
    r = optimise(bowl, SPACE, SETTINGS, budget=18 * 25, seed=1, progress=False)
    np.testing.assert_allclose(r.x, TARGET, rtol=2e-2)
    assert r.fun < 1e-3 and r.fun <= r.fun_global
    assert 18 * 25 < r.evaluations <= 18 * 25 + SETTINGS.polish_budget + 1 and len(r.X) == r.evaluations
    assert np.all(np.diff(r.best_history) <= 0)  # best so far never gets worse
    assert r.fun == pytest.approx(float(bowl(r.x[None])[0]), rel=1e-12)


def test_budget_is_respected_and_validated() -> None:
    r = optimise(bowl, SPACE, OptimiserSettings(popsize=6, polish="none"), budget=18 * 4 + 5, seed=1, progress=False)
    assert r.evaluations == 18 * 4
    for bad in (0, 18, 1.5):
        with pytest.raises(FJRInputError, match="budget"):
            optimise(bowl, SPACE, SETTINGS, budget=bad, seed=1, progress=False)


def test_seeded_reproducible_and_seed_matters() -> None:
    s = OptimiserSettings(popsize=6, polish="none")
    a = optimise(bowl, SPACE, s, budget=18 * 5, seed=4, progress=False)
    b = optimise(bowl, SPACE, s, budget=18 * 5, seed=4, progress=False)
    c = optimise(bowl, SPACE, s, budget=18 * 5, seed=5, progress=False)
    np.testing.assert_array_equal(a.X, b.X)
    assert not np.array_equal(a.X, c.X)


def test_x0_is_in_the_initial_population() -> None:
    x0 = np.array([5.0, 1.0, 100.0])
    r = optimise(bowl, SPACE, OptimiserSettings(popsize=6, polish="none"), budget=36, seed=2, x0=x0, progress=False)
    assert np.any(np.all(np.isclose(r.X[:18], x0, rtol=1e-12), axis=1))


def test_non_finite_values_are_replaced() -> None:
    r = optimise(with_nan, SPACE, OptimiserSettings(popsize=6, polish="none"), budget=18 * 6, seed=0, progress=False)
    assert np.all(np.isfinite(r.F)) and r.F.max() == 1e30 and r.fun < 1e30


@pytest.mark.parametrize("kind", ["process-pool", "thread-pool", "own-pool"])
def test_executor_path_gives_the_in_process_answer(kind: str) -> None:
    s = OptimiserSettings(popsize=6, polish="nelder-mead", polish_budget=20)
    ref = optimise(bowl, SPACE, s, budget=18 * 4, seed=3, progress=False)
    if kind == "own-pool":
        r = optimise(bowl, SPACE, s, budget=18 * 4, seed=3, workers=2, progress=False)
    else:
        cls = ProcessPoolExecutor if kind == "process-pool" else ThreadPoolExecutor
        with cls(2) as ex:
            r = optimise(bowl, SPACE, s, budget=18 * 4, seed=3, executor=ex, workers=3, progress=False)
    np.testing.assert_array_equal(r.X, ref.X)
    np.testing.assert_array_equal(r.x, ref.x)


def test_checkpoint_replay_and_mismatch(tmp_path: Path) -> None:
    ck = tmp_path / "run.npz"
    s = OptimiserSettings(popsize=6, polish="none")
    a = optimise(bowl, SPACE, s, budget=18 * 5, seed=6, checkpoint=ck, progress=False, run_id="x")
    batches = load_checkpoint(ck, _meta_of(ck))
    assert sum(len(f) for _, f in batches) == a.evaluations
    assert not (tmp_path / "run.npz.tmp").exists()
    b = optimise(bowl, SPACE, s, budget=18 * 5, seed=6, checkpoint=ck, resume=True, progress=False, run_id="x")
    assert b.replayed == a.evaluations
    np.testing.assert_array_equal(a.x, b.x)
    with pytest.raises(CheckpointMismatch, match="seed"):
        optimise(bowl, SPACE, s, budget=18 * 5, seed=7, checkpoint=ck, resume=True, progress=False, run_id="x")
    with pytest.raises(CheckpointMismatch, match="run_id"):
        optimise(bowl, SPACE, s, budget=18 * 5, seed=6, checkpoint=ck, resume=True, progress=False, run_id="y")
    # a corrupted replay (values tampered) makes the search ask for other points: refused
    data = dict(np.load(ck))
    data["X"] = data["X"].copy()
    data["X"][20] *= 1.5
    np.savez(ck, **data)
    with pytest.raises(CheckpointMismatch, match="batch"):
        optimise(bowl, SPACE, s, budget=18 * 5, seed=6, checkpoint=ck, resume=True, progress=False, run_id="x")
    (tmp_path / "junk.npz").write_text("not a checkpoint")
    with pytest.raises(CheckpointMismatch, match="readable"):
        optimise(bowl, SPACE, s, budget=18 * 5, seed=6, checkpoint=tmp_path / "junk.npz", resume=True,
                 progress=False)


def _meta_of(path: Path) -> dict:
    import json
    with np.load(path) as d:
        return json.loads(str(d["meta"]))


_SCRIPT = textwrap.dedent("""
    import os, sys, time
    import numpy as np
    from fjr_symbolic.tune.optimise import SearchSpace, optimise
    from fjr_symbolic.tune.study import OptimiserSettings

    def slow_bowl(X):
        time.sleep(float(os.environ.get("SLEEP", "0")))
        u = np.c_[np.log10(X[:, :2]), X[:, 2] / 100.0]
        return np.sum((u - np.r_[np.log10([3.0, 0.2]), 0.4]) ** 2, axis=1)

    if __name__ == "__main__":
        ck, resume, out = sys.argv[1], sys.argv[2] == "1", sys.argv[3]
        space = SearchSpace((0.1, 0.01, 1.0), (100.0, 10.0, 1000.0), (True, True, False))
        s = OptimiserSettings(popsize=5, polish="nelder-mead", polish_budget=30)
        r = optimise(slow_bowl, space, s, budget=15 * 30, seed=11, workers=2, checkpoint=ck, resume=resume,
                     progress=False, run_id="kill-test")
        np.save(out, np.r_[r.fun, r.x, r.evaluations, r.replayed])
""")


def _run(script: Path, ck: Path, resume: bool, out: Path, sleep: float) -> subprocess.Popen:
    env = {**os.environ, "SLEEP": str(sleep)}
    return subprocess.Popen([sys.executable, str(script), str(ck), "1" if resume else "0", str(out)], env=env,
                            start_new_session=True)


def test_killed_run_resumes_to_the_uninterrupted_answer(tmp_path: Path) -> None:
    script = tmp_path / "run.py"
    script.write_text(_SCRIPT)
    ck, out = tmp_path / "killed.npz", tmp_path / "killed.npy"
    proc = _run(script, ck, False, out, sleep=0.03)
    deadline = time.monotonic() + 60
    batches = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if ck.exists():
            with np.load(ck) as d:
                batches = len(d["sizes"])
            if batches >= 8:
                break
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not out.exists() and batches >= 8
    with np.load(ck) as d:
        stored = int(d["sizes"].sum())
    resumed = _run(script, ck, True, out, sleep=0.0)
    assert resumed.wait(timeout=120) == 0
    fresh_out = tmp_path / "fresh.npy"
    fresh = _run(script, tmp_path / "fresh.npz", False, fresh_out, sleep=0.0)
    assert fresh.wait(timeout=120) == 0
    a, b = np.load(out), np.load(fresh_out)
    np.testing.assert_array_equal(a[:-1], b[:-1])  # same best value, same gains, same evaluation count
    assert a[-1] >= stored > 0 and b[-1] == 0  # the resumed run replayed what the killed run had stored


def test_resume_replays_the_polish_too(tmp_path: Path) -> None:
    ck = tmp_path / "p.npz"
    a = optimise(bowl, SPACE, SETTINGS, budget=18 * 4, seed=9, checkpoint=ck, progress=False)
    assert a.evaluations > 18 * 4  # the polish ran and was checkpointed
    b = optimise(bowl, SPACE, SETTINGS, budget=18 * 4, seed=9, checkpoint=ck, resume=True, progress=False)
    assert b.replayed == a.evaluations == b.evaluations
    np.testing.assert_array_equal(a.x, b.x)
    assert a.fun == b.fun
