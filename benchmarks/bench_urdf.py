"""Benchmark of a 7-joint URDF arm (the Franka Panda of example-robot-data, series-elastic drives).

Prints, beside the built-in 2-joint planar robot where a comparison means something:

* model build time: ``build_model`` (numeric and symbolic parameters; adam's CasADi CRBA,
  the A1 trigonometric bound over 3^7 points, 4000 sampled q), and one evaluation of
  M(q) and g(q) as a compiled CasADi Function beside Pinocchio's numeric ``crba`` +
  ``computeGeneralizedGravity`` (the library a competent engineer would call), same q;
* simulation: build time of the compiled horizon (C compile included) and the real-time
  factor of a 2 s PBC-LSE run (simulated time / wall time, median of 5 runs);
* the generated C controller: gcc -O2 compile time, ``fjr_step`` median ns per call on a
  recorded 3 s closed loop and callgrind instructions per call (as bench_codegen.py), and
  the Cortex-M4F code size (single precision, -O2 and -Os).

Usage: ``python benchmarks/bench_urdf.py [--reps 21]``.  The numbers go to
``benchmarks/results/urdf.json`` and ``urdf.md`` (:mod:`record`).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from record import record, table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from urdf_helpers import PANDA_URDF, package_urdf, write_panda_robot  # noqa: E402

from fjr_symbolic.codegen import CodegenOptions, generate, write_files  # noqa: E402
from fjr_symbolic.errors import FJRInputError  # noqa: E402
from fjr_symbolic.functions import named_function  # noqa: E402
from fjr_symbolic.gains import LawName, load_gains, paper_gains  # noqa: E402
from fjr_symbolic.model import build_model  # noqa: E402
from fjr_symbolic.robot import load_robot  # noqa: E402
from fjr_symbolic.sim import Scenario, Simulator  # noqa: E402
from fjr_symbolic.target.host_measure import m4_size, measure_controller  # noqa: E402

PANDA_GAINS = Path(__file__).resolve().parents[1] / "tests" / "data" / "urdf" / "panda_gains.toml"
PANDA_QD = (0.3, -0.4, 0.2, -1.8, 0.1, 1.5, 0.5)
PANDA_Q0 = (0.2, -0.3, 0.1, -1.7, 0.0, 1.4, 0.4)


def timed(fn, repeat: int = 3) -> float:
    """Median wall time of ``fn()`` [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def eval_times(robot, reps: int = 2000) -> tuple[float, float | None]:
    """Mean us per M(q) + g(q) evaluation: compiled CasADi Function of our model, Pinocchio numeric."""
    m = build_model(robot)
    f = named_function("mg", {"q": m.q}, {"M": m.M, "g": m.g})
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            f.generate("mg.c")
            subprocess.run(["gcc", "-O2", "-fPIC", "-shared", "mg.c", "-o", "mg.so"], check=True)
            fc = ca.external("mg", str(Path(tmp) / "mg.so"))
        finally:
            os.chdir(cwd)
        qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (reps, robot.n))
        t0 = time.perf_counter()
        for q in qs:
            fc(q)
        ours = (time.perf_counter() - t0) / reps * 1e6
    try:
        import pinocchio as pin
    except ImportError:
        return ours, None
    full = pin.buildModelFromUrdf(str(package_urdf(PANDA_URDF)))
    pm = pin.buildReducedModel(full, [list(full.names).index(j) for j in robot.locked_joints], pin.neutral(full))
    pm.gravity.linear = np.array(robot.gravity_vector)
    data = pm.createData()
    t0 = time.perf_counter()
    for q in qs:
        pin.crba(pm, data, q)
        pin.computeGeneralizedGravity(pm, data, q)
    return ours, (time.perf_counter() - t0) / reps * 1e6


def sim_numbers(robot, gains, qd, q0) -> tuple[float, float]:
    """(build s, real-time factor) of a 2 s PBC-LSE run with the compiled backend."""
    sc = Scenario(qd=qd, q0=q0, duration=2.0)
    t0 = time.perf_counter()
    sim = Simulator(robot, LawName.PBC_LSE, sc, backend="compiled")
    build = time.perf_counter() - t0
    run = timed(lambda: sim.run(gains), repeat=5)
    return build, sc.duration / run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=21, help="timed passes over the trajectory (default 21)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        os.environ.setdefault("FJR_CACHE_DIR", str(work / "cache"))  # the build time includes the C compile
        panda = load_robot(write_panda_robot(work))
        planar = load_robot(None)
        pg, bg = load_gains(PANDA_GAINS), paper_gains(2)
        print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (times inflate under load; "
              "instruction counts do not)\n")
        print(f"{'model build [s]':<44}{'Panda (7, URDF)':>18}{'planar 2-dof':>16}")
        md_rows: list[list[str]] = []
        for label, kw in (("build_model(robot)", {}), ("build_model(robot, symbolic=True)", {"symbolic": True})):
            a = timed(lambda kw=kw: build_model(panda, **kw))
            b = timed(lambda kw=kw: build_model(planar, **kw))
            print(f"{label:<44}{a:>18.2f}{b:>16.2f}")
            md_rows.append([f"`{label}` [s]", f"{a:.2f}", f"{b:.2f}"])
        ours, pin_us = eval_times(panda)
        md_rows.append(["one M(q) + g(q) evaluation from Python: our model as CasADi-generated C / Pinocchio `crba` + "
                        "`computeGeneralizedGravity` [us]", f"{ours:.2f} / " + (f"{pin_us:.2f}" if pin_us else "n/a"),
                        ""])
        print(f"\nM(q) + g(q) of the Panda, one evaluation [us]: CasADi-generated C (-O2) {ours:.2f}, "
              f"Pinocchio crba + computeGeneralizedGravity {pin_us:.2f}" if pin_us else f"{ours:.2f} (no Pinocchio)")

        print(f"\n{'simulation (PBC-LSE, 2 s, 1 kHz, compiled)':<44}{'Panda (7, URDF)':>18}{'planar 2-dof':>16}")
        pa, pb = sim_numbers(panda, pg, PANDA_QD, PANDA_Q0), sim_numbers(planar, bg, (0.6, 0.5), (0.0, 0.0))
        print(f"{'horizon build incl. C compile [s]':<44}{pa[0]:>18.1f}{pb[0]:>16.1f}")
        print(f"{'real-time factor [-]':<44}{pa[1]:>18.1f}{pb[1]:>16.1f}")
        md_rows.append(["simulator build, horizon and C compile [s]", f"{pa[0]:.1f}", f"{pb[0]:.1f}"])
        md_rows.append(["simulation real-time factor (PBC-LSE, 2 s at 1 kHz, compiled) [-]", f"{pa[1]:.1f}",
                        f"{pb[1]:.1f}"])

        print(f"\n{'generated C (PBC-LSE)':<44}{'Panda (7, URDF)':>18}{'planar 2-dof':>16}")
        rows: dict[str, list[str]] = {k: [] for k in ("gcc -O2 compile [s]", "fjr_step median [ns]",
                                                       "fjr_step instructions (callgrind)",
                                                       "mean Newton iterations per tick",
                                                       "Cortex-M4F text, single -O2 [bytes]",
                                                       "Cortex-M4F text, single -Os [bytes]")}
        refused: list[str] = []
        for label, robot, gains, qd in (("panda", panda, pg, PANDA_QD), ("planar", planar, bg, (0.6, 0.5))):
            d, single = work / f"c_{label}", work / f"s_{label}"
            write_files(generate(robot, gains, CodegenOptions(qd=qd)), d)
            try:
                write_files(generate(robot, gains, CodegenOptions(qd=qd, precision="single")), single)
            except FJRInputError as exc:   # the precision criterion refuses a float build for this arm
                print(f"{label}: fjr codegen --precision single refused: {exc.reason}")
                refused.append(label)
            t0 = time.perf_counter()
            subprocess.run(["gcc", "-std=c99", "-O2", "-c", str(d / "fjr_controller.c"), "-o", str(work / "o.o")],
                           check=True)
            rows["gcc -O2 compile [s]"].append(f"{time.perf_counter() - t0:.2f}")
            (work / f"m_{label}").mkdir()
            meas = measure_controller(d, robot, work / f"m_{label}", reps=args.reps)
            rows["fjr_step median [ns]"].append(f"{meas['median_ns']:.0f}")
            ins = meas["instructions"]
            rows["fjr_step instructions (callgrind)"].append(f"{ins:,.0f}" if ins else "n/a")
            rows["mean Newton iterations per tick"].append(f"{meas['mean_newton_iterations']:.2f}")
            for key, flags in (("Cortex-M4F text, single -O2 [bytes]", ("-O2",)),
                               ("Cortex-M4F text, single -Os [bytes]", ("-Os",))):
                size = None if label in refused else m4_size(single, work, flags)
                rows[key].append("refused (*)" if label in refused else f"{size:,}" if size else "n/a")
        for key, (a, b) in rows.items():
            print(f"{key:<44}{a:>18}{b:>16}")
            md_rows.append([f"generated C: {key}", a, b])
        load = [round(x, 2) for x in os.getloadavg()]
    out = {"reps": args.reps, "rows": md_rows, "load_average_end": load, "float_refused": refused}
    md = table(["quantity", "Panda (7 joints, URDF)", "built-in planar 2-dof"], md_rows)
    md += ("\n\nPanda of example-robot-data with the series-elastic drives of `tests/urdf_helpers.py` and the "
           "gains `tests/data/urdf/panda_gains.toml`; the generated C's time and instructions per `fjr_step` on a "
           "recorded 3 s closed loop (gcc -O2, generic x86-64, callgrind)." +
           (" (*): `fjr codegen --precision single` refuses this arm (float resolves q_bar to more than one count "
            "of its finest link encoder: the precision criterion); the size is of the build with --clamp-tolerance."
            if refused else ""))
    print(f"results written to {record('urdf', out, md)}")


if __name__ == "__main__":
    main()
