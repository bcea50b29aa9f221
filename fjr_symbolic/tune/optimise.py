"""The optimiser driver: seeded differential evolution over bounded gains, checkpointed, resumable.

Why differential evolution (:func:`scipy.optimize.differential_evolution`) and not CMA-ES:

* it handles box bounds natively (CMA-ES needs a repair or penalty at the bounds, and most
  of our good gains sit near a bound: the torque-limited Gamma, the smallest S);
* with ``vectorized=True`` it hands over a whole population at once, which is exactly the
  unit the batched compiled simulator and an Executor want;
* it is in scipy (already a dependency) and, given the seed, fully deterministic: the same
  objective values give the same next population, which is what makes ``--resume`` replay
  exact;
* the objective is non-smooth (overshoot, settling time and amplitude have kinks and
  jumps), where DE's greedy one-to-one selection is robust; CMA-ES's advantage, learning a
  covariance on smooth ill-conditioned problems, matters less in 10-13 dimensions.

The search runs in internal coordinates: ``log10`` of a gain flagged log-scale, the gain
itself otherwise (:class:`SearchSpace`).  Every population goes through an
:class:`Evaluator`: split into ``chunks`` pieces, submitted to a
``concurrent.futures.Executor`` (a local process pool by default; a Dask
``client.get_executor()``, see :mod:`fjr_symbolic.tune.cluster` and ``tests/tune/test_cluster.py``,
or any other Executor), gathered in submission order, then
appended to the checkpoint (``.npz`` written to a temporary file and moved over the
target with :func:`os.replace`, so a kill leaves the previous complete checkpoint).
``resume=True`` replays the stored evaluations: the deterministic search asks for the same
populations, receives the stored values without simulating, and continues from where it
stopped, to the same answer as an uninterrupted run.  A tqdm bar shows the evaluations and
the best objective so far.  An optional local polish (Nelder-Mead or Powell from
:func:`scipy.optimize.minimize`, inside the bounds) follows, through the same evaluator.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from concurrent.futures import BrokenExecutor, CancelledError, Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.tune.study import OptimiserSettings

BatchObjective = Callable[[np.ndarray], np.ndarray]
"""A picklable callable: physical candidates of shape (k, d) -> objective values, shape (k,)."""

BAD_VALUE = 1e30
"""Objective value that replaces NaN / inf returned by the objective [-]."""


@dataclass(frozen=True)
class SearchSpace:
    """Box of the tuned scalars; log-flagged ones are searched in log10."""

    lower: tuple[float, ...]
    """Lower bounds, physical units [gain's unit]."""
    upper: tuple[float, ...]
    """Upper bounds, physical units [gain's unit]."""
    log: tuple[bool, ...]
    """Search this scalar in log10 (its bounds must then be > 0)."""

    def __post_init__(self) -> None:
        if not (len(self.lower) == len(self.upper) == len(self.log)) or not self.lower:
            raise FJRInputError("<api>", "space", "lower, upper and log need the same, non-zero length")
        for i, (lo, hi, lg) in enumerate(zip(self.lower, self.upper, self.log)):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise FJRInputError("<api>", f"space[{i}]", f"bounds must be finite with lower < upper, got {lo}, {hi}")
            if lg and lo <= 0:
                raise FJRInputError("<api>", f"space[{i}]", f"a log-scale bound must be > 0, got {lo}")

    @property
    def dimension(self) -> int:
        """Number of scalars."""
        return len(self.lower)

    def to_internal(self, x: np.ndarray) -> np.ndarray:
        """Physical -> internal coordinates (last axis)."""
        x = np.asarray(x, dtype=float)
        return np.where(self.log, np.log10(np.where(self.log, np.maximum(x, 1e-300), 1.0)), x)

    def to_physical(self, u: np.ndarray) -> np.ndarray:
        """Internal -> physical coordinates (last axis)."""
        u = np.asarray(u, dtype=float)
        return np.where(self.log, 10.0 ** np.where(self.log, u, 0.0), u)

    def internal_bounds(self) -> list[tuple[float, float]]:
        """Bounds in internal coordinates."""
        lo, hi = self.to_internal(np.array(self.lower)), self.to_internal(np.array(self.upper))
        return list(zip(lo.tolist(), hi.tolist()))


@dataclass(frozen=True)
class OptimResult:
    """What :func:`optimise` found."""

    x: np.ndarray
    """Best candidate, physical units (after the polish, if any)."""
    fun: float
    """Its objective value."""
    x_global: np.ndarray
    """Best candidate of the global search (before the polish)."""
    fun_global: float
    """Its objective value."""
    evaluations: int
    """Candidates evaluated in total (replayed ones included)."""
    replayed: int
    """Of those, taken from the checkpoint instead of evaluated."""
    best_history: np.ndarray
    """Best objective so far after each evaluated batch."""
    X: np.ndarray = field(repr=False)
    """Every evaluated candidate (physical), in order, shape (evaluations, d)."""
    F: np.ndarray = field(repr=False)
    """Their objective values."""


class CheckpointMismatch(FJRInputError):
    """The checkpoint belongs to another run (other study, seed or settings)."""


class ExecutorLost(FJRInputError):
    """The executor went away during a population (a Dask scheduler stopped, a pool broke):
    the checkpoint keeps every finished population; ``--resume`` continues from it."""


class Evaluator:
    """Evaluates populations through an Executor, replays and writes the checkpoint.

    Parameters
    ----------
    objective : BatchObjective
        Physical candidates (k, d) -> values (k,); must be picklable for a process pool.
    space : SearchSpace
    executor : concurrent.futures.Executor or None
        Where chunks run; ``None`` evaluates in this process.
    chunks : int
        Pieces each population is split into (one task each).
    checkpoint : path or None
        ``.npz`` file written after every batch.
    meta : dict
        Identity of the run, stored in and compared with the checkpoint.
    resume : bool
        Replay the checkpoint's batches first.
    bar : tqdm or None
        Progress bar updated per batch.
    """

    def __init__(self, objective: BatchObjective, space: SearchSpace, executor: Executor | None, chunks: int,
                 checkpoint: Path | None, meta: dict, resume: bool, bar: tqdm | None) -> None:
        self.objective, self.space, self.executor = objective, space, executor
        self.chunks, self.checkpoint, self.meta, self.bar = max(1, int(chunks)), checkpoint, meta, bar
        self.X: list[np.ndarray] = []
        self.F: list[np.ndarray] = []
        self.best: list[float] = []
        self.replay: list[tuple[np.ndarray, np.ndarray]] = []
        self.replayed = 0
        if resume and checkpoint is not None and checkpoint.exists():
            self.replay = load_checkpoint(checkpoint, meta)

    @property
    def evaluations(self) -> int:
        """Candidates evaluated so far (replayed included)."""
        return int(sum(len(f) for f in self.F))

    def __call__(self, U: np.ndarray) -> np.ndarray:
        """Values of internal candidates ``U`` of shape (k, d)."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        X = self.space.to_physical(U)
        batch = len(self.F)
        if batch < len(self.replay):
            Xs, Fs = self.replay[batch]
            if Xs.shape != X.shape or not np.array_equal(Xs, X):
                raise CheckpointMismatch(str(self.checkpoint), "batch", f"batch {batch} of the checkpoint differs "
                                         "from this run's; delete the checkpoint or run without --resume")
            F = Fs
            self.replayed += len(F)
        else:
            F = self._evaluate(X)
        self.X.append(X)
        self.F.append(F)
        self.best.append(float(min(np.min(F), self.best[-1] if self.best else np.inf)))
        if batch >= len(self.replay) and self.checkpoint is not None:
            save_checkpoint(self.checkpoint, self.meta, self.X, self.F)
        if self.bar is not None:
            self.bar.update(len(F))
            self.bar.set_postfix(best=f"{self.best[-1]:.5g}", refresh=False)
        return F

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        parts = [p for p in np.array_split(X, min(self.chunks, len(X))) if len(p)]
        if self.executor is None:
            outs = [np.asarray(self.objective(p), dtype=float) for p in parts]
        else:
            futures = []
            try:
                futures = [self.executor.submit(self.objective, p) for p in parts]
                # gathered in submission order: the result never depends on which chunk finished first
                outs = [np.asarray(f.result(), dtype=float) for f in futures]
            except (CancelledError, BrokenExecutor) as exc:
                for f in futures:
                    f.cancel()
                kept = f"the checkpoint {self.checkpoint} keeps the {len(self.F)} finished batches" \
                    if self.checkpoint is not None else "no checkpoint was written"
                raise ExecutorLost(getattr(self.executor, "label", type(self.executor).__name__), "executor",
                                   f"went away during batch {len(self.F) + 1} ({type(exc).__name__}); {kept}: "
                                   "restart it and rerun with --resume") from None
        F = np.concatenate([o.ravel() for o in outs])
        if F.shape != (len(X),):
            raise ValueError(f"objective returned {F.shape} values for {len(X)} candidates")
        return np.where(np.isfinite(F), F, BAD_VALUE)


def save_checkpoint(path: Path, meta: dict, X: list[np.ndarray], F: list[np.ndarray]) -> None:
    """Write every evaluated batch atomically (temporary file, then :func:`os.replace`)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    sizes = np.array([len(f) for f in F], dtype=np.int64)
    with open(tmp, "wb") as fh:
        np.savez(fh, X=np.concatenate(X) if X else np.zeros((0, 0)), F=np.concatenate(F) if F else np.zeros(0),
                 sizes=sizes, meta=np.array(json.dumps(meta, sort_keys=True)))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path, meta: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """The stored batches ``[(X, F), ...]``; refuses a checkpoint of another run.

    Raises
    ------
    CheckpointMismatch
        If the stored run identity differs from ``meta`` or the file is unreadable.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            stored = json.loads(str(data["meta"]))
            X, F, sizes = data["X"], data["F"], data["sizes"]
    except (OSError, ValueError, KeyError) as exc:
        raise CheckpointMismatch(str(path), "<file>", f"is not a readable checkpoint: {exc}") from None
    want = json.loads(json.dumps(meta, sort_keys=True))
    if stored != want:
        diff = sorted(k for k in set(stored) | set(want) if stored.get(k) != want.get(k))
        raise CheckpointMismatch(str(path), diff[0] if diff else "meta",
                                 f"the checkpoint was written by another run (differs in {', '.join(diff)}); "
                                 "delete it or run without --resume")
    out, i = [], 0
    for k in sizes:
        out.append((X[i:i + k], F[i:i + k]))
        i += int(k)
    return out


def population_size(settings: OptimiserSettings, dimension: int) -> int:
    """Candidates per DE generation: ``popsize x dimension`` (scipy's rule)."""
    return settings.popsize * dimension


def optimise(objective: BatchObjective, space: SearchSpace, settings: OptimiserSettings, budget: int, seed: int,
             x0: np.ndarray | None = None, executor: Executor | None = None, workers: int = 1,
             checkpoint: str | Path | None = None, resume: bool = False, progress: bool = True,
             run_id: str = "") -> OptimResult:
    """Minimise ``objective`` over ``space``: seeded DE on whole populations, then an optional polish.

    Parameters
    ----------
    objective : BatchObjective
        Picklable; physical candidates (k, d) -> values (k,).
    space : SearchSpace
    settings : OptimiserSettings
        DE and polish settings.
    budget : int
        Candidates the global search may evaluate; it runs
        ``budget // population - 1`` generations after the initial population.
    seed : int
        Seed of DE (initial design, mutation, crossover).
    x0 : numpy.ndarray, optional
        A physical starting candidate (e.g. the paper's gains, clipped to the box); it
        replaces one member of the initial population.
    executor : concurrent.futures.Executor, optional
        Where populations are evaluated.  ``None`` with ``workers > 1`` makes a local
        ``ProcessPoolExecutor(workers)`` for the run; ``None`` with ``workers <= 1``
        evaluates in this process.
    workers : int
        Chunks per population (and size of the default pool).
    checkpoint : path, optional
        Checkpoint file (``.npz``); written after every batch.
    resume : bool
        Replay ``checkpoint`` first (a missing file starts afresh).
    progress : bool
        Show a tqdm bar (evaluations, best so far).
    run_id : str
        Identity of the caller's problem (e.g. the study fingerprint), stored in the checkpoint.

    Returns
    -------
    OptimResult
    """
    import scipy.optimize  # paid by the search, not by every user of tune (e.g. fjr robustness)

    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise FJRInputError("<api>", "budget", f"must be an integer >= 1, got {budget!r}")
    d = space.dimension
    pop = population_size(settings, d)
    if budget < 2 * pop:
        raise FJRInputError("<api>", "budget", f"{budget} evaluations is less than two DE generations of "
                                               f"{pop} candidates (popsize {settings.popsize} x {d} scalars)")
    maxiter = budget // pop - 1
    polish_budget = settings.polish_budget if settings.polish != "none" else 0
    meta = {"run_id": run_id, "seed": int(seed), "budget": int(budget), "space": [list(space.lower), list(space.upper),
            [bool(v) for v in space.log]], "settings": repr(settings), "x0": None if x0 is None else
            [float(v) for v in np.asarray(x0, dtype=float).ravel()]}
    ckpt = Path(checkpoint) if checkpoint is not None else None
    own_pool = executor is None and workers > 1
    pool = ProcessPoolExecutor(workers) if own_pool else executor
    bar = tqdm(total=pop * (maxiter + 1) + polish_budget, desc="tune", unit="eval", disable=not progress,
               dynamic_ncols=True)
    try:
        ev = Evaluator(objective, space, pool, workers, ckpt, meta, resume, bar)
        bounds = space.internal_bounds()
        u0 = None
        if x0 is not None:
            lo, hi = np.array(bounds).T
            u0 = np.clip(space.to_internal(np.asarray(x0, dtype=float).ravel()), lo, hi)

        def de_func(u: np.ndarray) -> np.ndarray:  # scipy passes (d, S)
            return ev(np.asarray(u).T)

        try:
            res = scipy.optimize.differential_evolution(
                de_func, bounds, strategy=settings.strategy, maxiter=maxiter, popsize=settings.popsize,
                tol=settings.tol, atol=0.0, mutation=settings.mutation, recombination=settings.recombination,
                rng=np.random.default_rng(int(seed)), polish=False, init=settings.init, x0=u0,
                updating="deferred", vectorized=True)
        except RuntimeError as exc:  # scipy wraps a ValueError raised by the objective
            if isinstance(exc.__cause__, FJRInputError):
                raise exc.__cause__ from None
            raise
        u_glob = np.asarray(res.x, dtype=float)
        x_glob, f_glob = space.to_physical(u_glob), float(res.fun)
        x_best, f_best = x_glob, f_glob
        if polish_budget > 0:
            method = {"nelder-mead": "Nelder-Mead", "powell": "Powell"}[settings.polish]
            pol = scipy.optimize.minimize(lambda u: float(ev(u[None, :])[0]), u_glob, method=method,
                                          bounds=bounds, options={"maxfev": polish_budget})
            if float(pol.fun) < f_best:
                x_best, f_best = space.to_physical(np.clip(pol.x, *np.array(bounds).T)), float(pol.fun)
    finally:
        bar.close()
        if own_pool and pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    X = np.concatenate(ev.X) if ev.X else np.zeros((0, d))
    F = np.concatenate(ev.F) if ev.F else np.zeros(0)
    return OptimResult(x=x_best, fun=f_best, x_global=x_glob, fun_global=f_glob, evaluations=ev.evaluations,
                       replayed=ev.replayed, best_history=np.array(ev.best), X=X, F=F)
