"""Benchmark of the tuning panel's redraw (issue 13): event-to-figure time against the 100 ms target.

Built-in robot, PBC-LSE with PBC beside it for comparison (as notebook 03 opens the panel),
4 s at 1 kHz with the encoder model, the paper's gains to start.  No browser: the benchmark
moves the panel's sliders itself (``panel.set(key, value)`` sets the ipywidgets slider's
``value``, whose observer is the panel's callback, exactly what a slider event in the kernel
does) and times from the assignment to the return of the callback, which by then has

* re-run the compiled closed loop (the tuned law; the comparison law too when the set point
  or a switch moved),
* recomputed the paper's indexes and the slowest modes of the linearised loop,
* put the new data into the figure's lines, rendered the Agg canvas (``canvas.draw()`` when the
  axes limits changed, else the cached background and the tuned law's lines) and encoded it as
  the PNG the browser receives (``Image.value``).

What the browser then does (receive ~0.1 MB over the comm, decode, paint) is not in the number.

Events, seeded: *drags* (one slider moved 1/200 of its range per event, 25 events a drag, as
``continuous_update`` reports a drag) and *jumps* (a click on a slider's track: uniform in the
range, log-uniform on log sliders, and the two switches).  Wall-clock and CPU time (of this
process; on a loaded machine the wall time also holds the other processes' turns).  Side by side:

1. baseline: what a competent engineer writes first in a notebook callback: a fresh
   ``fjr_symbolic.sim.simulate`` (the compiled horizon found in the disk cache and loaded),
   ``law_modes``, a new pyplot figure, ``fig.savefig`` to PNG -- same runs, same figure size;
2. the panel (one compiled Simulator per law x sensor model, reused; lines updated in place;
   blitted Agg canvas);
3. the panel with the full Agg render forced on every event (axes, ticks, legends redrawn):
   the worst case, when every move changes the axis limits.

Run: ``.venv/bin/python benchmarks/bench_panel.py [--events N]``.  Other processes slow every
number; the load average is printed at the start and the end.  The numbers go to
``benchmarks/results/panel.json`` and ``panel.md`` (:mod:`record`).
"""

from __future__ import annotations

import argparse
import io
import os
import time

import numpy as np
from record import record, table

from fjr_symbolic import load_robot, paper_gains
from fjr_symbolic.gains import LawName
from fjr_symbolic.interactive import TuningPanel
from fjr_symbolic.sim import Scenario, law_modes, simulate

TARGET_MS = 100.0


def jumps(panel: TuningPanel, count: int, seed: int = 13) -> list[tuple[str, object]]:
    """Seeded jumps (a click on a slider's track): uniform in the range (log-uniform on log sliders),
    over every gain slider, the set points and the two switches."""
    rng = np.random.default_rng(seed)
    keys = [*panel.specs, *(k for k in panel.sliders if k.startswith("qd")), "disturbance", "encoders"]
    out: list[tuple[str, object]] = []
    for _ in range(count):
        key = keys[rng.integers(len(keys))]
        if key in ("disturbance", "encoders"):
            out.append((key, bool(rng.integers(2))))
        elif key in panel.specs:
            s = panel.specs[key]
            u = rng.uniform()
            out.append((key, s.lower * (s.upper / s.lower) ** u if s.log else s.lower + u * (s.upper - s.lower)))
        else:
            out.append((key, float(rng.uniform(0.2, 0.9))))
    return out


def drags(panel: TuningPanel, count: int, seed: int = 14, step: float = 0.005,
          length: int = 25) -> list[tuple[str, object]]:
    """Seeded drags: a random gain or set-point slider moved ``length`` events in one direction by
    ``step`` of its (log) range per event, as ``continuous_update`` reports a drag (about one event
    per pixel of a 330 px slider: 1/200 of the range)."""
    rng = np.random.default_rng(seed)
    keys = [*panel.specs, *(k for k in panel.sliders if k.startswith("qd"))]
    values = panel.values()
    out: list[tuple[str, object]] = []
    while len(out) < count:
        key = keys[rng.integers(len(keys))]
        sign = 1.0 if rng.integers(2) else -1.0
        for _ in range(length):
            v = values[key]
            if key in panel.specs:
                s = panel.specs[key]
                if s.log:
                    v = float(np.clip(v * (s.upper / s.lower) ** (sign * step), s.lower, s.upper))
                else:
                    v = float(np.clip(v + sign * step * (s.upper - s.lower), s.lower, s.upper))
            else:
                v = float(np.clip(v + sign * step * 3.0, -1.5, 1.5))
            values[key] = v
            out.append((key, v))
    return out[:count]


def apply(panel: TuningPanel, key: str, value: object) -> None:
    if key in ("disturbance", "encoders"):
        getattr(panel, key).value = value
    else:
        panel.set(key, float(value))


def time_panel(panel: TuningPanel, plan: list[tuple[str, object]],
               full_render: bool = False) -> tuple[np.ndarray, np.ndarray, dict]:
    """Wall-clock and CPU (this process) seconds from each slider assignment to the callback's return."""
    wall, cpu, parts = [], [], {"simulate": [], "indexes": [], "draw": []}
    for key, value in plan:
        if full_render:
            panel.view._axes_layer = None
        before = panel.last_seconds
        t0, c0 = time.perf_counter(), time.process_time()
        apply(panel, key, value)
        t1, c1 = time.perf_counter(), time.process_time()
        if panel.last_seconds is before:  # a switch set to its current value fires no event
            continue
        wall.append(t1 - t0)
        cpu.append(c1 - c0)
        for k, values in parts.items():
            values.append(panel.last_timings[k])
    return np.array(wall), np.array(cpu), {k: np.median(v) for k, v in parts.items()}


def baseline_event(robot, gains, compare_gains, scenario: Scenario) -> bytes:
    """Everything rebuilt per event: simulator load, runs, indexes, modes, a new pyplot figure, PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {LawName.PBC_LSE: simulate(robot, LawName.PBC_LSE, gains, scenario),
            LawName.PBC: simulate(robot, LawName.PBC, compare_gains, scenario)}
    for law, r in runs.items():
        r.metrics()
        law_modes(robot, law, gains if law is LawName.PBC_LSE else compare_gains, scenario.qd)
    fig, (ax_q, ax_tau) = plt.subplots(2, 1, sharex=True, figsize=(8.0, 5.6), dpi=80)
    for k, (law, r) in enumerate(runs.items()):
        for i in range(r.q.shape[0]):
            ax_q.plot(r.t, r.q[i], color=f"C{i}", ls="-" if k == 0 else "--", label=f"q{i + 1} {law.value}")
            ax_tau.step(r.t, r.tau[i], where="post", color=f"C{i}", ls="-" if k == 0 else "--")
            if k == 0:
                ax_q.axhline(r.qd[i], color=f"C{i}", ls=":")
    ax_q.legend(loc="lower right")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def time_baseline(panel: TuningPanel, plan: list[tuple[str, object]]) -> tuple[np.ndarray, np.ndarray]:
    wall, cpu = [], []
    for key, value in plan:
        apply(panel, key, value)  # only to know the gains and scenario of the event (not timed)
        gains, compare, sc = panel.gains(), panel.compare_gains, panel.scenario()
        t0, c0 = time.perf_counter(), time.process_time()
        baseline_event(panel.robot, gains, compare, sc)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return np.array(wall), np.array(cpu)


def stats(label: str, wall: np.ndarray, cpu: np.ndarray) -> str:
    ms = [1e3 * f(a) for a in (wall, cpu) for f in (np.median, lambda x: np.percentile(x, 95))]
    verdict = "under" if ms[1] < TARGET_MS else "OVER"
    return (f"{label:52s} {wall.size:5d} {ms[0]:8.1f} {ms[1]:8.1f} {ms[2]:8.1f} {ms[3]:8.1f}   "
            f"{verdict} {TARGET_MS:.0f} ms")


def summary(wall: np.ndarray, cpu: np.ndarray) -> dict[str, float]:
    """Median and 95th percentile of the wall and CPU times [s], and the event count."""
    return {"events": int(wall.size), "wall_median_s": float(np.median(wall)),
            "wall_p95_s": float(np.percentile(wall, 95)), "cpu_median_s": float(np.median(cpu)),
            "cpu_p95_s": float(np.percentile(cpu, 95))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--events", type=int, default=200, help="slider events per variant (default 200)")
    args = ap.parse_args()
    load0 = [round(x, 2) for x in os.getloadavg()]
    print(f"load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} CPUs)")
    robot = load_robot(None)
    t0 = time.perf_counter()
    panel = TuningPanel(robot, paper_gains(robot.n), compare=LawName.PBC)
    print(f"panel built and first figure drawn in {time.perf_counter() - t0:.2f} s "
          f"({panel.view.figure.canvas.get_width_height()} px figure, {len(panel.sliders)} sliders)")
    # warm up: both sensor models and both cases of both laws loaded, linearisations built
    for key, value in (("encoders", False), ("disturbance", True), ("encoders", True), ("disturbance", False)):
        apply(panel, key, value)
    print(f"\n{'variant':52s} {'events':>5s} {'wall':>8s} {'wall':>8s} {'CPU':>8s} {'CPU':>8s}   (wall p95)")
    print(f"{'':52s} {'':5s} {'median':>8s} {'p95':>8s} {'median':>8s} {'p95':>8s}   [ms]")
    plan_jump, plan_drag = jumps(panel, args.events), drags(panel, args.events)
    bw, bc = time_baseline(panel, plan_jump[: max(20, args.events // 5)])
    print(stats("1. baseline: rebuild simulator + new pyplot figure", bw, bc))
    rows = {}
    for label, plan, full in (("2a. panel, drags", plan_drag, False), ("2b. panel, jumps", plan_jump, False),
                              ("3. worst case: jumps, full Agg render forced", plan_jump, True)):
        panel.reset()
        rows[label] = time_panel(panel, plan, full)
        print(stats(label, *rows[label][:2]))
    for label, (_, _, parts) in rows.items():
        print(f"  median parts of {label} [ms]: simulate {1e3 * parts['simulate']:.1f}, indexes + modes "
              f"{1e3 * parts['indexes']:.1f}, figure (render + PNG) {1e3 * parts['draw']:.1f}")
    print(f"speed-up of the panel (2b) over the baseline, median wall: "
          f"{np.median(bw) / np.median(rows['2b. panel, jumps'][0]):.1f}x")
    print(f"load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    variants = {"1. baseline: rebuild simulator + new pyplot figure": summary(bw, bc)}
    variants.update({label: {**summary(w, c), "parts_median_s": {k: float(v) for k, v in parts.items()}}
                     for label, (w, c, parts) in rows.items()})
    out = {"events": args.events, "target_s": TARGET_MS / 1e3, "load_average_start": load0, "variants": variants}
    md = table(["variant", "events", "wall median / p95 [ms]", "CPU median / p95 [ms]", "p95 wall vs the target"],
               [[label, v["events"], f"{1e3 * v['wall_median_s']:.1f} / {1e3 * v['wall_p95_s']:.1f}",
                 f"{1e3 * v['cpu_median_s']:.1f} / {1e3 * v['cpu_p95_s']:.1f}",
                 f"{'under' if v['wall_p95_s'] < out['target_s'] else 'over'} {TARGET_MS:.0f} ms"]
                for label, v in variants.items()])
    md += ("\n\nFrom the slider assignment to the callback's return with the new PNG in the `Image` widget "
           "(runs, indexes, modes, line data, Agg render, PNG encode; not the browser's decode and paint), "
           "PBC-LSE with PBC beside it; drags move a slider 1/200 of its range per event, jumps click anywhere "
           "on a slider or a switch.")
    print(f"results written to {record('panel', out, md)}")


if __name__ == "__main__":
    main()
