"""The Dask engine on real clusters (loopback only, bounded in time): the same tuned gains in this
process, a process pool and a LocalCluster; a worker SIGKILLed mid-run changes nothing; a scheduler
stopped mid-run ends ``fjr tune`` with one line and ``--resume`` finishes to the same gains."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.tune import (
    EngineKind,
    Study,
    TuneOutcome,
    chunk_count,
    load_study,
    open_engine,
    parse_scheduler,
    tune,
)
from fjr_symbolic.tune.cluster import wait_for_port

distributed = pytest.importorskip("distributed")

ROOT = REPO
TINY = ROOT / "tuning" / "tiny_2dof.toml"
BUDGET = 16 * 40
"""40 generations of the tiny study's 16 candidates: a few seconds, long enough to interrupt."""
BIN = Path(sys.executable).parent


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Fail (TimeoutError in the main thread) instead of hanging on a cluster."""
    def boom(signum: int, frame: object) -> None:
        raise TimeoutError(f"cluster test took more than {seconds} s")
    old = signal.signal(signal.SIGALRM, boom)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="module")
def study() -> Study:
    return load_study(TINY).with_overrides(budget=BUDGET)


@pytest.fixture(scope="module")
def reference(robot2: RobotDescription, study: Study) -> TuneOutcome:
    """The run in this process (``--workers 1``)."""
    return tune(robot2, study, paper_gains(2).for_law(study.law), progress=False)


def test_scheduler_addresses() -> None:
    assert parse_scheduler("local:3").workers == 3 and parse_scheduler("local:3").kind is EngineKind.DASK_LOCAL
    assert parse_scheduler("tcp://10.0.0.5:8786").address == "tcp://10.0.0.5:8786"
    for bad in ("local:0", "local:x", "10.0.0.5:8786", "tcp://host", "tcp://host:99999", "udp://h:1"):
        with pytest.raises(FJRInputError, match="--scheduler"):
            parse_scheduler(bad)


@pytest.mark.parametrize(("args", "want"), [
    ((65, 6, 3000, 2), 2),          # the shipped study: one chunk per slot
    ((65, 6, 3000, 64), 5),        # never below MIN_CHUNK_TICKS of simulation per chunk
    ((16, 4, 400, 2), 1),           # the tiny study: one chunk is already small
    ((3, 1000, 3000, 8), 3),        # never more chunks than candidates
])
def test_chunk_count(args: tuple[int, int, int, int], want: int) -> None:
    assert chunk_count(*args) == want


def test_unreachable_scheduler_is_one_error() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]       # nothing listens there once closed
    t0 = time.monotonic()
    with time_limit(30), pytest.raises(FJRInputError, match="cannot start or reach") as exc:
        with open_engine(scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=2):
            pass
    assert 1.9 <= time.monotonic() - t0 < 10      # the timeout is waited for, not more
    assert exc.value.source == f"tcp://127.0.0.1:{port}" and exc.value.field == "--scheduler"
    assert "within 2 s (--timeout)" in exc.value.reason and "\n" not in str(exc.value)


def test_a_scheduler_that_starts_late_is_waited_for() -> None:
    """A refused port is retried until the timeout: the scheduler may still be starting."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))        # bound, not listening: connections are refused
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
        timer = threading.Timer(0.5, s.listen)
        timer.start()
        t0 = time.monotonic()
        try:
            wait_for_port(address, timeout=10)
        finally:
            timer.cancel()
        assert 0.4 <= time.monotonic() - t0 < 10


def test_wait_for_port_gives_up_at_the_timeout() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
        t0 = time.monotonic()
        with pytest.raises(ConnectionRefusedError):
            wait_for_port(address, timeout=1.0)
        assert 0.8 <= time.monotonic() - t0 < 5


@pytest.mark.slow
@pytest.mark.needs_cc
def test_same_gains_in_process_pool_and_dask(robot2: RobotDescription, study: Study, reference: TuneOutcome) -> None:
    start = paper_gains(2).for_law(study.law)
    pooled = tune(robot2, study, start, workers=2, chunks=2, progress=False)
    with time_limit(180), open_engine(scheduler="local:2") as engine:
        assert engine.slots == 2 and engine.kind is EngineKind.DASK_LOCAL and "127.0.0.1" in engine.label
        assert engine.backends and all("compiled C" in line for line in engine.backends)
        dask = tune(robot2, study, start, chunks=2, progress=False, engine=engine)
        builds = {}
        addresses = set()
        for _ in range(12):
            pid, misses, address = engine.executor.submit(_simulators_built).result()
            builds[pid] = misses
            addresses.add(address)
    assert len(builds) == 2 and set(builds.values()) == {1}   # each worker process built its simulator once
    assert len(addresses) == 2 and all(a.startswith("tcp://127.0.0.1:") for a in addresses)   # loopback only
    for other in (pooled, dask):
        assert np.array_equal(other.x_tuned, reference.x_tuned)
        assert np.array_equal(other.result.F, reference.result.F)   # every objective value, bit for bit
        assert other.tuned == reference.tuned
        for key in ("start", "tuned"):
            assert np.array_equal(other.robustness[key].evaluation.objective,
                                  reference.robustness[key].evaluation.objective)


def _simulators_built() -> tuple[int, int, str]:
    """(pid, simulators this worker process built, its address): the misses of TuneProblem's cache."""
    from fjr_symbolic.tune.objective import _simulator

    return os.getpid(), _simulator.cache_info().misses, distributed.get_worker().address


@pytest.mark.slow
@pytest.mark.needs_cc
def test_worker_without_a_compiler_says_so_and_falls_back(robot2: RobotDescription, study: Study,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """A worker whose C compiler does not work ($CC=/bin/false) reports INTERPRETED and gives the same numbers."""
    from fjr_symbolic.tune import draw_population, evaluate_robustness

    start = paper_gains(2).for_law(study.law)
    robots = draw_population(robot2, study, 4)
    here = evaluate_robustness(robot2, study, start, robots)
    monkeypatch.setenv("CC", "/bin/false")               # inherited by the worker processes
    with time_limit(120), open_engine(scheduler="local:1") as engine:
        assert len(engine.backends) == 1 and "1 worker: simulator backend: INTERPRETED" in engine.backends[0]
        there = evaluate_robustness(robot2, study, start, robots, engine)
    for k, v in here.evaluation.indexes.items():
        np.testing.assert_allclose(there.evaluation.indexes[k], v, rtol=1e-12, atol=1e-15, err_msg=k)


def test_cli_refuses_a_bad_scheduler(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tune", "--study", str(TINY), "--quiet", "--no-plot", "--scheduler", "local:0"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "Traceback" not in err


def _batches(path: Path) -> int:
    with contextlib.suppress(OSError, ValueError, KeyError), np.load(path) as d:
        return len(d["sizes"])
    return 0


@pytest.mark.slow
@pytest.mark.needs_cc
def test_worker_killed_mid_run_changes_nothing(robot2: RobotDescription, study: Study, reference: TuneOutcome,
                                              tmp_path: Path) -> None:
    ckpt = tmp_path / "kill.ckpt.npz"
    killed: dict[str, int] = {}

    with time_limit(180), open_engine(scheduler="local:2") as engine:
        pids = {engine.executor.submit(os.getpid).result() for _ in range(8)}
        victim = max(pids)

        def killer() -> None:
            deadline = time.monotonic() + 60
            while _batches(ckpt) < 2 and time.monotonic() < deadline:
                time.sleep(0.01)
            killed["at_batch"] = _batches(ckpt)
            os.kill(victim, signal.SIGKILL)
            killed["pid"] = victim

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        out = tune(robot2, study, paper_gains(2).for_law(study.law), checkpoint=ckpt, chunks=2, progress=False,
                   engine=engine)
        thread.join(5)
    total = len(out.result.best_history)
    assert killed.get("pid") == victim and 2 <= killed["at_batch"] < total - 5   # killed well before the end
    with pytest.raises(ProcessLookupError):
        os.kill(victim, 0)
    assert np.array_equal(out.x_tuned, reference.x_tuned) and np.array_equal(out.result.F, reference.result.F)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
@pytest.mark.needs_cc
def test_scheduler_stopped_then_resume(tmp_path: Path, study: Study, capsys: pytest.CaptureFixture[str]) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    sched = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], **quiet)
    worker = subprocess.Popen([str(BIN / "dask"), "worker", address, "--host", "127.0.0.1", "--nworkers", "2",
                               "--nthreads", "1", "--no-dashboard", "--death-timeout", "20"], **quiet)
    out = tmp_path / "g.toml"
    ckpt = tmp_path / "g.toml.pbc_lse.ckpt.npz"
    run = None
    try:
        cmd = [str(BIN / "fjr"), "tune", "--study", str(TINY), "--budget", str(BUDGET), "--out", str(out),
               "--quiet", "--no-plot", "--chunks", "2"]
        run = subprocess.Popen([*cmd, "--scheduler", address], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               env=env, text=True)
        deadline = time.monotonic() + 120
        while _batches(ckpt) < 2 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        at = _batches(ckpt)
        sched.kill()                                      # the scheduler goes away mid-run
        _, err = run.communicate(timeout=60)
    finally:
        for p in (run, sched, worker):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(10)
    lines = [line for line in err.splitlines() if line.strip()]
    assert run.returncode == 2, err
    assert "Traceback" not in err and lines[-1].startswith("fjr tune: error: Dask scheduler " + address)
    assert "went away" in lines[-1] and "--resume" in lines[-1] and str(ckpt) in lines[-1]
    stopped = _batches(ckpt)
    assert 2 <= at <= stopped < BUDGET // 16 and not out.exists()
    # --resume, here in this process: replays the finished batches and ends where an uninterrupted run ends
    with time_limit(120):
        assert main(["tune", "--study", str(TINY), "--budget", str(BUDGET), "--out", str(out), "--quiet",
                     "--no-plot", "--resume", "--workers", "1"]) == 0
        assert f"({16 * stopped} replayed from the checkpoint)" in capsys.readouterr().out
        ref = tmp_path / "ref.toml"
        assert main(["tune", "--study", str(TINY), "--budget", str(BUDGET), "--out", str(ref), "--quiet",
                     "--no-plot", "--workers", "1"]) == 0
    assert out.read_text() == ref.read_text()


@pytest.mark.slow
@pytest.mark.needs_cc
def test_robustness_cli_on_dask_matches_this_process(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    here, there = tmp_path / "here.json", tmp_path / "there.json"
    args = ["robustness", "--study", str(TINY), "--count", "12", "--limit", "amp=1e-3"]
    assert main([*args, "--json", str(here)]) == 0
    with time_limit(120):
        assert main([*args, "--json", str(there), "--scheduler", "local:2"]) == 0
    err = capsys.readouterr().err
    assert "LocalCluster on 127.0.0.1, 2 workers" in err and "2 workers: simulator backend" in err
    a, b = (json.loads(p.read_text())["results"][0] for p in (here, there))
    assert a["stats"] == b["stats"] and a["failing"] == b["failing"] and a["fraction_meeting"] == b["fraction_meeting"]
