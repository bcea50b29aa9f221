"""Measurements of a generated controller: ns and instructions per ``fjr_step``, M4 code size.

Used by ``benchmarks/bench_codegen.py``, the report and the codegen notebook.  A closed-loop
step response with the compiled controller in the loop is recorded (so Newton is
warm-started as on the arm: the typical case), then a C harness replays the recorded sensor
signals through ``fjr_step``: median ns per call over repetitions (``-O2``, generic x86-64),
and ``valgrind --tool=callgrind`` instructions per call (repeatable where a time is not).
"""

from __future__ import annotations

import ctypes
import re
import subprocess
from pathlib import Path

import numpy as np

from fjr_symbolic.codegen import render
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import Robot
from fjr_symbolic.target.host import M4_FLAGS, ControllerLib, compile_shared, find_tool, rk4_plant_step, run

HARNESS = "bench_harness.in.c"
"""The timing driver's template (``c_templates/``): ``@DECLS@``, ``@INIT@``, ``@STEP@`` are the
variant's declarations, reset call and step call (:data:`OURS`)."""

OURS = {"DECLS": "", "INIT": "fjr_reset(&S, &P, x, x + FJR_NJ)",
        "STEP": "fjr_step(&S, &P, x, x + FJR_NJ, x + 2 * FJR_NJ, x + 3 * FJR_NJ, tau)"}
"""Harness parts that time the generated ``fjr_step``."""


def closed_loop(lib: ControllerLib, model: FJRModel, x0: np.ndarray, ticks: int, dt: float = CONTROL_PERIOD,
                substeps: int = 2, params: ctypes.Structure | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled controller in the loop with the plant (1) (RK4, torque held over each period).

    Parameters
    ----------
    lib : ControllerLib
        The compiled controller.
    model : FJRModel
        The plant (numeric model).
    x0 : numpy.ndarray
        Initial state (q, theta, dq, dtheta).
    ticks : int
        Control ticks.
    dt : float
        Control period [s] (the params' ``dt`` should match it).
    substeps : int
        RK4 steps per period.
    params : ctypes struct, optional
        ``fjr_params``; default ``fjr_default_params``.

    Returns
    -------
    xs, taus, iters : numpy.ndarray
        State at each tick (ticks, 4n), the applied torque (ticks, n), Newton iterations (ticks,).
    """
    n = model.n
    p = lib.default_params() if params is None else params
    s = lib.State()
    plant = rk4_plant_step(model, dt, substeps)
    x = np.array(x0, dtype=float)
    lib.reset(s, p, x[:n], x[n:2 * n])
    xs, taus, iters = np.zeros((ticks, 4 * n)), np.zeros((ticks, n)), np.zeros(ticks, int)
    for k in range(ticks):
        xs[k] = x
        _, taus[k] = lib.step(s, p, x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:])
        iters[k] = s.newton_iter
        x = np.array(plant(x, taus[k])).ravel()
    return xs, taus, iters


def record_trajectory(out: Path, robot: Robot, ticks: int = 3000,
                      law: str = "pbc_lse") -> tuple[np.ndarray, np.ndarray]:
    """Closed loop from rest at 0 with the controller in ``out``; the sensor signals and Newton iterations."""
    so = compile_shared(out, out / "libfjr.so")
    xs, _, iters = closed_loop(ControllerLib(so, robot.n, law), build_model(robot), np.zeros(4 * robot.n), ticks)
    return xs, iters


def compile_bench(work: Path, ctl_dir: Path, name: str, parts: dict[str, str], extra_sources: list[Path]) -> Path:
    text = render(HARNESS, parts)
    (work / f"harness_{name}.c").write_text(text)
    exe = work / f"bench_{name}"
    run(["gcc", "-std=c99", "-O2", "-I", str(ctl_dir), "-I", str(work), str(work / f"harness_{name}.c"),
         str(ctl_dir / "fjr_controller.c"), *map(str, extra_sources), "-o", str(exe), "-lm"])
    return exe


def callgrind_per_call(exe: Path, traj: Path, function: str, calls: int) -> float | None:
    if find_tool("valgrind") is None:
        return None
    out = exe.with_suffix(".callgrind")
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), str(traj), "1"],
                   capture_output=True, check=True)
    text = run(["callgrind_annotate", "--inclusive=yes", str(out)]).stdout
    for line in text.splitlines():
        if re.search(rf"[:\s]{function}\s", line + " "):
            return int(line.split()[0].replace(",", "")) / calls
    return None


def m4_size(src_dir: Path, work: Path, flags: tuple[str, ...] = ("-O2",)) -> int | None:
    gcc, size = find_tool("arm-none-eabi-gcc"), find_tool("arm-none-eabi-size")
    if gcc is None or size is None:
        return None
    obj = work / f"m4_{src_dir.name}{''.join(flags)}.o"
    run([gcc, "-std=c99", *flags, *M4_FLAGS, "-c", str(src_dir / "fjr_controller.c"), "-o", str(obj)])
    return int(run([size, str(obj)]).stdout.splitlines()[1].split()[0])


def time_step(exe: Path, traj: Path, reps: int) -> tuple[float, float]:
    """Median and minimum ns per call of a compiled harness over ``reps`` passes of ``traj``."""
    times = np.array([float(v) for v in run([str(exe), str(traj), str(reps)]).stdout.split()])
    return float(np.median(times)), float(np.min(times))


def measure_controller(src_dir: Path, robot: Robot, work: Path, reps: int = 21,
                       law: str = "pbc_lse", ticks: int = 3000) -> dict[str, float | None]:
    """ns/call (median, min) and callgrind instructions/call of ``fjr_step`` on a recorded step response."""
    xs, iters = record_trajectory(src_dir, robot, ticks, law)
    traj = work / "traj.bin"
    xs.astype(np.float64).tofile(traj)
    exe = compile_bench(work, src_dir, "ours", OURS, [])
    median, best = time_step(exe, traj, reps)
    return {"median_ns": median, "min_ns": best, "instructions": callgrind_per_call(exe, traj, "fjr_step", ticks),
            "mean_newton_iterations": float(iters.mean())}
