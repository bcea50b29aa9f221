"""Where populations are evaluated: in this process, a local process pool, or a Dask cluster.

:func:`open_engine` yields an :class:`Engine` -- a ``concurrent.futures.Executor`` (or
none), the number of tasks that run at once (``slots``) and the simulator threads each
task uses -- for the search (:func:`fjr_symbolic.tune.optimise.optimise`) and the
Monte-Carlo evaluation (:mod:`fjr_symbolic.tune.robustness`):

* ``workers <= 1``: this process, 2 simulator threads;
* ``workers = K >= 2``: a local ``ProcessPoolExecutor(K)``;
* ``scheduler = local:N``: a ``distributed.LocalCluster`` of N worker processes with one
  thread each, on 127.0.0.1 only, started for the run and closed after it;
* ``scheduler = tcp://HOST:PORT``: a running Dask cluster (``dask scheduler`` +
  ``dask worker``, or one deployed by dask-kubernetes / dask-jobqueue).

Dask runs the chunks through ``client.get_executor()`` (``client.submit`` underneath): a
chunk is a slice of the population, the problem object travels with it (pickled, a few kB),
and the results are gathered *in submission order*, so the objective vector -- and hence
the seeded search -- does not depend on which worker finished first.  A worker that dies
has its chunks re-run by the scheduler (the same inputs give the same numbers).  A
scheduler that goes away cancels the futures; the evaluator turns that into
:class:`~fjr_symbolic.tune.optimise.ExecutorLost` (one line, the checkpoint keeps every
finished population, ``--resume`` continues).

Compiled simulator on a worker.  Each worker process builds its simulator once
(:class:`~fjr_symbolic.tune.objective.TuneProblem` keeps one per process and thread) from
the disk cache ``$FJR_CACHE_DIR`` keyed as on the client (robot, law, structure, sources,
CasADi version, compiler); a worker that misses it compiles once (about 1 s for 2 joints),
then loads it.  A worker *without* a C compiler falls back to CasADi's interpreted backend: the
same expressions, about 10x slower, the same numbers (tested to 1e-12, not promised bit for bit).
:func:`open_engine` asks every worker which backend it has and reports it
(:attr:`Engine.backends`, printed by ``fjr tune``/``fjr robustness``), so a slow worker is
never silent.

Chunk sizing.  :func:`chunk_count`: one chunk per slot (every worker busy, one scheduling
round trip per population), never fewer than :data:`MIN_CHUNK_TICKS` simulated ticks per
chunk: Dask's scheduling costs 10-25 ms per population (``benchmarks/bench_cluster.py``
measures it), a chunk of that many ticks 0.3-0.6 s of one core, so scheduling stays below
5 % of the run.  Chunks split candidates (the search) or robots (:mod:`~fjr_symbolic.tune.robustness`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import re
import socket
import time
from collections import Counter
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from enum import Enum

from fjr_symbolic.defaults import SCHEDULER_TIMEOUT
from fjr_symbolic.errors import FJRInputError

CLI = "<command line>"

MIN_CHUNK_TICKS = 200_000
"""Fewest simulated control periods (runs x ticks) in one chunk [-]: 0.3-0.6 s of one core of
this machine's compiled 2-joint simulator (the more, the more loaded the machine), against
10-25 ms of Dask scheduling per population (``benchmarks/bench_cluster.py``): under 5 %."""

CONNECT_TIMEOUT = SCHEDULER_TIMEOUT
"""Seconds to reach a ``tcp://`` scheduler and to wait for its first worker [s] (``--timeout``)."""

_ADDRESS = re.compile(r"^tcp://([A-Za-z0-9_.\-]+|\[[0-9A-Fa-f:]+\]):(\d{1,5})$")


class EngineKind(str, Enum):
    """Where the chunks run."""

    IN_PROCESS = "in-process"
    """This process."""
    POOL = "pool"
    """A local ``ProcessPoolExecutor``."""
    DASK_LOCAL = "dask-local"
    """A ``distributed.LocalCluster`` started for the run (loopback only)."""
    DASK = "dask"
    """A running Dask scheduler at ``tcp://HOST:PORT``."""
    EXTERNAL = "external"
    """An Executor given by the caller."""


@dataclass(frozen=True)
class SchedulerSpec:
    """A ``--scheduler`` value: ``local:N`` or ``tcp://HOST:PORT``."""

    kind: EngineKind
    """``DASK_LOCAL`` or ``DASK``."""
    address: str = ""
    """``tcp://HOST:PORT`` of a running scheduler (``DASK``)."""
    workers: int = 0
    """Worker processes of the local cluster (``DASK_LOCAL``) [-]."""

    def __post_init__(self) -> None:
        if self.kind is EngineKind.DASK_LOCAL:
            if isinstance(self.workers, bool) or not isinstance(self.workers, int) or not 1 <= self.workers <= 256:
                raise FJRInputError(CLI, "--scheduler", f"local:N needs 1 <= N <= 256 workers, got {self.workers!r}")
        elif self.kind is EngineKind.DASK:
            m = _ADDRESS.match(self.address)
            if m is None or not 1 <= int(m.group(2)) <= 65535:
                raise FJRInputError(CLI, "--scheduler", f"must be tcp://HOST:PORT or local:N, got {self.address!r}")
        else:
            raise FJRInputError(CLI, "--scheduler", f"kind must be dask-local or dask, got {self.kind!r}")

    def __str__(self) -> str:
        return f"local:{self.workers}" if self.kind is EngineKind.DASK_LOCAL else self.address


def parse_scheduler(text: str) -> SchedulerSpec:
    """``local:N`` -> a LocalCluster of N processes; ``tcp://HOST:PORT`` -> that scheduler.

    Raises
    ------
    FJRInputError
        Naming ``--scheduler`` for anything else.
    """
    text = text.strip()
    if text.startswith("local:"):
        try:
            n = int(text[len("local:"):])
        except ValueError:
            raise FJRInputError(CLI, "--scheduler", f"local:N needs an integer N, got {text!r}") from None
        return SchedulerSpec(EngineKind.DASK_LOCAL, workers=n)
    return SchedulerSpec(EngineKind.DASK, address=text)


@dataclass(frozen=True, eq=False)
class Engine:
    """An open evaluation engine (see the module docstring)."""

    kind: EngineKind
    """Where the chunks run."""
    executor: Executor | None
    """The Executor (``None``: this process)."""
    slots: int
    """Chunks that run at the same time (pool size, or the Dask workers' threads) [-]."""
    threads: int
    """Simulator threads of each chunk [-]."""
    label: str
    """One line naming the engine (``dask tcp://127.0.0.1:8786, 2 workers``)."""
    backends: tuple[str, ...] = ()
    """The workers' simulator backends, one line per distinct backend with its count."""

    def __post_init__(self) -> None:
        if self.slots < 1 or self.threads < 1:
            raise FJRInputError("<api>", "engine", f"slots and threads must be >= 1, got {self.slots}, {self.threads}")


def chunk_count(candidates: int, runs_per_candidate: int, ticks: int, slots: int,
                min_ticks: int = MIN_CHUNK_TICKS) -> int:
    """Chunks for a batch of ``candidates``: one per slot, each of at least ``min_ticks`` ticks.

    ``runs_per_candidate`` is robots x scenarios, ``ticks`` the control periods of a run.
    """
    work = max(1, candidates) * max(1, runs_per_candidate) * max(1, ticks)
    return max(1, min(slots, candidates, work // max(1, min_ticks)))


def worker_backend() -> str:
    """The simulator backend status line of the process it runs in (called on each Dask worker)."""
    from fjr_symbolic.sim import backend_status

    return backend_status().message()


def _summarise_backends(lines: list[str]) -> tuple[str, ...]:
    return tuple(f"{count} worker{'s' if count > 1 else ''}: {line}" for line, count in sorted(Counter(lines).items()))


_NEEDS_DASK = "needs Dask distributed: pip install 'fjr-workbench[cluster]'"


def _dask_imports() -> tuple[object, object]:
    try:
        import distributed
    except ImportError:
        raise FJRInputError(CLI, "--scheduler", _NEEDS_DASK) from None
    return distributed.Client, distributed.LocalCluster


def wait_for_port(address: str, timeout: float, poll: float = 0.1) -> None:
    """Return once something accepts a TCP connection at ``tcp://HOST:PORT``, retrying a refused or
    unreachable address every ``poll`` s (a scheduler may be starting) for at most ``timeout`` s.

    Run before Dask is imported (1-3 s on this machine), so that a wrong address costs the
    timeout and not the import as well.

    Raises
    ------
    OSError
        The last connection error, if nothing accepted within ``timeout`` (at once for an
        unknown host name).
    """
    m = _ADDRESS.match(address)
    if m is None:
        raise FJRInputError(CLI, "--scheduler", f"must be tcp://HOST:PORT, got {address!r}")
    host, port = m.group(1).strip("[]"), int(m.group(2))
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, port), timeout=max(deadline - time.monotonic(), poll)):
                return
        except socket.gaierror:
            raise
        except OSError:
            if time.monotonic() + poll >= deadline:
                raise
        time.sleep(poll)


def _unreachable(spec: SchedulerSpec, timeout: float, exc: BaseException) -> FJRInputError:
    """The one-line error for a cluster that did not start or answer within ``timeout`` s."""
    detail = str(exc).splitlines()[0] if str(exc) else ""
    return FJRInputError(str(spec), "--scheduler", f"cannot start or reach the Dask cluster within {timeout:g} s "
                         f"(--timeout): {type(exc).__name__}: {detail}"[:300])


@contextlib.contextmanager
def _quiet_distributed() -> Iterator[None]:
    """Dask's own log lines (tracebacks on a lost connection, restarts) are kept off stderr:
    the run reports what happened in one line."""
    names = ["distributed", *(n for n in logging.root.manager.loggerDict if n.startswith("distributed."))]
    loggers = [logging.getLogger(n) for n in names]
    levels = [log.level for log in loggers]
    for log in loggers:
        log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for log, level in zip(loggers, levels):
            log.setLevel(level)


def _close_quietly(*things: object) -> None:
    for thing in things:
        if thing is None:
            continue
        with contextlib.suppress(Exception):
            if thing.__class__.__name__ == "Client":
                thing.close(timeout=5)  # type: ignore[attr-defined]
            else:
                thing.close()  # type: ignore[attr-defined]


@contextlib.contextmanager
def open_engine(workers: int = 1, scheduler: SchedulerSpec | str | None = None,
                connect_timeout: float = CONNECT_TIMEOUT) -> Iterator[Engine]:
    """Open the engine for one run (pool or cluster closed on exit).

    Parameters
    ----------
    workers : int
        Without ``scheduler``: ``<= 1`` this process, ``K >= 2`` a local process pool.
    scheduler : SchedulerSpec or str, optional
        ``local:N`` or ``tcp://HOST:PORT`` (:func:`parse_scheduler`); overrides ``workers``.
    connect_timeout : float
        Seconds to reach a remote scheduler (or start a local one) and see its first worker [s].

    Raises
    ------
    FJRInputError
        Naming ``--scheduler`` if Dask is not installed, and naming ``--scheduler``, the address and
        ``connect_timeout`` if the scheduler refuses, cannot be reached or shows no worker in that time.
    """
    if not (math.isfinite(connect_timeout) and connect_timeout > 0):
        raise FJRInputError("<api>", "connect_timeout", f"must be a finite number > 0 s, got {connect_timeout!r}")
    cores = os.cpu_count() or 2
    if scheduler is None:
        if workers <= 1:
            yield Engine(EngineKind.IN_PROCESS, None, 1, min(2, cores), "this process")
            return
        pool = ProcessPoolExecutor(workers)
        try:
            yield Engine(EngineKind.POOL, pool, workers, max(1, cores // workers),
                         f"local process pool of {workers}")
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    spec = parse_scheduler(scheduler) if isinstance(scheduler, str) else scheduler
    if importlib.util.find_spec("distributed") is None:
        raise FJRInputError(CLI, "--scheduler", _NEEDS_DASK)
    if spec.kind is EngineKind.DASK:
        try:
            wait_for_port(spec.address, connect_timeout)
        except OSError as exc:
            raise _unreachable(spec, connect_timeout, exc) from None
    Client, LocalCluster = _dask_imports()
    cluster = client = None
    with _quiet_distributed():
        try:
            if spec.kind is EngineKind.DASK_LOCAL:
                cluster = LocalCluster(n_workers=spec.workers, threads_per_worker=1, processes=True,  # type: ignore
                                       host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL,
                                       scheduler_kwargs={"dashboard": False})
                client = Client(cluster, timeout=connect_timeout)  # type: ignore[operator]
            else:
                client = Client(spec.address, timeout=connect_timeout)  # type: ignore[operator]
            client.wait_for_workers(1, timeout=connect_timeout)
            nthreads = client.nthreads()
            backends = _summarise_backends(list(client.run(worker_backend).values()))
        except FJRInputError:
            raise
        except Exception as exc:  # OSError, TimeoutError, CommClosedError: one line
            _close_quietly(client, cluster)
            raise _unreachable(spec, connect_timeout, exc) from None
        slots = max(1, sum(nthreads.values()))
        where = "LocalCluster on 127.0.0.1" if cluster is not None else f"Dask scheduler {spec.address}"
        engine = Engine(EngineKind.DASK_LOCAL if cluster is not None else EngineKind.DASK,
                        client.get_executor(pure=False), slots, 1,
                        f"{where}, {len(nthreads)} workers, {slots} threads", backends)
        try:
            yield engine
        finally:
            _close_quietly(client, cluster)


def external_engine(executor: Executor, chunks: int) -> Engine:
    """An Engine around a caller's Executor (``chunks`` tasks at once, one simulator thread each)."""
    return Engine(EngineKind.EXTERNAL, executor, max(1, int(chunks)), 1, type(executor).__name__)


def describe(engine: Engine) -> list[str]:
    """Lines for stderr: where the run evaluates and, on a cluster, the workers' backends."""
    return [f"evaluating on: {engine.label}", *engine.backends]

