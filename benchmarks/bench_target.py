"""Benchmark of the generated controller on the emulated Cortex-M boards (issue 14).

For the built-in robot (2 joints) and the shipped 3-joint robot, the paper's gains, and
each of Cortex-M4F (MPS2-AN386, single-precision FPU) and Cortex-M3 (MPS2-AN385, soft
float) in single and double precision:

* instructions per ``fjr_step`` counted by QEMU (``-singlestep -d exec,nochain``, the
  instructions between two marker calls inside ``fjr_step`` and its callees): a tick at
  rest (warm-started) and a worst-case tick (the full Newton cap);
* a cycle estimate from a stated CPI range and the share of a 1 kHz tick (168 MHz M4F,
  72 MHz M3);
* the worst stack path from the linked image (libm included) and the depth measured on a
  painted stack (the ticks and a fault campaign);
* flash and static RAM of the controller with the libraries it pulls in, from the link map;

then the fault campaign (10^5 random, extreme and non-finite inputs on the M4F: no hard
fault, every return code as documented, no non-finite torque), the host link's speed per
tick (semihosting console against the byte-wise UART) and a 1 s PIL run.

Usage: ``python benchmarks/bench_target.py [--faults 100000]``.  Skips (exit 0, a message)
without qemu-system-arm or arm-none-eabi-gcc.  The numbers go to ``benchmarks/results/target.json``
and ``target.md`` (:mod:`record`; the CPI ranges and clocks from ``fjr_symbolic.target.measure``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from record import record, table

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.sim import Scenario
from fjr_symbolic.target import Board, TargetSession, Transport, build_firmware, missing_tools
from fjr_symbolic.target.measure import CLOCK_HZ, CPI, measure_cost
from fjr_symbolic.target.pil import run_pil


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faults", type=int, default=100_000, help="calls of the fault campaign (default 10^5)")
    args = parser.parse_args()
    missing = missing_tools()
    if missing:
        print(f"bench_target: skipped, needs {', '.join(missing)}")
        return
    robots = {"nankai-2dof (2 joints)": load_robot(None),
              "planar-3dof (3 joints)": load_robot(builtin_robot_path("planar_3dof"))}
    print("Instructions per fjr_step counted by QEMU 7.2 (one instruction per block, trace between markers); "
          f"cycles = instructions x CPI ({', '.join(f'{b.value} {lo}-{hi}' for b, (lo, hi) in CPI.items())}, "
          "an estimate); share of a 1 kHz tick at "
          f"{', '.join(f'{b.value} {hz / 1e6:.0f} MHz' for b, hz in CLOCK_HZ.items())}.")
    header = (f"{'robot':<24}{'board':<11}{'real':<8}{'instr rest':>11}{'instr worst':>12}{'cycles worst':>18}"
              f"{'% of 1 kHz':>14}{'stack static':>13}{'painted':>9}{'flash':>8}{'RAM':>6}")
    print(header)
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory(prefix="bench_target_") as tmp:
        work = Path(tmp)
        m4_fw = None
        for label, robot in robots.items():
            for precision in ("single", "double"):
                ctl = work / f"{robot.n}_{precision}"
                write_files(generate(robot, paper_gains(robot.n), CodegenOptions(precision=precision)), ctl)
                for board in Board:
                    fw = build_firmware(ctl, work / f"{robot.n}_{precision}_{board.value}", board)
                    if robot.n == 2 and precision == "single" and board is Board.CORTEX_M4:
                        m4_fw = fw
                    c = measure_cost(fw, campaign_calls=10_000)
                    clo, chi = c.cycles()
                    slo, shi = c.tick_share()
                    print(f"{label:<24}{board.value:<11}{'float' if c.single else 'double':<8}"
                          f"{c.instructions_rest:>11,}{c.instructions_worst:>12,}{f'{clo:,.0f}-{chi:,.0f}':>18}"
                          f"{f'{100 * slo:.1f}-{100 * shi:.1f}':>14}{c.stack_static:>13}{c.stack_painted:>9}"
                          f"{c.controller_flash():>8}{c.controller_ram():>6}")
                    rows.append({"robot": robot.name, "joints": robot.n, "board": board.value,
                                 "real": "float" if c.single else "double", "instructions_rest": c.instructions_rest,
                                 "instructions_worst": c.instructions_worst, "cycles_worst": [clo, chi],
                                 "tick_share_worst": [slo, shi], "clock_hz": CLOCK_HZ[board],
                                 "stack_static": c.stack_static, "stack_painted": c.stack_painted,
                                 "flash": c.controller_flash(), "ram": c.controller_ram()})
        print("(rest: q = theta = 0 after one warm-up tick, 1 Newton iteration; worst: a moving arm, newton_tol 1e-30, "
              "the Newton cap of 8; stack in bytes below the caller; flash/RAM in bytes: controller + libm, libc, "
              "libgcc from the link map, the firmware harness excluded)")

        print()
        t0 = time.perf_counter()
        with TargetSession(m4_fw, timeout=600) as target:
            report = target.campaign(args.faults, seed=20191007)
        dt = time.perf_counter() - t0
        campaign = {"calls": args.faults, "seconds": dt, "codes": {str(k): v for k, v in dict(report["codes"]).items()},
                    "violations": report["violations"], "stack": report["stack"]}
        print(f"Fault campaign on the Cortex-M4F, {args.faults:,} calls of fjr_step ({dt:.1f} s): "
              f"return codes {report['codes']}, contract violations {report['violations']} "
              f"(no hard fault: the firmware answered), painted stack {report['stack']} bytes")

        links = {}
        for transport in Transport:
            fw = build_firmware(m4_fw.work.parent / "2_single", work / f"link_{transport.value}", Board.CORTEX_M4,
                                transport)
            with TargetSession(fw) as target:
                target.reset(np.zeros(2), np.zeros(2))
                t0 = time.perf_counter()
                for _ in range(1000):
                    target.step(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
                per_tick = (time.perf_counter() - t0) / 1000
            links[transport.value] = per_tick
            print(f"host link {transport.value:<12}: "
                  f"{1e6 * per_tick:8.1f} us per tick (send 4n reals, fjr_step, receive tau), 2 joints")

        robot = robots["planar-3dof (3 joints)"]
        scenario = Scenario(qd=(0.6, 0.5, 0.4), ideal_sensors=True, duration=1.0)
        run_pil(robot, paper_gains(3), "pbc_lse", scenario)  # warm the simulator's cache
        t0 = time.perf_counter()
        result = run_pil(robot, paper_gains(3), "pbc_lse", scenario)
        dt = time.perf_counter() - t0
        diff = ", ".join(f"{d:.2g}" for d in result.max_q_difference)
        load = os.getloadavg()[0]
        print(f"PIL, planar-3dof, 1 s (1001 ticks) on the Cortex-M4F over semihosting: {dt:.2f} s wall "
              f"including the firmware build and the host simulation (load average {load:.2f}); "
              f"max |q_PIL - q_host| = [{diff}] rad per joint")
        pil = {"robot": robot.name, "duration_s": scenario.duration, "wall_s": dt, "load_average": load,
               "max_q_difference_rad": [float(d) for d in result.max_q_difference]}
    results = {"cpi": {b.value: list(v) for b, v in CPI.items()}, "clock_hz": {b.value: v for b, v in CLOCK_HZ.items()},
               "rows": rows, "fault_campaign": campaign, "host_link_s_per_tick": links, "pil": pil}
    print(f"results written to {record('target', results, markdown(results))}")


def markdown(res: dict) -> str:
    """The docs' table of the cost on the target, the fault campaign, the host link and the PIL run."""
    rows = []
    for r in res["rows"]:
        lo, hi = r["cycles_worst"]
        slo, shi = r["tick_share_worst"]
        rows.append([r["robot"], r["board"], r["real"], f"{r['instructions_rest']:,} / {r['instructions_worst']:,}",
                     f"{lo:,.0f}-{hi:,.0f}", f"{100 * slo:.1f}-{100 * shi:.1f} ({r['clock_hz'] / 1e6:.0f} MHz)",
                     f"{r['stack_static']:,} / {r['stack_painted']:,}", f"{r['flash']:,} / {r['ram']:,}"])
    cpi = ", ".join(f"{b} {lo}-{hi}" for b, (lo, hi) in res["cpi"].items())
    text = table(["robot", "board", "fjr_real", "instructions rest / worst", "worst cycles (estimate)",
                  "% of a 1 kHz tick", "stack static / painted [B]", "flash / RAM [B]"], rows)
    text += (f"\n\nRest: warm-started at rest, 1 Newton iteration; worst: the Newton cap. Cycles = instructions x "
             f"a stated CPI range ({cpi}; an estimate, not a measurement).")
    f = res["fault_campaign"]
    codes = ", ".join(f"{k}: {v:,}" for k, v in f["codes"].items())
    link = ", ".join(f"{k} {1e6 * v:.1f} us" for k, v in res["host_link_s_per_tick"].items())
    p = res["pil"]
    diff = ", ".join(f"{d:.2g}" for d in p["max_q_difference_rad"])
    text += "\n\n" + table(["", "measured"], [
        ["fault campaign on the Cortex-M4F", f"{f['calls']:,} calls in {f['seconds']:.1f} s; return codes {codes}; "
         f"{f['violations']} contract violations; painted stack {f['stack']} B"],
        ["host link per tick (2 joints)", link],
        [f"PIL run, {p['robot']}, {p['duration_s']:g} s on the Cortex-M4F over semihosting",
         f"{p['wall_s']:.2f} s wall with the firmware build and the host simulation; max abs(q_PIL - q_host) "
         f"= [{diff}] rad"]])
    return text


if __name__ == "__main__":
    main()
