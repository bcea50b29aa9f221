"""Benchmark of the evaluation engines on the shipped study: candidates per second and scheduling overhead.

The same populations of the shipped study (``tuning/paper_2dof.toml``: 65 candidates x 3
tuning robots x 2 scenarios of 3 s at 1 kHz per generation) go through the tuner's
evaluator (:class:`fjr_symbolic.tune.optimise.Evaluator`, chunks gathered in order) on:

* this process, one simulator thread (the compute of one slot without any scheduling);
* this process, two simulator threads (``fjr tune --workers 1``);
* a local process pool of 2 (``--workers 2``);
* a Dask LocalCluster of 1 and of 2 worker processes (``--scheduler local:1`` / ``local:2``).

Printed side by side: candidates/s, the objective values' agreement (bit for bit), and the
overhead share ``1 - rate / (slots x rate of one in-process thread)``.  It also times a Dask
round trip of an empty task, and predicts candidates/s for N machines of 2 worker slots
(``T_gen(N) = T_rt + ceil(65 / chunks) x t_cand``, chunks = min(2N, 65, ticks / MIN_CHUNK_TICKS)).

Run: ``.venv/bin/python benchmarks/bench_cluster.py [--generations 3]`` (needs the ``cluster`` extra).
The machine is shared: other engineers' jobs show up as a lower rate; the script prints the load.
The numbers go to ``benchmarks/results/cluster.json`` and ``cluster.md`` (:mod:`record`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time

import numpy as np
from record import record, table

from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import TuneProblem, chunk_count, load_study, open_engine, robot_sets, search_space
from fjr_symbolic.tune.cluster import MIN_CHUNK_TICKS
from fjr_symbolic.tune.optimise import population_size


def _noop() -> int:
    return 0


@dataclasses.dataclass(frozen=True)
class Timed:
    """The objective, also returning the seconds it computed inside the worker (picklable)."""

    problem: TuneProblem

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, float]:
        t = time.perf_counter()
        f = self.problem(X)
        return f, time.perf_counter() - t


def _generation(timed: Timed, executor: object, X: np.ndarray, chunks: int) -> tuple[np.ndarray, float, float]:
    """One population as the evaluator sends it: chunks submitted, gathered in order.
    Returns the values, the wall time and the longest chunk's in-worker compute time."""
    parts = [p for p in np.array_split(X, chunks) if len(p)]
    t = time.perf_counter()
    if executor is None:
        outs = [timed(p) for p in parts]
    else:
        futures = [executor.submit(timed, p) for p in parts]  # type: ignore[attr-defined]
        outs = [f.result() for f in futures]
    wall = time.perf_counter() - t
    compute = sum(o[1] for o in outs) if executor is None else max(o[1] for o in outs)
    return np.concatenate([o[0] for o in outs]), wall, compute


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--generations", type=int, default=3, help="timed populations per engine (default 3)")
    args = ap.parse_args()
    robot = load_robot(None)
    study = load_study(None)
    sets = robot_sets(robot, study)
    problem = TuneProblem(robot, study, paper_gains(2).for_law(study.law), sets.tuning, threads=1)
    space = search_space(study)
    pop = population_size(study.optimiser, study.dimension)
    lo, hi = np.array(space.internal_bounds()).T
    rng = np.random.default_rng(11)
    X = [space.to_physical(rng.uniform(lo, hi, size=(pop, space.dimension))) for _ in range(args.generations)]
    runs = len(sets.tuning) * len(study.scenarios)
    ticks = study.scenarios[0].ticks
    load0 = os.getloadavg()[0]
    print(f"study {study.name!r}: population {pop} candidates x {runs} runs of {ticks} ticks; "
          f"{args.generations} generations per engine; load average {load0:.2f} on {os.cpu_count()} cores "
          "before the runs", flush=True)
    problem(X[0][:2])  # compile / load the simulator once here (disk cache)
    configs = [("this process, 1 thread", 1, None, 1), ("this process, 2 threads (--workers 1)", 1, None, 2),
               ("local process pool of 2 (--workers 2)", 2, None, 1), ("Dask LocalCluster, 1 worker", 1, "local:1", 1),
               ("Dask LocalCluster, 2 workers", 1, "local:2", 1)]
    rows, values, rt_ms = [], {}, math.nan
    for label, workers, scheduler, threads in configs:
        with open_engine(workers, scheduler) as engine:
            timed = Timed(dataclasses.replace(problem, threads=threads if engine.executor is None else engine.threads))
            chunks = chunk_count(pop, runs, ticks, engine.slots)
            _generation(timed, engine.executor, X[0][: max(2, engine.slots)], engine.slots)  # every worker loads once
            if scheduler == "local:1":
                t = time.perf_counter()
                for _ in range(50):
                    engine.executor.submit(_noop).result()  # type: ignore[union-attr]
                rt_ms = (time.perf_counter() - t) / 50 * 1e3
            gens = [_generation(timed, engine.executor, x, chunks) for x in X]
        values[label] = np.concatenate([g[0] for g in gens])
        wall, comp = sum(g[1] for g in gens), sum(g[2] for g in gens)
        best = min(g[1] for g in gens)
        share = 0.0 if engine.executor is None else 1 - comp / wall
        t_slot = comp / (args.generations * pop) * (chunks if engine.executor is not None else 1)
        rows.append((label, engine.slots, chunks, args.generations * pop / wall, pop / best, share,
                     t_slot, (wall - comp) / args.generations))
        print(f"  {label}: {rows[-1][3]:.2f} candidates/s, best generation {rows[-1][4]:.2f}/s, "
              f"scheduling share {100 * share:.1f} %", flush=True)
    ref = values[rows[0][0]]
    print(f"\n  {'engine':<40}{'slots':>6}{'chunks':>7}{'cand/s':>9}{'best':>8}{'sched. share':>14}{'same bits':>11}")
    for label, slots, chunks, rate, best, share, _, _ in rows:
        print(f"  {label:<40}{slots:>6}{chunks:>7}{rate:>9.2f}{best:>8.2f}{100 * share:>13.1f}%"
              f"{'yes' if np.array_equal(values[label], ref) else 'NO':>11}")
    print(f"\n  load average after the runs {os.getloadavg()[0]:.2f} (before {load0:.2f}) on {os.cpu_count()} cores"
          + ("  -- a LOADED machine: rates are lower bounds" if max(load0, os.getloadavg()[0]) > (os.cpu_count() or 2)
             else ""))
    by = {r[0]: r for r in rows}
    t_cand = by["Dask LocalCluster, 1 worker"][6]      # s of one slot per candidate (in-worker compute)
    t_over = by["Dask LocalCluster, 1 worker"][7]      # s of scheduling per generation (wall - compute, 1 worker:
    t_chunk = MIN_CHUNK_TICKS / (runs * ticks) * t_cand  # no imbalance between chunks in it)
    print(f"  Dask round trip of an empty task: {rt_ms:.1f} ms; a chunk of MIN_CHUNK_TICKS = {MIN_CHUNK_TICKS} ticks "
          f"~ {t_chunk:.2f} s of one slot (round trip / chunk = {100 * rt_ms / 1e3 / t_chunk:.1f} %)")
    print(f"  measured: one candidate on one slot {1e3 * t_cand:.0f} ms of compute; scheduling per generation "
          f"{1e3 * t_over:.0f} ms (1 worker), {1e3 * by['Dask LocalCluster, 2 workers'][7]:.0f} ms (2 workers, "
          "with the imbalance of two chunks on a loaded machine)")
    predictions: dict[str, list[dict[str, float]]] = {}
    for name, rpc in ((f"this study ({runs} runs per candidate)", runs), ("500 robots x 10 scenarios", 5000)):
        print(f"\n  predicted for N machines of 2 worker slots, {name}: T_gen = T_sched + ceil(65 / chunks) t_cand")
        tc = t_cand * rpc / runs
        predictions[name] = []
        for n in (1, 2, 4, 8, 16, 32):
            chunks = chunk_count(pop, rpc, ticks, 2 * n)
            t_gen = t_over + math.ceil(pop / chunks) * tc
            print(f"    N = {n:>2}: {chunks:>3} chunks, {pop / t_gen:9.2f} candidates/s ({tc * pop / t_gen:5.1f} x one "
                  f"slot), scheduling {100 * t_over / t_gen:.1f} % of the run")
            predictions[name].append({"machines": n, "chunks": chunks, "candidates_per_s": pop / t_gen,
                                      "speedup": tc * pop / t_gen, "scheduling_share": t_over / t_gen})
    results = {"population": pop, "runs_per_candidate": runs, "ticks": ticks, "generations": args.generations,
               "load_average_before": load0,
               "engines": [{"engine": r[0], "slots": r[1], "chunks": r[2], "candidates_per_s": r[3],
                            "best_generation_per_s": r[4], "scheduling_share": r[5],
                            "same_bits": bool(np.array_equal(values[r[0]], ref))} for r in rows],
               "dask_round_trip_ms": rt_ms, "candidate_compute_s": t_cand, "scheduling_per_generation_s": t_over,
               "scheduling_per_generation_2_workers_s": by["Dask LocalCluster, 2 workers"][7],
               "min_chunk_ticks": MIN_CHUNK_TICKS, "chunk_seconds": t_chunk, "predictions": predictions}
    print(f"results written to {record('cluster', results, markdown(results))}")


def markdown(res: dict) -> str:
    """The docs' tables: the engines side by side, then the predictions for N machines."""
    text = table(["engine", "slots", "chunks", "candidates/s", "best generation /s", "scheduling share",
                  "same values"],
                 [[e["engine"], e["slots"], e["chunks"], f"{e['candidates_per_s']:.1f}",
                   f"{e['best_generation_per_s']:.1f}", f"{100 * e['scheduling_share']:.1f} %",
                   "bit for bit" if e["same_bits"] else "NO"] for e in res["engines"]])
    text += (f"\n\n{res['generations']} generations of {res['population']} candidates x "
             f"{res['runs_per_candidate']} runs of {res['ticks']} ticks per engine. Dask's scheduling per generation "
             f"(wall minus in-worker compute, 1 worker): {1e3 * res['scheduling_per_generation_s']:.0f} ms; an empty "
             f"task's round trip {res['dask_round_trip_ms']:.0f} ms; one candidate on one slot "
             f"{1e3 * res['candidate_compute_s']:.0f} ms of compute.")
    names = list(res["predictions"])
    rows = []
    for k, n in enumerate(p["machines"] for p in res["predictions"][names[0]]):
        cells = []
        for name in names:
            p = res["predictions"][name][k]
            cells.append(f"{p['chunks']} chunks, {p['speedup']:.1f}x, scheduling {100 * p['scheduling_share']:.1f} %")
        rows.append([n, *cells])
    text += ("\n\nPredicted for N machines of 2 single-threaded workers, `T_gen = T_sched + ceil(pop / chunks) x "
             "t_cand` with the measured T_sched and t_cand:\n\n" + table(["N machines", *names], rows))
    return text

if __name__ == "__main__":
    main()
