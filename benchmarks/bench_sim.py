"""Benchmark of the firmware-rate simulation, all numbers measured side by side in one run.

Built-in robot, 4 s at 1 kHz, PBC-LSE with the paper's gains, nominal case.

1. baseline: numpy right-hand side of (1) (2-DOF closed form, checked against the model) +
   ``scipy.integrate.solve_ivp`` RK45 (rtol 1e-8, atol 1e-10) between ticks, the law as the
   CasADi law Function called once per tick, same sensors/saturation/ZOH as the simulator;
2. compiled single run (generated C, cached), its speed-up and its error against the
   baseline and against a 64-substep reference (exact state: an encoder count flipped by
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

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.laws import build_law_function
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import RobotDescription, load_robot
from fjr_symbolic.sim.closed_loop import gain_names, plant_parameters
from fjr_symbolic.sim.scenario import Scenario
from fjr_symbolic.sim.simulator import Simulator

QD = (0.6, 0.5)


def numpy_rhs(robot: RobotDescription):  # noqa: ANN201
    """Plain numpy right-hand side of (1) for the 2-DOF planar arm (closed form)."""
    v = {k: robot.vector(k) for k in ("link_mass", "link_length", "link_com", "link_inertia", "stiffness",
                                       "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous",
                                       "link_coulomb")}
    m1, m2 = v["link_mass"]
    l1 = v["link_length"][0]
    lc1, lc2 = v["link_com"]
    i1, i2 = v["link_inertia"]
    a = i1 + i2 + m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2)
    b = m2 * l1 * lc2
    c = i2 + m2 * lc2 ** 2
    c1, c2 = robot.gravity * (m1 * lc1 + m2 * l1), robot.gravity * m2 * lc2
    K, J = v["stiffness"], v["motor_inertia"]
    w = 0.01

    def f(t: float, x: np.ndarray, tau: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        q1, q2, th1, th2, dq1, dq2, dth1, dth2 = x
        cq2, sq2 = np.cos(q2), np.sin(q2)
        M = np.array([[a + 2 * b * cq2, c + b * cq2], [c + b * cq2, c]])
        cdq = np.array([-b * sq2 * (2 * dq1 * dq2 + dq2 ** 2), b * sq2 * dq1 ** 2])
        s12 = np.sin(q1 + q2)
        g = np.array([c1 * np.sin(q1) + c2 * s12, c2 * s12])
        dq, dth = np.array([dq1, dq2]), np.array([dth1, dth2])
        tc = K * (np.array([th1, th2]) - np.array([q1, q2]))
        fl = v["link_viscous"] * dq + v["link_coulomb"] * np.tanh(dq / w)
        fm = v["motor_viscous"] * dth + v["motor_coulomb"] * np.tanh(dth / w)
        ddq = np.linalg.solve(M, tc - cdq - g - fl + tau_ext)
        ddth = (tau - fm - tc) / J
        return np.concatenate([dq, dth, ddq, ddth])

    return f


def check_numpy_rhs(robot: RobotDescription, f) -> float:  # noqa: ANN001
    """Largest difference between the numpy rhs and the symbolic model's, at random states."""
    m = build_model(robot)
    tm = ca.SX.sym("tm", 2)
    fm = ca.Function("rhs", [m.state, tm], [m.rhs(tm)])
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(200):
        x, tau = rng.uniform(-2, 2, 8), rng.uniform(-5, 5, 2)
        worst = max(worst, float(np.max(np.abs(f(0, x, tau, np.zeros(2)) - np.array(fm(x, tau)).ravel()))))
    return worst


def baseline(robot: RobotDescription, law: LawName, gains, sc: Scenario, ideal: bool) -> tuple[np.ndarray, float]:
    """The plain baseline run; returns (q of shape (2, T), seconds)."""
    f = numpy_rhs(robot)
    law_fn = build_law_function(build_model(robot), law, sc.scheme, sc.newton_cap)
    g = gains.arrays()
    extra = {"newton_tol": g.pop("newton_tol"), "newton_max_iter": float(gains.newton_max_iter)} \
        if "newton_tol" in gain_names(law) else {}
    g = {**g, **extra}
    lim = robot.vector("torque_limit")
    mres, lres = robot.sensors.resolution()
    Q = lambda x, r: r * np.floor(x / r + 0.5)  # noqa: E731
    dt, T, n = sc.dt, sc.ticks, 2
    x = np.zeros(8)
    z, qbar = np.zeros(n), np.zeros(n)
    prev_q, prev_th = (x[:2].copy(), x[2:4].copy()) if ideal else (Q(x[:2], lres), Q(x[2:4], mres))
    qs = np.zeros((n, T))
    start = time.perf_counter()
    for k in range(T):
        qs[:, k] = x[:2]
        if ideal:
            qm, thm, dqm, dthm = x[:2], x[2:4], x[4:6], x[6:8]
        else:
            qm, thm = Q(x[:2], lres), Q(x[2:4], mres)
            dqm, dthm = (qm - prev_q) / dt, (thm - prev_th) / dt
            prev_q, prev_th = qm, thm
        out = law_fn(q=qm, theta=thm, dq=dqm, dtheta=dthm, z=z, qbar0=qbar, qd=np.array(QD), dt=dt, **g)
        tau = np.clip(np.array(out["tau"]).ravel(), -lim, lim)
        if k == T - 1:
            break
        sol = solve_ivp(f, (0.0, dt), x, method="RK45", rtol=1e-8, atol=1e-10, args=(tau, np.zeros(n)))
        x = sol.y[:, -1]
        z = z + dt * np.array(out["z_dot"]).ravel()
        qbar = np.array(out["qbar"]).ravel()
    return qs, time.perf_counter() - start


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
    print(f"numpy rhs vs symbolic model: max diff {check_numpy_rhs(robot, numpy_rhs(robot)):.1e}")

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

        print("\n== single run: 4 s at 1 kHz, PBC-LSE, nominal ==")
        q_base, t_base = baseline(robot, law, gains.pbc_lse, sc, ideal=True)
        _, t_base_enc = baseline(robot, law, gains.pbc_lse, sc, ideal=False)
        t_comp = best_of(lambda: sim.run(gains), 20)
        t_comp_ideal = best_of(lambda: sim_ideal.run(gains), 20)
        t_interp = best_of(lambda: interp.run(gains), 5)
        q_fast = sim_ideal.run(gains).q
        q_ref = ref.run(gains).q
        print(f"baseline numpy + solve_ivp RK45 (exact state) {t_base * 1e3:9.1f} ms")
        print(f"baseline numpy + solve_ivp RK45 (encoders)    {t_base_enc * 1e3:9.1f} ms")
        print(f"compiled, encoders                            {t_comp * 1e3:9.2f} ms   "
              f"speed-up {t_base_enc / t_comp:6.0f}x  (target >= 300x)")
        print(f"compiled, exact state                         {t_comp_ideal * 1e3:9.2f} ms   "
              f"speed-up {t_base / t_comp_ideal:6.0f}x")
        print(f"interpreted fallback, encoders                {t_interp * 1e3:9.1f} ms   "
              f"speed-up {t_base_enc / t_interp:6.0f}x  (target >= 30x)")
        print(f"error of the compiled run ({sc.substeps_for(law)} RK4 substeps): max|q - q_ref| = "
              f"{np.max(np.abs(q_fast - q_ref)):.1e} rad vs 64 substeps, "
              f"{np.max(np.abs(q_fast - q_base)):.1e} rad vs the solve_ivp baseline (target <= 1e-6)")
        print(f"64-substep reference vs solve_ivp baseline: {np.max(np.abs(q_ref - q_base)):.1e} rad")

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
