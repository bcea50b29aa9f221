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
6. the largest control period at which each proxy discretisation still gives a
   well-damped response (definition printed below), PBC-LSE and PBC, encoders on.

Run: ``.venv/bin/python benchmarks/bench_sim.py`` (``make bench``).  Other processes on
the machine slow every number; the load average is printed at the start and the end.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from numpy_baseline import Plain2DOF, run_baseline

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.robot import load_robot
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
    print(f"load average at start: {os.getloadavg()}  ({os.cpu_count()} CPUs)")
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

        print("\n== compile and cache ==")
        print(f"first compile (SX build + C + gcc + load): {first:.2f} s (target < 5 s); "
              f"shared object {sim.load_info.path.stat().st_size / 1e3:.0f} kB")
        print(f"cache hit: {min(hits) * 1e3:.1f} ms best, {max(hits) * 1e3:.1f} ms worst of 5 (target < 50 ms)")

        print("\n== largest control period with a well-damped response (encoders, paper gains) ==")
        print("well-damped: on every joint overshoot <= 25 %, Amp <= 0.15 rad, settled in the 2 % band "
              "within 4 s; substeps scale with dt")
        periods_ms = (1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20)
        for lw in (LawName.PBC_LSE, LawName.PBC):
            for scheme in ("explicit", "implicit"):
                ok = []
                for p in periods_ms:
                    s = sc.with_(dt=p * 1e-3, scheme=scheme)
                    m = Simulator(robot, lw, s, backend="interpreted").run(gains).metrics()
                    ok.append(well_damped(m))
                largest = max((p for p, good in zip(periods_ms, ok) if good and all(ok[:periods_ms.index(p) + 1])),
                              default=None)
                marks = " ".join(f"{p}:{'ok' if good else '--'}" for p, good in zip(periods_ms, ok))
                print(f"{lw.value:8s} {scheme:9s} largest {largest} ms   [{marks}]")
    print(f"\nload average at end: {os.getloadavg()}")


if __name__ == "__main__":
    Path(__file__)  # noqa: B018
    main()
