"""The generated controller on an emulated Cortex-M board: firmware build and a session with it.

Data flow::

    generated directory (fjr_controller.c/.h) --+
    c_templates/pil (startup.c, link.ld,        +--> build_firmware: arm-none-eabi-gcc, the strict
      pil_main.c: the UART protocol)            |    warnings, --gc-sections, a link map  -> Firmware
                                                v
    Firmware --> TargetSession: qemu-system-arm -M mps2-an386 (Cortex-M4F) or mps2-an385 (Cortex-M3),
                 binary frames (see pil_main.c) over the semihosting console or UART0, both
                 on QEMU's stdin/stdout pipes; semihosting for the exit status;
                 reset / step / set_params / fault campaign / the measurement ticks

No vendor SDK: the start-up code, the linker script and the firmware main are generated
here.  The plant is not in this module (branches do not import each other): the closed
loop with the simulator's plant is :mod:`fjr_symbolic.pil`, on top of ``sim`` and
``codegen``.
"""

from __future__ import annotations

import ctypes
import os
import select
import shutil
import struct
import subprocess
import tempfile
import time
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from fjr_symbolic.codegen.harness import STRICT_FLAGS, param_fields
from fjr_symbolic.codegen.target_files import PIL_SOURCES, linker_script, render
from fjr_symbolic.errors import FJRInputError

QEMU = "qemu-system-arm"
"""The emulator (Debian package ``qemu-system-arm``)."""

CROSS_GCC = "arm-none-eabi-gcc"
"""The cross compiler (Debian packages ``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi``)."""

RETURN_CODES = ("FJR_OK", "FJR_E_PARAM", "FJR_E_INPUT", "FJR_E_STATE", "FJR_E_NEWTON", "FJR_E_NUMERIC")
"""The return codes of ``fjr_controller.h``, by value."""


class Board(str, Enum):
    """The emulated boards a generated controller runs on (``fjr simulate --pil``)."""

    CORTEX_M4 = "cortex-m4"
    """MPS2-AN386: Cortex-M4F, single-precision FPU (fpv4-sp-d16, hard-float ABI)."""
    CORTEX_M3 = "cortex-m3"
    """MPS2-AN385: Cortex-M3, no FPU (soft float, as on a Cortex-M0+ or M3 part)."""


class Transport(str, Enum):
    """How the host and the firmware exchange frames."""

    UART = "uart"
    """UART0 of the board (CMSDK APB UART) on a pipe: what a board without a debugger has;
    one emulated byte at a time through QEMU's main loop (about 2.5-3 ms per tick of a
    3-joint loop on this machine)."""
    SEMIHOSTING = "semihosting"
    """The semihosting console (SYS_READ/SYS_WRITE on ``:tt``, QEMU's stdin/stdout, as through
    a debug probe): one call per frame (about 30 us per tick); the default."""


@dataclass(frozen=True)
class TargetSpec:
    """How to build for and emulate one board."""

    board: Board
    """The board."""
    machine: str
    """QEMU machine name."""
    cpu_flags: tuple[str, ...]
    """Code generation flags of arm-none-eabi-gcc."""
    hard_float: bool
    """Single-precision floating point in hardware."""
    flash_kib: int = 1024
    """Flash of the linked part [KiB] (the link fails beyond it)."""
    ram_kib: int = 128
    """RAM of the linked part [KiB]."""
    stack_bytes: int = 8192
    """Stack reserved at the top of RAM [bytes]."""

    def __post_init__(self) -> None:
        for name in ("flash_kib", "ram_kib", "stack_bytes"):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise FJRInputError("<api>", name, f"must be a positive integer, got {value!r}")


TARGETS: dict[Board, TargetSpec] = {
    Board.CORTEX_M4: TargetSpec(Board.CORTEX_M4, "mps2-an386",
                                ("-mthumb", "-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"), True),
    Board.CORTEX_M3: TargetSpec(Board.CORTEX_M3, "mps2-an385", ("-mthumb", "-mcpu=cortex-m3", "-mfloat-abi=soft"),
                                False),
}
"""The supported boards."""

OPT_FLAGS = ("-O2", "-ffunction-sections", "-fdata-sections")
"""Optimisation of the firmware build (as a firmware project would build the library)."""


def missing_tools() -> list[str]:
    """The PIL tools not on PATH (empty when ``fjr simulate --pil`` can run)."""
    return [t for t in (QEMU, CROSS_GCC) if shutil.which(t) is None]


def require_tools(field: str = "--pil") -> None:
    """Raise :class:`FJRInputError` naming the missing tools and their Debian packages."""
    missing = missing_tools()
    if missing:
        raise FJRInputError("<command line>", field, f"needs {' and '.join(missing)} on PATH "
                            "(Debian: apt-get install qemu-system-arm gcc-arm-none-eabi libnewlib-arm-none-eabi)")


@dataclass(frozen=True)
class Firmware:
    """A linked PIL firmware image."""

    spec: TargetSpec
    """The board it is built for."""
    elf: Path
    """The ELF image (loaded by ``qemu -kernel``)."""
    map_file: Path
    """The linker's map."""
    work: Path
    """Build directory (sources, objects, call-graph files)."""
    n: int
    """Joints of the controller [-]."""
    single: bool
    """``fjr_real`` is ``float``."""
    law: str
    """``"pbc_lse"`` or ``"pbc"``."""
    transport: Transport = Transport.SEMIHOSTING
    """How the firmware talks to the host."""


def _controller_facts(ctl_dir: Path) -> tuple[int, bool, str]:
    header = (ctl_dir / "fjr_controller.h").read_text()
    n = int(header.split("#define FJR_NJ ", 1)[1].split()[0])
    single = "typedef float fjr_real;" in header
    law = "pbc_lse" if "FJR_LAW_PBC_LSE" in header else "pbc"
    return n, single, law


def _run(cmd: list[str], cwd: Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"command failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}")


def build_firmware(ctl_dir: str | Path, work: str | Path, board: Board | str = Board.CORTEX_M4,
                   transport: Transport | str = Transport.SEMIHOSTING) -> Firmware:
    """Compile and link the controller in ``ctl_dir`` with the generated PIL firmware.

    The controller and the firmware are compiled with the strict warning set as errors
    (:data:`~fjr_symbolic.codegen.harness.STRICT_FLAGS`), ``-O2``, one section per function
    and datum (so ``--gc-sections`` keeps only what is called), newlib-nano and its libm;
    ``-fstack-usage`` and ``-fcallgraph-info=su`` write the per-function frames and the call
    graph beside the objects.

    Raises
    ------
    FJRInputError
        If the cross compiler is missing.
    RuntimeError
        If the build fails (the compiler's output is in the message).
    """
    if shutil.which(CROSS_GCC) is None:
        raise FJRInputError("<command line>", "--pil", f"needs {CROSS_GCC} (Debian: gcc-arm-none-eabi)")
    spec = TARGETS[Board(board)]
    ctl, out = Path(ctl_dir).resolve(), Path(work).resolve()
    out.mkdir(parents=True, exist_ok=True)
    for name in PIL_SOURCES:
        (out / name).write_text(render("pil", name))
    (out / "link.ld").write_text(linker_script(spec.flash_kib, spec.ram_kib, spec.stack_bytes))
    shutil.copy(ctl / "fjr_controller.h", out / "fjr_controller.h")
    shutil.copy(ctl / "fjr_controller.c", out / "fjr_controller.c")
    transport = Transport(transport)
    flags = [*STRICT_FLAGS, *spec.cpu_flags, *OPT_FLAGS]
    harness = ["-DFJR_PIL_SEMIHOSTING"] if transport is Transport.SEMIHOSTING else []
    objects = []
    for src in ("fjr_controller.c", *PIL_SOURCES):
        obj = src.replace(".c", ".o")
        extra = harness if src != "fjr_controller.c" else []
        _run([CROSS_GCC, *flags, *extra, "-fstack-usage", "-fcallgraph-info=su", "-I", ".", "-c", src, "-o", obj],
             out)
        objects.append(obj)
    _run([CROSS_GCC, *spec.cpu_flags, "-nostartfiles", "--specs=nano.specs", "--specs=nosys.specs", "-T", "link.ld",
          "-Wl,--gc-sections", "-Wl,-Map=firmware.map", *objects, "-lm", "-o", "firmware.elf"], out)
    n, single, law = _controller_facts(ctl)
    return Firmware(spec, out / "firmware.elf", out / "firmware.map", out, n, single, law, transport)


class TargetError(RuntimeError):
    """The target broke the protocol, faulted, or the emulator ended or hung."""


class TargetSession:
    """A running emulator with the firmware: the controller's API over the firmware's transport.

    Use as a context manager; :meth:`close` ends the emulator (command ``'Q'``) and returns
    its exit status.  ``trace`` writes QEMU's one-instruction-per-block execution trace of
    every address but the UART busy-wait to that file (for :mod:`fjr_symbolic.codegen.target_measure`).
    """

    def __init__(self, firmware: Firmware, timeout: float = 60.0, trace: Path | None = None,
                 trace_filter: str | None = None) -> None:
        if shutil.which(QEMU) is None:
            raise FJRInputError("<command line>", "--pil", f"needs {QEMU} (Debian: qemu-system-arm)")
        self.firmware = firmware
        self.timeout = timeout
        self.real = ctypes.c_float if firmware.single else ctypes.c_double
        self.np_real = np.dtype("<f4") if firmware.single else np.dtype("<f8")
        n = firmware.n
        real = self.real

        class Params(ctypes.Structure):
            _fields_ = [(k, ctypes.c_int if m == 0 else (real if m == 1 and k in ("KH", "dt", "newton_tol")
                                                          else real * m))
                        for k, m in param_fields(firmware.law, n)]

        self.Params = Params
        cmd = [QEMU, "-M", firmware.spec.machine, "-display", "none", "-monitor", "none"]
        if firmware.transport is Transport.UART:
            cmd += ["-chardev", "stdio,id=host,signal=off", "-serial", "chardev:host",
                    "-semihosting-config", "enable=on,target=native"]
        else:  # the console ":tt" is QEMU's own stdin/stdout
            cmd += ["-serial", "null", "-semihosting-config", "enable=on,target=native"]
        cmd += ["-kernel", str(firmware.elf)]
        if trace is not None:
            cmd += ["-singlestep", "-d", "exec,nochain", "-D", str(trace)]
            if trace_filter:
                cmd += ["-dfilter", trace_filter]
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115 - closed by close()
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                                     bufsize=0)
        assert self.proc.stdin is not None and self.proc.stdout is not None  # both are PIPEs
        self._stdin, self._stdout = self.proc.stdin, self.proc.stdout
        self._fd = self._stdout.fileno()
        self._buf = b""
        nj, size_real, size_params, size_state, cap = self._ask(b"Z", b"z", "<5I")
        if (nj, size_real, size_params) != (n, self.np_real.itemsize, ctypes.sizeof(Params)):
            self.close()
            raise TargetError(f"target layout differs from the host's: FJR_NJ {nj}, sizeof(fjr_real) {size_real}, "
                              f"sizeof(fjr_params) {size_params} (host: {n}, {self.np_real.itemsize}, "
                              f"{ctypes.sizeof(Params)})")
        self.newton_cap = cap
        self.state_size = size_state

    # ------------------------------------------------------------------ transport
    def _stderr_text(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace").strip()

    def _read(self, count: int) -> bytes:
        deadline = time.monotonic() + self.timeout
        while len(self._buf) < count:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TargetError(f"no answer from the target within {self.timeout} s")
            ready, _, _ = select.select([self._fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(self._fd, 65536)
            if not chunk:
                status = self.proc.wait()
                raise TargetError(f"the emulator ended (status {status}) mid-frame: {self._stderr_text()}")
            self._buf += chunk
        data, self._buf = self._buf[:count], self._buf[count:]
        return data

    def _ask(self, request: bytes, tag: bytes, fmt: str) -> tuple:
        self._stdin.write(request)
        got = self._read(1)
        if got == b"X":
            kind, cfsr, hfsr = struct.unpack("<3I", self._read(12))
            raise TargetError(f"hard fault on the target (kind {kind}, CFSR 0x{cfsr:08x}, HFSR 0x{hfsr:08x})")
        if got != tag:
            raise TargetError(f"protocol error: expected {tag!r}, got {got!r}")
        return struct.unpack(fmt, self._read(struct.calcsize(fmt))) if fmt else ()

    def _reals(self, *arrays: np.ndarray) -> bytes:
        return b"".join(np.asarray(a, dtype=self.np_real).reshape(self.firmware.n).tobytes() for a in arrays)

    # ------------------------------------------------------------------ the controller's API
    def default_params(self) -> ctypes.Structure:
        """Restore ``fjr_default_params`` on the target; returns a host copy of the struct."""
        self._ask(b"D", b"d", "")
        return self.Params()

    def set_params(self, params: ctypes.Structure) -> None:
        """Send a ``fjr_params`` struct (the host layout equals the target's, checked at start)."""
        self._ask(b"P" + bytes(params), b"p", "")

    def reset(self, q: np.ndarray, theta: np.ndarray) -> int:
        """``fjr_reset`` on the target; returns its code."""
        return self._ask(b"R" + self._reals(q, theta), b"r", "<i")[0]

    def step(self, q: np.ndarray, theta: np.ndarray, dq: np.ndarray, dtheta: np.ndarray
             ) -> tuple[int, int, np.ndarray]:
        """``fjr_step`` on the target; returns (code, Newton iterations, tau [Nm])."""
        n = self.firmware.n
        fmt = f"<ii{n}{'f' if self.firmware.single else 'd'}"
        rc, it, *tau = self._ask(b"S" + self._reals(q, theta, dq, dtheta), b"s", fmt)
        return rc, it, np.array(tau, dtype=float)

    def campaign(self, count: int, seed: int) -> dict[str, Any]:
        """The fault campaign of ``pil_main.c`` (``count`` random calls of ``fjr_step``)."""
        counts = self._ask(b"F" + struct.pack("<II", count, seed), b"f", "<10I")
        return {"calls": count, "seed": seed, "codes": dict(zip(RETURN_CODES, counts[:6])),
                "violations": counts[6], "first_bad_call": None if counts[7] == 0xFFFFFFFF else counts[7],
                "first_bad_code": counts[8] if counts[6] else None, "stack": counts[9]}

    def measure_ticks(self) -> dict[str, int]:
        """The measurement ticks of ``pil_main.c``: painted-stack depths, Newton iterations, sizes."""
        keys = ("stack_rest", "stack_worst", "newton_rest", "newton_worst", "stack_reserved", "sizeof_params",
                "sizeof_state")
        return dict(zip(keys, self._ask(b"M", b"m", "<7I")))

    def close(self) -> int:
        """End the emulator; returns its exit status (0: the firmware returned from main)."""
        if self.proc.poll() is None:
            try:
                self._stdin.write(b"Q")
                self._stdin.close()
                self.proc.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._stdout.close()
        self._stderr.close()
        return self.proc.returncode

    def __enter__(self) -> TargetSession:  # noqa: PYI034
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
