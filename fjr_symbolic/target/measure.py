"""Cost of the generated controller on the target: instructions, cycles, stack, flash and RAM.

Methods (all on the firmware of :func:`fjr_symbolic.target.firmware.build_firmware`):

* **Instructions per ``fjr_step``** - the emulator's own count.  Debian's QEMU has no TCG
  plugins, so QEMU runs with ``-singlestep -d exec,nochain`` (one translation block per
  guest instruction, every block execution logged) and ``-dfilter`` leaving out only the
  UART busy-wait; the firmware's measurement command (``'M'`` in ``pil_main.c``) calls
  ``fjr_step`` between two calls of ``fjr_pil_mark``.  The count is the number of logged
  instructions between the two marker entries whose address lies outside the caller and
  the marker: exactly the instructions executed inside ``fjr_step`` and its callees
  (condition-failed instructions of IT blocks included, as a trace of the core counts them).
  Two ticks: *at rest* (q = theta = 0, warm-started, one Newton iteration) and *worst case*
  (a moving arm, ``newton_tol`` 1e-30, ``newton_max_iter = FJR_NEWTON_CAP``).
* **Cycles** - an estimate, not a measurement: instructions x a CPI range (:data:`CPI`),
  and the share of a 1 kHz tick at the board's reference clock (:data:`CLOCK_HZ`).
* **Stack** - the worst path from ``fjr_step`` through the linked image's call graph
  (frames and calls read from the disassembly: ``push``/``stmdb``/``vpush``/``sub sp``,
  ``bl``/``b.w`` targets; libm and libgcc included), cross-checked by the depth measured on a
  painted stack over the two ticks and over a fault campaign (libm's argument reduction
  for large angles is reached there); ``-fstack-usage`` frames of the controller's own
  functions (``.su``) are compared with the disassembly's.
* **Flash and RAM** - from the linker map, split into the controller, the libraries it
  pulls in (libm, libc, libgcc) and the firmware harness.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from fjr_symbolic.target.firmware import Board, Firmware
from fjr_symbolic.target.session import TargetSession

CPI: dict[Board, tuple[float, float]] = {Board.CORTEX_M4: (1.1, 1.6), Board.CORTEX_M3: (1.2, 1.8)}
"""Assumed cycles per instruction (low, high) [-].  Cortex-M3/M4 execute most integer and
single-precision FPU instructions in one cycle; loads, branches (pipeline refill), VDIV/VSQRT
(14 cycles) and flash wait states (5 at 168 MHz on an STM32F4, mostly hidden by its ART
accelerator) raise it.  A range to plan with, not a measured figure."""

CLOCK_HZ: dict[Board, float] = {Board.CORTEX_M4: 168e6, Board.CORTEX_M3: 72e6}
"""Reference core clock [Hz]: an STM32F4-class Cortex-M4F at 168 MHz, an STM32F1-class Cortex-M3 at 72 MHz."""

TICK_S = 1e-3
"""The control period the share is computed for [s] (the paper's 1 kHz)."""


def _symbols(firmware: Firmware) -> dict[str, tuple[int, int]]:
    """Function symbols of the ELF: name -> (address, size) (Thumb bit cleared)."""
    out = subprocess.run(["arm-none-eabi-nm", "-S", "--defined-only", str(firmware.elf)], capture_output=True,
                         text=True, check=True).stdout
    syms = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTwW":
            syms[parts[3]] = (int(parts[0], 16) & ~1, int(parts[1], 16))
    return syms


def _find(syms: dict[str, tuple[int, int]], prefix: str) -> tuple[int, int]:
    for name, value in syms.items():
        if name == prefix or name.startswith(prefix + "."):
            return value
    raise KeyError(f"symbol {prefix} not in the firmware")


# ------------------------------------------------------------------------------ instructions
_TRACE_PC = re.compile(rb"\[[0-9a-f]+/([0-9a-f]{8})/")


def count_instructions(firmware: Firmware, trace: Path) -> dict[str, int]:
    """Run the measurement ticks under the instruction trace; instructions and painted stack.

    Returns
    -------
    dict
        ``instructions_rest``, ``instructions_worst``, ``newton_rest``, ``newton_worst``,
        ``stack_rest``, ``stack_worst`` (painted, bytes), ``sizeof_params``, ``sizeof_state``, and
        ``instructions_default_params`` (the branch-free ``fjr_default_params``, whose count
        the tests compare with its disassembly).
    """
    syms = _symbols(firmware)
    busy = _find(syms, "get_byte")
    end = max(a + s for a, s in syms.values())
    trace_filter = f"0x0..0x{busy[0] - 1:x},0x{busy[0] + busy[1]:x}..0x{end:x}"
    with TargetSession(firmware, trace=trace, trace_filter=trace_filter) as target:
        ticks = target.measure_ticks()
    mark, caller = _find(syms, "fjr_pil_mark"), _find(syms, "step_depth")
    outside = [mark, caller]
    pcs = []
    with open(trace, "rb") as fh:
        for line in fh:
            m = _TRACE_PC.search(line)
            if m:
                pcs.append(int(m.group(1), 16))
    marks = [i for i, pc in enumerate(pcs) if pc == mark[0]]
    if len(marks) != 8:
        raise RuntimeError(f"expected 8 marker entries in the trace, found {len(marks)}")
    defaults = _find(syms, "fjr_default_params")

    def inside(a: int, b: int) -> int:
        return sum(1 for pc in pcs[a + 1:b] if not any(lo <= pc < lo + size for lo, size in outside))

    return {"instructions_rest": inside(marks[2], marks[3]), "instructions_worst": inside(marks[4], marks[5]),
            "instructions_default_params": sum(1 for pc in pcs[marks[6] + 1:marks[7]]
                                               if defaults[0] <= pc < defaults[0] + defaults[1]),
            "newton_rest": ticks["newton_rest"], "newton_worst": ticks["newton_worst"],
            "stack_rest": ticks["stack_rest"], "stack_worst": ticks["stack_worst"],
            "sizeof_params": ticks["sizeof_params"], "sizeof_state": ticks["sizeof_state"]}


# ------------------------------------------------------------------------------ stack
_FUNC = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s*([0-9a-f]+):\s+(?:[0-9a-f]{4}\s?){1,2}\s+(\S+)\s*(.*)$")


def _reglist(text: str) -> int:
    count = 0
    for part in text.strip("{} ").split(","):
        part = part.strip()
        if "-" in part:
            lo, hi = part.split("-")
            count += int(hi.lstrip("rsd")) - int(lo.lstrip("rsd")) + 1
        elif part:
            count += 1
    return count


def call_graph(firmware: Firmware) -> tuple[dict[str, int], dict[str, set[str]], set[str]]:
    """Frames [bytes], direct callees and functions with indirect calls, from the disassembly."""
    text = subprocess.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(firmware.elf)],
                          capture_output=True, text=True, check=True).stdout
    frames: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    indirect: set[str] = set()
    current = None
    for line in text.splitlines():
        m = _FUNC.match(line)
        if m:
            current = m.group(2)
            frames[current], calls[current] = 0, set()
            continue
        if current is None or ":" not in line:
            continue
        parts = line.split("\t")
        if len(parts) < 2:
            continue
        op = parts[1].strip().split(".")[0] if len(parts) > 1 else ""
        args = parts[2].strip() if len(parts) > 2 else ""
        if op in ("push", "stmdb") and (op == "push" or args.startswith("sp!")):
            frames[current] += 4 * _reglist(args.split(",", 1)[1] if op == "stmdb" else args)
        elif op == "vpush" or (op == "vstmdb" and args.startswith("sp!")):
            regs = _reglist(args.split(",", 1)[1] if op == "vstmdb" else args)
            frames[current] += (8 if "d" in args else 4) * regs
        elif op in ("str", "strd") and (pre := re.search(r"\[sp, #-(\d+)\]!", args)):
            frames[current] += int(pre.group(1))
        elif op in ("sub", "subw") and re.match(r"sp,\s*(sp,\s*)?#\d+", args):
            frames[current] += int(args.split("#")[1].split()[0])
        elif op.startswith("b") and op not in ("bic", "bics", "bfi", "bfc", "bkpt") and "<" in args:
            target = args.split("<", 1)[1].split(">")[0]
            if "+" not in target and target != current:
                calls[current].add(target)
        elif op in ("blx",) and "<" not in args:
            indirect.add(current)
    return frames, calls, indirect


def worst_stack(firmware: Firmware, root: str = "fjr_step") -> tuple[int, list[str]]:
    """Deepest path from ``root``: total of the frames [bytes] and the path (recursion raises)."""
    frames, calls, indirect = call_graph(firmware)
    memo: dict[str, tuple[int, list[str]]] = {}

    def depth(fn: str, active: tuple[str, ...]) -> tuple[int, list[str]]:
        if fn in active:
            raise RuntimeError(f"recursion through {fn}: no static stack bound")
        if fn in indirect:
            raise RuntimeError(f"{fn} calls through a pointer: no static stack bound")
        if fn not in memo:
            best: tuple[int, list[str]] = (0, [])
            for callee in calls.get(fn, ()):
                best = max(best, depth(callee, active + (fn,)), key=lambda x: x[0])
            memo[fn] = (frames.get(fn, 0) + best[0], [fn] + best[1])
        return memo[fn]

    return depth(root, ())


def su_frames(firmware: Firmware) -> dict[str, int]:
    """``-fstack-usage`` frames of the controller's functions (``fjr_controller.su``) [bytes]."""
    out = {}
    for line in (firmware.work / "fjr_controller.su").read_text().splitlines():
        loc, size, _ = line.split("\t")
        out[loc.rsplit(":", 1)[-1]] = int(size)
    return out


# ------------------------------------------------------------------------------ sizes
_SECTION = re.compile(r"^ (\.\S+|COMMON)\s*(?:(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S.*))?$")
_CONT = re.compile(r"^\s+(0x[0-9a-f]+)\s+(0x[0-9a-f]+)\s+(\S.*)$")


def _owner(path: str) -> str:
    name = Path(path.split("(")[0]).name
    if name == "fjr_controller.o":
        return "controller"
    if name in ("pil_main.o", "startup.o"):
        return "firmware"
    for lib in ("libm", "libc_nano", "libc", "libgcc", "libnosys"):
        if name.startswith(lib):
            return "libc" if lib == "libc_nano" else lib
    return "other"


def link_sizes(firmware: Firmware) -> dict[str, dict[str, int]]:
    """Flash and RAM [bytes] per owner (controller, libm, libc, libgcc, firmware) from the map."""
    sizes: dict[str, dict[str, int]] = {}
    in_map = False
    pending = None
    for line in firmware.map_file.read_text().splitlines():
        if line.startswith("Linker script and memory map"):
            in_map = True
            continue
        if not in_map:
            continue
        m = _SECTION.match(line)
        entry = None
        if m and m.group(2):
            entry = (m.group(1), int(m.group(2), 16), int(m.group(3), 16), m.group(4))
            pending = None
        elif m:
            pending = m.group(1)
        elif pending:
            c = _CONT.match(line)
            if c:
                entry = (pending, int(c.group(1), 16), int(c.group(2), 16), c.group(3))
            pending = None
        if entry is None or entry[2] == 0 or entry[1] == 0 and not entry[0].startswith(".isr"):
            continue
        name, _, size, path = entry
        owner = sizes.setdefault(_owner(path), {"flash": 0, "ram": 0})
        if name.startswith((".text", ".rodata", ".isr_vector", ".ARM.exidx", ".ARM.extab")):
            owner["flash"] += size
        elif name.startswith(".data"):
            owner["flash"] += size
            owner["ram"] += size
        elif name.startswith((".bss", "COMMON")):
            owner["ram"] += size
    return sizes


# ------------------------------------------------------------------------------ all of it
@dataclass(frozen=True)
class TargetCost:
    """The measured cost of one generated controller on one emulated board."""

    board: Board
    """The board."""
    single: bool
    """``fjr_real`` is ``float``."""
    n: int
    """Joints [-]."""
    instructions_rest: int
    """Instructions of one ``fjr_step`` at rest, warm-started [-]."""
    instructions_worst: int
    """Instructions of one ``fjr_step`` running the full Newton cap [-]."""
    newton_rest: int
    """Newton iterations of the rest tick [-]."""
    newton_worst: int
    """Newton iterations of the worst-case tick (= FJR_NEWTON_CAP) [-]."""
    stack_static: int
    """Deepest call path from ``fjr_step`` in the linked image, libm included [bytes]."""
    stack_path: tuple[str, ...]
    """That path."""
    stack_painted: int
    """Deepest stack measured on a painted stack (the two ticks and the fault campaign) [bytes]."""
    sizes: dict[str, dict[str, int]] = field(default_factory=dict)
    """Flash and RAM per owner [bytes] (``link_sizes``)."""

    def cycles(self, worst: bool = True) -> tuple[float, float]:
        """Cycle estimate (low, high) of one tick from the CPI range [cycles]."""
        instr = self.instructions_worst if worst else self.instructions_rest
        lo, hi = CPI[self.board]
        return instr * lo, instr * hi

    def tick_share(self, worst: bool = True) -> tuple[float, float]:
        """Share of a 1 kHz period at :data:`CLOCK_HZ` (low, high) [-]."""
        lo, hi = self.cycles(worst)
        per_tick = CLOCK_HZ[self.board] * TICK_S
        return lo / per_tick, hi / per_tick

    def controller_flash(self) -> int:
        """Flash of the controller and the libraries it pulls in [bytes]."""
        return sum(v["flash"] for k, v in self.sizes.items() if k in ("controller", "libm", "libc", "libgcc"))

    def controller_ram(self) -> int:
        """Static RAM of the controller and its libraries (no heap; the state is the caller's) [bytes]."""
        return sum(v["ram"] for k, v in self.sizes.items() if k in ("controller", "libm", "libc", "libgcc"))


def measure_cost(firmware: Firmware, campaign_calls: int = 10000, seed: int = 1) -> TargetCost:
    """Instructions, stack (static and painted) and sizes of ``firmware``'s controller."""
    counts = count_instructions(firmware, firmware.work / "trace.log")
    static, path = worst_stack(firmware)
    with TargetSession(firmware) as target:
        faults = target.campaign(campaign_calls, seed)
    painted = max(counts["stack_rest"], counts["stack_worst"], int(faults["stack"]))
    (firmware.work / "trace.log").unlink(missing_ok=True)
    return TargetCost(firmware.spec.board, firmware.single, firmware.n, counts["instructions_rest"],
                      counts["instructions_worst"], counts["newton_rest"], counts["newton_worst"], static,
                      tuple(path), painted, link_sizes(firmware))


def format_cost(cost: TargetCost) -> str:
    """A few lines for ``fjr codegen --measure`` and the benchmark."""
    ctype = "float" if cost.single else "double"
    lo, hi = cost.tick_share(True)
    clo, chi = cost.cycles(True)
    mhz = CLOCK_HZ[cost.board] / 1e6
    lines = [
        (f"{cost.board.value} ({'FPU' if cost.board is Board.CORTEX_M4 else 'soft float'}), fjr_real = {ctype}, "
         f"{cost.n} joints:"),
        (f"  instructions per fjr_step: {cost.instructions_rest} at rest ({cost.newton_rest} Newton iteration(s)), "
         f"{cost.instructions_worst} worst case ({cost.newton_worst} iterations, the cap)" if cost.newton_worst else
         f"  instructions per fjr_step: {cost.instructions_rest} at rest, {cost.instructions_worst} worst case "
         "(no Newton iteration: a straight-line kernel)"),
        (f"  worst case: {clo:,.0f}-{chi:,.0f} cycles (CPI {CPI[cost.board][0]}-{CPI[cost.board][1]}, estimate), "
         f"{100 * lo:.2f}-{100 * hi:.2f} % of a 1 kHz tick at {mhz:.0f} MHz"),
        (f"  stack: {cost.stack_static} bytes worst path ({' > '.join(cost.stack_path)}), "
         f"{cost.stack_painted} bytes measured (painted)"),
        (f"  flash {cost.controller_flash()} bytes, static RAM {cost.controller_ram()} bytes (controller + "
         "libm/libc/libgcc; " + ", ".join(f"{k} {v['flash']}" for k, v in sorted(cost.sizes.items()) if v["flash"])
         + ")"),
    ]
    return "\n".join(lines)


def costs_markdown(rows: list[dict]) -> str:
    """The Markdown table of per-law costs on the emulated Cortex-M4F (``benchmarks/bench_laws.py``'s
    ``results.laws``): instructions per ``fjr_step`` at rest and worst case, their ratio to PBC-LSE's,
    the cycle estimate's share of a 1 kHz tick, stack, flash, and the PIL run's accuracy."""
    ref = next((r for r in rows if r["law"] == "pbc_lse"), rows[0])
    lo, hi = CPI[Board.CORTEX_M4]
    out = ["| law | Newton (11) | instructions per tick, at rest / worst | worst / PBC-LSE's | "
           f"share of 1 kHz at {CLOCK_HZ[Board.CORTEX_M4] / 1e6:.0f} MHz (CPI {lo}-{hi}) | stack [B] | flash [B] | "
           "PIL max abs(q - q_host) [rad] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        share = (100 * lo * r["instructions_worst"] * 1e3 / CLOCK_HZ[Board.CORTEX_M4],
                 100 * hi * r["instructions_worst"] * 1e3 / CLOCK_HZ[Board.CORTEX_M4])
        out.append(f"| {r['law']} | {'yes' if r['newton'] else 'no'} | {r['instructions_rest']:,} / "
                   f"{r['instructions_worst']:,} | {r['instructions_worst'] / ref['instructions_worst']:.2f} | "
                   f"{share[0]:.2f}-{share[1]:.2f} % | {r['stack_static']} | {r['flash']:,} | "
                   f"{r['pil_max_q_difference']:.2g} |")
    return "\n".join(out) + "\n"
