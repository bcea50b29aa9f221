"""Benchmark of the generated C controller: time and instructions per fjr_step, M4 size.

Runs, for the built-in robot and the paper's gains:

* a 3 s closed-loop step response (q_d = (0.6, 0.5), 1 kHz, RK4 plant) with the compiled
  controller in the loop, recording the sensor signals (so that Newton is warm-started as
  on the arm: the typical case);
* a C harness that replays those signals through ``fjr_step``: median ns per call over
  repetitions (``-O2``, generic x86-64), and ``valgrind --tool=callgrind`` instructions per
  call (a count is repeatable where a time is not);
* the same for a naive baseline: CasADi's own code of ``build_law_function`` (Newton fully
  unrolled to the cap, no CSE, libm sin/cos at every iteration) plus saturation, at the
  simulator's cap (``SIM_NEWTON_CAP`` = 3, which a competent engineer would pick: it gives
  the same run as 5, tested) and, for reference, at the generated code's loop bound; the
  torque difference between the two caps along the trajectory is printed beside the ratios
  (the generated code exits its loop when the step is below tol, so its cost does not grow
  with its bound);
* the Cortex-M4F code size of the single-precision build (``arm-none-eabi-gcc -O2``).

Usage: ``python benchmarks/bench_codegen.py [--reps 51]``.  Targets: <= 150 ns and <= 1,300
instructions per call.  The numbers go to ``benchmarks/results/codegen.json`` and ``codegen.md``
(:mod:`record`): every figure of one run, side by side.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
from record import record, table

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.defaults import SIM_NEWTON_CAP
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.laws import build_law_function
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot
from fjr_symbolic.target.host_measure import (
    OURS,
    callgrind_per_call,
    compile_bench,
    m4_size,
    record_trajectory,
    time_step,
)

TICKS = 3000
QD = (0.6, 0.5)

NAIVE_SOURCE = r"""
#include "fjr_controller.h"
#include "naive.h"
static fjr_real Z[FJR_NJ], QBAR[FJR_NJ];
void naive_init(const fjr_real x[4 * FJR_NJ])
{
    int i;
    for (i = 0; i < FJR_NJ; ++i) { Z[i] = 0; QBAR[i] = x[FJR_NJ + i]; }
}
/* CasADi's fjr_pbc_lse (Newton unrolled to the cap) + saturation + e_p update: the naive step. */
int naive_step(const fjr_params *p, const fjr_real x[4 * FJR_NJ], fjr_real tau[FJR_NJ])
{
    const fjr_real *arg[fjr_pbc_lse_SZ_ARG];
    fjr_real *res[fjr_pbc_lse_SZ_RES], w[fjr_pbc_lse_SZ_W + 1], raw[FJR_NJ], zdot[FJR_NJ], qb[FJR_NJ], conv, H;
    fjr_real maxit = (fjr_real)p->newton_max_iter;
    int i;
    arg[0] = x; arg[1] = x + FJR_NJ; arg[2] = x + 2 * FJR_NJ; arg[3] = x + 3 * FJR_NJ; arg[4] = Z; arg[5] = QBAR;
    arg[6] = p->qd; arg[7] = &p->dt; arg[8] = p->Kp; arg[9] = p->Kd; arg[10] = p->S; arg[11] = p->Gamma;
    arg[12] = p->Km; arg[13] = p->rho; arg[14] = &p->KH; arg[15] = &p->newton_tol; arg[16] = &maxit;
    res[0] = raw; res[1] = zdot; res[2] = qb; res[3] = &conv; res[4] = &H;
    fjr_pbc_lse(arg, res, 0, w, 0);
    for (i = 0; i < FJR_NJ; ++i) {
        const fjr_real lim = p->torque_limit[i];
        tau[i] = raw[i] > lim ? lim : (raw[i] < -lim ? -lim : raw[i]);
        Z[i] += p->dt * zdot[i];
        QBAR[i] = qb[i];
    }
    return conv != 0;
}
"""

NAIVE = {"DECLS": "void naive_init(const fjr_real x[NX]);\n"
                  "int naive_step(const fjr_params *p, const fjr_real x[NX], fjr_real tau[FJR_NJ]);",
         "INIT": "naive_init(x)", "STEP": "naive_step(&P, x, tau)"}


def build_naive(work: Path, cap: int) -> None:
    """CasADi's plain code of the whole law with ``cap`` unrolled Newton iterations."""
    model = build_model(load_robot(None))
    f = build_law_function(model, "pbc_lse", newton_cap=cap)
    cg = ca.CodeGenerator("naive.c", {"with_header": True, "casadi_real": "double", "casadi_int": "int"})
    cg.add(f)
    cg.generate(str(work) + "/")
    header = (work / "naive.h").read_text()
    header += (f"\n#define fjr_pbc_lse_SZ_ARG {f.sz_arg()}\n#define fjr_pbc_lse_SZ_RES {f.sz_res()}\n"
               f"#define fjr_pbc_lse_SZ_W {f.sz_w()}\n")
    (work / "naive.h").write_text(header)


def law_torques(cap: int, xs: np.ndarray, gains, dt: float) -> np.ndarray:  # noqa: ANN001
    """The CasADi law (Newton unrolled to ``cap``) along the recorded sensor signals, warm-started
    and with e_p integrated as on the controller: tau per tick, shape (ticks, n)."""
    model = build_model(load_robot(None))
    f = build_law_function(model, "pbc_lse", newton_cap=cap)
    n = model.n
    g = gains.arrays()
    g["newton_max_iter"] = np.array([float(gains.newton_max_iter)])
    z, qbar = np.zeros(n), xs[0, n:2 * n].copy()
    out = np.zeros((xs.shape[0], n))
    for k, x in enumerate(xs):
        r = f(q=x[:n], theta=x[n:2 * n], dq=x[2 * n:3 * n], dtheta=x[3 * n:], z=z, qbar0=qbar, qd=np.array(QD),
              dt=dt, **g)
        out[k] = np.array(r["tau"]).ravel()
        z = z + dt * np.array(r["z_dot"]).ravel()
        qbar = np.array(r["qbar"]).ravel()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=51, help="timed passes over the trajectory (default 51)")
    args = parser.parse_args()
    robot, gains = load_robot(None), paper_gains(2)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        ours, single = work / "ours", work / "single"
        write_files(generate(robot, gains, CodegenOptions(qd=QD)), ours)
        write_files(generate(robot, gains, CodegenOptions(qd=QD, precision="single")), single)
        xs, iters = record_trajectory(ours, robot, TICKS)
        traj = work / "traj.bin"
        xs.astype(np.float64).tofile(traj)
        hist = np.bincount(iters)
        print(f"trajectory: {TICKS} ticks (3 s step response to q_d = {QD}); Newton iterations per tick: "
              + ", ".join(f"{k}: {c}" for k, c in enumerate(hist) if c) + f" (mean {iters.mean():.2f})")
        cap = generate(robot, gains, CodegenOptions(qd=QD)).info.newton_cap  # FJR_NEWTON_CAP of `ours`
        exes = {"fjr_step (generated)": (compile_bench(work, ours, "ours", OURS, []), "fjr_step")}
        caps = (SIM_NEWTON_CAP, cap) if cap != SIM_NEWTON_CAP else (cap,)
        for c in caps:
            d = work / f"naive{c}"
            d.mkdir()
            build_naive(d, c)
            (d / "naive_step.c").write_text(NAIVE_SOURCE)
            exes[f"naive CasADi law (cap {c})"] = (compile_bench(d, ours, f"naive{c}", NAIVE,
                                                                 [d / "naive_step.c", d / "naive.c"]), "naive_step")
        dt = 1e-3
        taus = {c: law_torques(c, xs, gains.pbc_lse, dt) for c in caps}
        dtau = float(np.max(np.abs(taus[caps[0]] - taus[caps[-1]])))
        print(f"accuracy: max |tau(cap {caps[0]}) - tau(cap {caps[-1]})| = {dtau:.1e} Nm along the trajectory "
              f"(the generated code computes the cap-{cap} law: tests/codegen/test_codegen_c.py)")
        rows = []
        for label, (exe, fn) in exes.items():
            median, best = time_step(exe, traj, args.reps)
            rows.append((label, median, best, callgrind_per_call(exe, traj, fn, TICKS)))
        load = os.getloadavg()[0]
        print(f"\n(gcc -O2, generic x86-64; {args.reps} passes; load average {load:.2f} on {os.cpu_count()} CPUs: "
              f"times are inflated when other jobs run, instruction counts are not)")
        print(f"{'variant':<32}{'median ns/call':>16}{'min ns/call':>14}{'instr/call':>14}")
        for label, med, mn, ir in rows:
            print(f"{label:<32}{med:>16.1f}{mn:>14.1f}{(f'{ir:,.0f}' if ir else 'n/a'):>14}")
        (l0, m0, _, i0) = rows[0]
        for label, m1, _, i1 in rows[1:]:
            ratio_i = f"{i1 / i0:.2f}" if i0 and i1 else "n/a"
            print(f"{'ratio ' + label.split(' (')[1].rstrip(')') + ' / generated':<32}{m1 / m0:>16.2f}{'':>14}"
                  f"{ratio_i:>14}   (torque within {dtau:.1e} Nm)")
        ok_t, ok_i = m0 <= 150, (i0 is not None and i0 <= 1300)
        print(f"targets: median <= 150 ns: {'met' if ok_t else 'NOT met'} ({m0:.1f}); "
              f"<= 1,300 instructions: {'met' if ok_i else 'NOT met'} ({i0:,.0f})" if i0 else "")
        print("\nCortex-M4F (arm-none-eabi-gcc -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard), "
              "fjr_controller.o text:")
        sizes = {}
        for label, d, flags in (("single, -O2", single, ("-O2",)), ("single, -Os", single, ("-Os",)),
                                ("double, -O2 (software double)", ours, ("-O2",))):
            size = m4_size(d, work, flags)
            sizes[label] = size
            print(f"  {label:<32}{(f'{size:,} bytes' if size else 'n/a (arm-none-eabi-gcc not installed)')}")
    results = {"reps": args.reps, "ticks": TICKS, "newton_iterations_histogram": hist.tolist(),
               "newton_iterations_mean": float(iters.mean()), "load_average_during": load,
               "torque_difference_between_caps_nm": dtau, "caps": list(caps),
               "variants": [{"label": label, "median_ns": med, "min_ns": mn, "instructions": ir}
                            for label, med, mn, ir in rows],
               "targets": {"median_ns": 150, "instructions": 1300}, "m4_text_bytes": sizes}
    print(f"results written to {record('codegen', results, markdown(results))}")


def markdown(res: dict) -> str:
    """The table of the docs: each variant's median and best ns and instructions per call, the ratios, M4 sizes."""
    v = res["variants"]
    base = v[0]
    rows = []
    for x in v:
        ratio_t = "1" if x is base else f"{x['median_ns'] / base['median_ns']:.2f}"
        ratio_i = "1" if x is base else (f"{x['instructions'] / base['instructions']:.2f}"
                                         if x["instructions"] and base["instructions"] else "n/a")
        rows.append([x["label"], f"{x['median_ns']:.1f}", f"{x['min_ns']:.1f}",
                     f"{x['instructions']:,.0f}" if x["instructions"] else "n/a", ratio_t, ratio_i])
    text = table(["`fjr_step` variant (gcc -O2, generic x86-64)", "median [ns/call]", "best [ns/call]",
                  "instructions/call (callgrind)", "time / generated", "instructions / generated"], rows)
    t = res["targets"]
    ok_t = base["median_ns"] <= t["median_ns"]
    ok_i = bool(base["instructions"]) and base["instructions"] <= t["instructions"]
    text += (f"\n\nTargets: median <= {t['median_ns']} ns ({'met' if ok_t else 'not met'}), <= "
             f"{t['instructions']:,} instructions per call ({'met' if ok_i else 'not met'}). {res['ticks']} ticks of "
             f"a 3 s step response replayed {res['reps']} times (mean {res['newton_iterations_mean']:.2f} Newton "
             f"iterations per tick); the naive variants are CasADi's own code of the law with Newton unrolled to "
             f"the cap, their torques within {res['torque_difference_between_caps_nm']:.1e} Nm of each other.")
    sizes = [[k, f"{b:,}" if b else "n/a (no arm-none-eabi-gcc)"] for k, b in res["m4_text_bytes"].items()]
    text += "\n\n" + table(["Cortex-M4F `fjr_controller.o`", "text [bytes]"], sizes)
    return text


if __name__ == "__main__":
    main()
