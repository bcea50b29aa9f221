"""Benchmark: every law's generated controller on the emulated Cortex-M4F (issue 24), side by side.

For the built-in robot and each law -- the paper's four, the practitioners' five, and the
user law of ``docs/examples/my_tomei.py`` -- at the shipped tuned gains
(``tuning/all_laws_2dof_tuned_gains.toml``, the example's own for the user law), in single
precision on the MPS2-AN386 (Cortex-M4F):

* instructions per ``fjr_step`` counted by QEMU (the method of :mod:`fjr_symbolic.target.measure`):
  at rest and worst case (for a law with Newton (11): ``newton_tol`` 1e-30, the cap), and the
  ratio of the worst case to PBC-LSE's, measured in this one run;
* the cycle estimate's share of a 1 kHz tick, the worst stack path, flash;
* beside them, the accuracy of that same build: max |q_PIL - q_host| of a 1 s PIL run (the
  float controller on the board against the double simulation on the host).

Writes ``benchmarks/results/laws_target.json`` and ``laws_target.md``, the table of
``docs/comparison/practitioners.md`` rendered from the JSON's rows by
:func:`fjr_symbolic.target.costs_markdown` (``tests/test_bench_laws.py`` keeps the table's figures
equal to the JSON's).

Usage: ``python benchmarks/bench_laws.py``.  Skips (exit 0, a message) without qemu-system-arm or
arm-none-eabi-gcc.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from record import record

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.gains import load_gains
from fjr_symbolic.laws import LAWS, law_registry
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import Scenario
from fjr_symbolic.target import Board, build_firmware, costs_markdown, measure_cost, missing_tools, run_pil

REPO = Path(__file__).resolve().parent.parent
TUNED = REPO / "tuning" / "all_laws_2dof_tuned_gains.toml"
EXAMPLE = REPO / "docs" / "examples"
QD = (0.6, 0.5)


def main() -> None:
    missing = missing_tools()
    if missing:
        print(f"bench_laws: skipped, needs {', '.join(missing)}")
        return
    robot = load_robot(None)
    registry = law_registry([EXAMPLE / "my_tomei.py"], build_model(robot))
    gains = load_gains(TUNED).with_gains(*load_gains(EXAMPLE / "my_tomei_gains.toml",
                                                     user=registry.gain_classes()).user)
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_laws_") as tmp:
        for name in [*LAWS, "my_tomei"]:
            spec = registry.get(name)
            work = Path(tmp) / name
            write_files(generate(robot, gains, CodegenOptions(law=spec, qd=QD, precision="single")), work / "c")
            cost = measure_cost(build_firmware(work / "c", work / "fw", Board.CORTEX_M4, law=spec),
                                campaign_calls=2000)
            pil = run_pil(robot, gains, spec, Scenario(qd=QD, duration=1.0), Board.CORTEX_M4, "single")
            rows.append({"law": name, "newton": spec.uses_qbar, "instructions_rest": cost.instructions_rest,
                         "instructions_worst": cost.instructions_worst, "newton_worst": cost.newton_worst,
                         "stack_static": cost.stack_static, "stack_painted": cost.stack_painted,
                         "flash": cost.controller_flash(), "ram": cost.controller_ram(),
                         "pil_max_q_difference": float(max(pil.max_q_difference)), "pil_matches": pil.matches()})
            print(f"{name:<10} instructions rest {cost.instructions_rest:>6,} worst {cost.instructions_worst:>6,}  "
                  f"stack {cost.stack_static:>5} B  flash {cost.controller_flash():>6,} B  "
                  f"PIL max |q - q_host| {rows[-1]['pil_max_q_difference']:.2g} rad", flush=True)
    markdown = costs_markdown(rows)
    print()
    print(markdown)
    path = record("laws_target", {"robot": robot.name, "board": Board.CORTEX_M4.value, "precision": "single",
                                  "gains": str(TUNED.relative_to(REPO)), "qd": list(QD), "laws": rows,
                                  "seconds": round(time.perf_counter() - t0, 1)},
                  markdown=markdown, script=Path(__file__).name)
    print(f"written to {path}")


if __name__ == "__main__":
    main()
