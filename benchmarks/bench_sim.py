"""Benchmark of the firmware-rate simulation, all numbers measured side by side in one run.

Built-in robot, 4 s at 1 kHz, PBC-LSE with the paper's gains, nominal case.

1. baseline (``numpy_baseline.py``): PBC-LSE (29) and the plant (1) hand-written on Python
   floats (2 x 2 algebra written out, no CasADi in the loop), the same sensors, saturation,
   ZOH, proxy and Newton cap as the simulator, and fixed-step RK4 with the simulator's
   substeps: the *same accuracy* (both errors against a 64-substep reference are printed
   next to the ratio, and the two trajectories against each other);
2. compiled single run (generated C, cached), its speed-up; both sides timed the same way,
   best of the same number of runs (exact state for the error: an encoder count flipped by
   round-off would otherwise dominate the comparison);
3. a batch of 64 perturbed robots (every physical parameter x U(0.8, 1.2), seeded) in one
   call, ``map(64, 'thread', 2)``;
4. the interpreted fallback (CasADi VM) against the baseline;
5. the first compile (fresh cache: SX build + C generation + gcc + load) and a cache hit;
6. the largest control period of PBC-LSE and PBC, each proxy discretisation: the
   sampled-data limit (the largest dt with a Schur-stable linearised loop,
   :func:`fjr_symbolic.sim.largest_stable_period`, ideal sensors and the encoders' differences
   and filter) beside the largest period at which a 4 s simulated step still *looks* well
   damped (definition printed below), with the slowest mode's decay rate there (negative:
   growing) -- the run cannot show a mode that grows slowly.

Run: ``.venv/bin/python benchmarks/bench_sim.py`` (``make bench``).  Other processes on
the machine slow every number; the load average is printed at the start and the end.
The numbers go to ``benchmarks/results/sim.json`` and ``sim.md`` (:mod:`record`).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from numpy_baseline import Plain2DOF, run_baseline
from record import record, table

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import largest_stable_period, law_modes
from fjr_symbolic.sim.closed_loop import plant_parameters
from fjr_symbolic.sim.scenario import Scenario
from fjr_symbolic.sim.simulator import Simulator

QD = (0.6, 0.5)


def best_of(fn, repeat: int) -> float:  # noqa: ANN001
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def well_damped(metrics) -> bool:  # noqa: ANN001
    """overshoot <= 25 %, Amp <= 0.15 rad, settled (2 % band) within the 4 s, on every joint."""
    return all(j.overshoot_pct <= 25 and j.amp <= 0.15 and np.isfinite(j.t_s) for j in metrics.joints)


def main() -> None:
    load_start = [round(x, 2) for x in os.getloadavg()]
    print(f"load average at start: {os.getloadavg()}  ({os.cpu_count()} CPUs)")
    res: dict[str, object] = {"load_average_start": load_start}
    robot = load_robot(None)
    gains = paper_gains(2)
    law = LawName.PBC_LSE
    sc = Scenario(qd=QD)
    plain = Plain2DOF(robot)
    reps = 5

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FJR_CACHE_DIR"] = tmp
        t0 = time.perf_counter()
        sim = Simulator(robot, law, sc)
        first = time.perf_counter() - t0
        hits = []
        for _ in range(5):
            t0 = time.perf_counter()
            again = Simulator(robot, law, sc)
            hits.append(time.perf_counter() - t0)
        assert again.load_info.cache_hit
        sim_ideal = Simulator(robot, law, sc.with_(ideal_sensors=True))
        ref = Simulator(robot, law, sc.with_(ideal_sensors=True, substeps=64), backend="interpreted")
        interp = Simulator(robot, law, sc, backend="interpreted")

        print(f"\n== single run: 4 s at 1 kHz, PBC-LSE, nominal; best of {reps} runs on both sides ==")
        args = (plain, robot, gains.pbc_lse, QD, sc.ticks, sc.dt, sc.substeps_for(law), sc.newton_cap)
        q_base = run_baseline(*args, ideal=True)
        t_base = best_of(lambda: run_baseline(*args, ideal=True), reps)
        t_base_enc = best_of(lambda: run_baseline(*args, ideal=False), reps)
        t_comp = best_of(lambda: sim.run(gains), reps)
        t_comp_ideal = best_of(lambda: sim_ideal.run(gains), reps)
        t_interp = best_of(lambda: interp.run(gains), reps)
        q_fast = sim_ideal.run(gains).q
        q_ref = ref.run(gains).q
        e_fast, e_base = np.max(np.abs(q_fast - q_ref)), np.max(np.abs(q_base - q_ref))
        print(f"accuracy (exact state, max |q - q_ref| vs 64 RK4 substeps): compiled {e_fast:.1e} rad, "
              f"baseline {e_base:.1e} rad ({sc.substeps_for(law)} RK4 substeps each); "
              f"compiled vs baseline {np.max(np.abs(q_fast - q_base)):.1e} rad "
              f"(with encoders {np.max(np.abs(sim.run(gains).q - run_baseline(*args, ideal=False))):.1e} rad)")
        print(f"baseline, plain Python + RK4, exact state     {t_base * 1e3:9.1f} ms")
        print(f"baseline, plain Python + RK4, encoders        {t_base_enc * 1e3:9.1f} ms")
        print(f"compiled, encoders                            {t_comp * 1e3:9.2f} ms   "
              f"speed-up {t_base_enc / t_comp:6.0f}x at matched accuracy ({e_fast:.1e} vs {e_base:.1e} rad)")
        print(f"compiled, exact state                         {t_comp_ideal * 1e3:9.2f} ms   "
              f"speed-up {t_base / t_comp_ideal:6.0f}x at matched accuracy ({e_fast:.1e} vs {e_base:.1e} rad)")
        print(f"interpreted fallback, encoders                {t_interp * 1e3:9.1f} ms   "
              f"speed-up {t_base_enc / t_interp:6.1f}x at matched accuracy")
        e_pair = float(np.max(np.abs(q_fast - q_base)))
        e_pair_enc = float(np.max(np.abs(sim.run(gains).q - run_baseline(*args, ideal=False))))
        res["single_run"] = {
            "reps": reps, "substeps": sc.substeps_for(law), "error_compiled_rad": float(e_fast),
            "error_baseline_rad": float(e_base), "compiled_vs_baseline_rad": e_pair,
            "compiled_vs_baseline_encoders_rad": e_pair_enc,
            "baseline_exact_s": t_base, "baseline_encoders_s": t_base_enc, "compiled_encoders_s": t_comp,
            "compiled_exact_s": t_comp_ideal, "interpreted_encoders_s": t_interp,
            "speedup_compiled_encoders": t_base_enc / t_comp, "speedup_compiled_exact": t_base / t_comp_ideal,
            "speedup_interpreted": t_base_enc / t_interp, "targets": {"compiled": 300, "interpreted": 30}}

        print("\n== batch of 64 perturbed robots (all physical parameters x U(0.8, 1.2)) ==")
        rng = np.random.default_rng(2019)
        nominal = plant_parameters(robot)
        plants = [nominal * rng.uniform(0.8, 1.2, nominal.size) for _ in range(64)]
        t0 = time.perf_counter()
        sim.run_batch([gains.pbc_lse], plants)
        setup = time.perf_counter() - t0
        t_batch = best_of(lambda: sim.run_batch([gains.pbc_lse], plants), 5)
        c0 = time.process_time()
        batch = sim.run_batch([gains.pbc_lse], plants)
        cpu = time.process_time() - c0
        t_ix = best_of(batch.indexes, 5)
        print(f"64 simulations in {t_batch * 1e3:.0f} ms: {64 / t_batch:.0f} simulations/s on 2 threads "
              f"(target >= 300/s); first call incl. map setup {setup * 1e3:.0f} ms; "
              f"indexes of all 64 in {t_ix * 1e3:.1f} ms")
        print(f"  CPU time {cpu * 1e3 / 64:.2f} ms per simulation (all threads): {2 * 64 / cpu:.0f} simulations/s "
              f"projected on 2 otherwise idle cores")
        ov = batch.indexes()["overshoot_pct"]
        print(f"  overshoot over the 64 robots: joint 1 {ov[:, 0].min():.1f}-{ov[:, 0].max():.1f} %, "
              f"joint 2 {ov[:, 1].min():.1f}-{ov[:, 1].max():.1f} %")
        res["batch"] = {"size": 64, "wall_s": t_batch, "per_s": 64 / t_batch, "first_call_s": setup,
                        "cpu_per_run_s": cpu / 64, "projected_per_s_two_idle_cores": 2 * 64 / cpu,
                        "indexes_s": t_ix, "target_per_s": 300}

        print("\n== compile and cache ==")
        print(f"first compile (SX build + C + gcc + load): {first:.2f} s (target < 5 s); "
              f"shared object {sim.load_info.path.stat().st_size / 1e3:.0f} kB")
        print(f"cache hit: {min(hits) * 1e3:.1f} ms best, {max(hits) * 1e3:.1f} ms worst of 5 (target < 50 ms)")
        res["compile"] = {"first_s": first, "cache_hit_best_s": min(hits), "cache_hit_worst_s": max(hits),
                          "shared_object_bytes": sim.load_info.path.stat().st_size, "target_first_s": 5.0,
                          "target_hit_s": 0.05}

        print("\n== largest control period: the sampled-data limit and what a 4 s step shows (paper gains) ==")
        print("sampled-data limit: the largest dt with a Schur-stable linearised loop (spectral radius < 1), ideal "
              "sensors / the encoders' differences and filter; well-damped 4 s step (encoders): on every joint "
              "overshoot <= 25 %, Amp <= 0.15 rad, settled in the 2 % band within 4 s; substeps scale with dt")
        periods_ms = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 15, 20)
        res["period"] = {"periods_ms": list(periods_ms), "rows": []}
        for lw in (LawName.PBC_LSE, LawName.PBC):
            for scheme in ("explicit", "implicit"):
                ok = []
                for p in periods_ms:
                    s = sc.with_(dt=p * 1e-3, scheme=scheme)
                    m = Simulator(robot, lw, s, backend="interpreted").run(gains).metrics()
                    ok.append(well_damped(m))
                looks = max((p for p, good in zip(periods_ms, ok) if good and all(ok[:periods_ms.index(p) + 1])),
                            default=None)
                lim = {sens: largest_stable_period(robot, lw, gains.for_law(lw), QD, sensors=sens, scheme=scheme)
                       for sens in (False, True)}
                rate = (law_modes(robot, lw, gains.for_law(lw), QD, looks * 1e-3, sensors=True,
                                  scheme=scheme)[0].decay_rate
                        if looks else None)
                marks = " ".join(f"{p}:{'ok' if good else '--'}" for p, good in zip(periods_ms, ok))
                print(f"{lw.value:8s} {scheme:9s} sampled-data limit {1e3 * lim[False]:.2f} ms ideal, "
                      f"{1e3 * lim[True]:.2f} ms encoders; the 4 s step looks well damped up to {looks} ms "
                      f"(slowest mode there {rate} 1/s)   [{marks}]")
                res["period"]["rows"].append(  # type: ignore[index]
                    {"law": lw.value, "scheme": scheme, "limit_ideal_s": lim[False], "limit_encoders_s": lim[True],
                     "looks_well_damped_ms": looks, "slowest_decay_rate_there": rate, "well_damped": ok})
    print(f"\nload average at end: {os.getloadavg()}")
    print(f"results written to {record('sim', res, markdown(res))}")


def markdown(res: dict) -> dict[str, str]:
    """The tables of the docs: ``sim.md`` (speed, batch, compile), ``sim_period.md`` (the control period)."""
    one, batch, comp = res["single_run"], res["batch"], res["compile"]
    runs = table(["4 s PBC-LSE run (built-in robot, 1 kHz, nominal)", "time [ms]", "vs the baseline",
                  "target", "max abs(q - q_ref) [rad]"],
                 [["baseline: plain Python + RK4, exact state", f"{1e3 * one['baseline_exact_s']:.1f}", "1", "",
                   f"{one['error_baseline_rad']:.1e}"],
                  ["baseline: plain Python + RK4, encoders", f"{1e3 * one['baseline_encoders_s']:.1f}", "1", "", ""],
                  ["compiled, encoders", f"{1e3 * one['compiled_encoders_s']:.2f}",
                   f"{one['speedup_compiled_encoders']:.0f}x", f">= {one['targets']['compiled']}x", ""],
                  ["compiled, exact state", f"{1e3 * one['compiled_exact_s']:.2f}",
                   f"{one['speedup_compiled_exact']:.0f}x", f">= {one['targets']['compiled']}x",
                   f"{one['error_compiled_rad']:.1e}"],
                  ["interpreted fallback, encoders", f"{1e3 * one['interpreted_encoders_s']:.1f}",
                   f"{one['speedup_interpreted']:.1f}x", f">= {one['targets']['interpreted']}x", ""]])
    runs += (f"\n\nBest of {one['reps']} runs on both sides, {one['substeps']} RK4 substeps per tick each; q_ref: "
             f"64 substeps. Compiled and baseline trajectories differ by {one['compiled_vs_baseline_rad']:.1e} rad "
             f"({one['compiled_vs_baseline_encoders_rad']:.1e} rad with encoders).")
    other = table(["", "measured", "target"],
                  [["batch of 64 perturbed robots, wall", f"{batch['per_s']:.0f} simulations/s "
                    f"({1e3 * batch['wall_s']:.0f} ms)", f">= {batch['target_per_s']}/s"],
                   ["batch, CPU per simulation", f"{1e3 * batch['cpu_per_run_s']:.2f} ms "
                    f"({batch['projected_per_s_two_idle_cores']:.0f}/s projected on 2 idle cores)", ""],
                   ["first compile (SX build, C, gcc, load)", f"{comp['first_s']:.2f} s",
                    f"< {comp['target_first_s']:g} s"],
                   ["cache hit, best / worst of 5", f"{1e3 * comp['cache_hit_best_s']:.1f} / "
                    f"{1e3 * comp['cache_hit_worst_s']:.1f} ms", f"< {1e3 * comp['target_hit_s']:.0f} ms"]])
    rows = []
    for r in res["period"]["rows"]:
        rate = r["slowest_decay_rate_there"]
        rows.append([r["law"], r["scheme"], f"{1e3 * r['limit_ideal_s']:.2f}", f"{1e3 * r['limit_encoders_s']:.2f}",
                     f"{r['looks_well_damped_ms']}" if r["looks_well_damped_ms"] else "none",
                     "" if rate is None else f"{rate:.3g}"])
    period = table(["law", "proxy update", "sampled-data limit, ideal sensors [ms]",
                    "sampled-data limit, encoders [ms]", "largest period whose 4 s step looks well damped [ms]",
                    "slowest mode's decay rate there [1/s]"], rows)
    period += ("\n\nSampled-data limit: the largest control period with a Schur-stable linearised loop "
               "(`fjr_symbolic.sim.largest_stable_period`, the figure of `fjr verify`'s `sampled_data_stable`). "
               "Looks well damped: every joint's overshoot <= 25 %, Amp <= 0.15 rad, settled in the 2 % band "
               "within the 4 s (encoders, periods " + ", ".join(str(p) for p in res["period"]["periods_ms"]) +
               " ms); a negative decay rate is a growing mode the 4 s run does not show.")
    return {"": runs + "\n\n" + other, "period": period}


if __name__ == "__main__":
    Path(__file__)  # noqa: B018
    main()
