"""Benchmark of ``fjr robustness``: 1,000 perturbed 2-joint robots x the 2 scenarios of the shipped study.

Times, on the shipped study (``tuning/paper_2dof.toml``: its uncertainty box, the nominal
and the disturbance scenario, 3 s at 1 kHz) with the paper's gains:

* drawing the 1,000 robots (:func:`fjr_symbolic.tune.robustness.draw_population`, A1 checked);
* the Monte-Carlo through each engine (this process on 2 threads, a local process pool of 2,
  a Dask LocalCluster of 2), indexes, decay rates, limits, the summary;
* the baseline a careful engineer would write without the batch: a loop of
  ``Simulator.run`` + ``SimResult.metrics`` per robot and scenario (same compiled simulator,
  same numbers), on the first ``--baseline`` robots, extrapolated linearly to 1,000.

The issue's target: under 2 minutes on this 2-core machine.  The machine is shared: the load
average is printed; on a loaded machine the times are upper bounds.

Run: ``.venv/bin/python benchmarks/bench_robustness.py [--count 1000] [--baseline 50] [--no-dask]``
The numbers go to ``benchmarks/results/robustness.json`` and ``robustness.md`` (:mod:`record`).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from record import record, table

from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import Simulator
from fjr_symbolic.tune import draw_population, evaluate_robustness, limits_lines, load_study, open_engine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--count", type=int, default=1000, help="robots (default 1000)")
    ap.add_argument("--baseline", type=int, default=50, help="robots of the sequential baseline (default 50)")
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster")
    args = ap.parse_args()
    robot = load_robot(None)
    study = load_study(None)
    gains = paper_gains(2).for_law(study.law)
    load0 = os.getloadavg()[0]
    print(f"study {study.name!r}: {args.count} robots x {len(study.scenarios)} scenarios of {study.duration} s; "
          f"load average {load0:.2f} on {os.cpu_count()} cores", flush=True)
    t = time.perf_counter()
    robots = draw_population(robot, study, args.count)
    t_draw = time.perf_counter() - t
    print(f"  drawing {args.count} robots: {t_draw:.1f} s", flush=True)
    evaluate_robustness(robot, study, gains, robots[:2])  # compile / load the simulator here (disk cache)
    engines = [("this process, 2 threads", 1, None), ("local process pool of 2", 2, None)]
    if not args.no_dask:
        engines.append(("Dask LocalCluster of 2", 1, "local:2"))
    results = {}
    for label, workers, scheduler in engines:
        t = time.perf_counter()
        with open_engine(workers, scheduler) as engine:
            t_open = time.perf_counter() - t
            t = time.perf_counter()
            res = evaluate_robustness(robot, study, gains, robots, engine)
            t_run = time.perf_counter() - t
        results[label] = (res, t_run, t_open)
        print(f"  {label}: {t_run:.1f} s for {args.count * len(study.scenarios)} runs "
              f"({args.count * len(study.scenarios) / t_run:.0f} runs/s; engine start {t_open:.1f} s)", flush=True)
    t = time.perf_counter()
    sims = [Simulator(robot, study.law, sc) for sc in study.scenarios]
    loop_amp = []
    for r in robots[:args.baseline]:
        for sim in sims:
            loop_amp.append([j.amp for j in sim.run(gains, plant=r).metrics().joints])
    t_loop = time.perf_counter() - t
    per = t_loop / args.baseline
    ref = next(iter(results.values()))[0]
    want = ref.values("amp")[:args.baseline].reshape(-1, 2)
    agree = np.allclose(np.array(loop_amp), want, rtol=1e-9, atol=1e-12)
    print(f"  sequential loop (Simulator.run + metrics): {t_loop:.1f} s for {args.baseline} robots "
          f"-> {per * args.count:.0f} s extrapolated to {args.count} (indexes agree: {agree})")
    print(f"\n  {'':<34}{'seconds':>9}{'runs/s':>9}{'vs loop':>9}{'same bits':>11}")
    base = ref.evaluation.indexes
    for label, (res, t_run, _) in results.items():
        same = all(np.array_equal(v, res.evaluation.indexes[k]) for k, v in base.items())
        print(f"  {label:<34}{t_draw + t_run:>9.1f}{args.count * len(study.scenarios) / t_run:>9.0f}"
              f"{per * args.count / t_run:>8.1f}x{'yes' if same else 'NO':>11}")
    print("  (seconds include drawing the robots; target: 1,000 robots x 2 scenarios under 120 s)")
    print(f"  load average after: {os.getloadavg()[0]:.2f} (before {load0:.2f})"
          + ("  -- measured on a LOADED machine" if max(load0, os.getloadavg()[0]) > (os.cpu_count() or 2) else ""))
    print("\n" + "\n".join(limits_lines([ref])))
    runs = args.count * len(study.scenarios)
    engines = [{"engine": label, "seconds": t_run, "with_drawing_s": t_draw + t_run, "engine_start_s": t_open,
                "runs_per_s": runs / t_run, "vs_loop": per * args.count / t_run,
                "same_bits": all(np.array_equal(v, res.evaluation.indexes[k]) for k, v in base.items())}
               for label, (res, t_run, t_open) in results.items()]
    out = {"robots": args.count, "scenarios": len(study.scenarios), "duration_s": study.duration, "drawing_s": t_draw,
           "engines": engines, "loop_robots": args.baseline, "loop_s": t_loop, "loop_extrapolated_s": per * args.count,
           "loop_agrees": bool(agree), "target_s": 120.0, "load_average_before": load0}
    md = table(["engine", "seconds (robots drawn included)", "runs/s", "vs the sequential loop", "engine start [s]",
                "same values"],
               [[e["engine"], f"{e['with_drawing_s']:.1f}", f"{e['runs_per_s']:.0f}", f"{e['vs_loop']:.1f}x",
                 f"{e['engine_start_s']:.1f}", "bit for bit" if e["same_bits"] else "NO"] for e in engines])
    md += (f"\n\n{args.count:,} robots x {len(study.scenarios)} scenarios of {study.duration:g} s (the shipped "
           f"study, the paper's gains), target under {out['target_s']:.0f} s; drawing the robots "
           f"{t_draw:.1f} s. The sequential loop of `Simulator.run` + `metrics` over {args.baseline} robots took "
           f"{t_loop:.1f} s ({per * args.count:.0f} s extrapolated to {args.count:,}); its indexes agree with the "
           f"batch: {'yes' if agree else 'NO'}.")
    print(f"results written to {record('robustness', out, md)}")


if __name__ == "__main__":
    main()
