"""The generated controller on an emulated Cortex-M board: the firmware build.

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
here.  The session with the running firmware is :mod:`fjr_symbolic.target.session`; the
closed loop with the simulator's plant is :mod:`fjr_symbolic.target.pil`.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.laws import LawLike, LawSpec, law_spec
from fjr_symbolic.target.files import PIL_SOURCES, linker_script, render
from fjr_symbolic.target.host import STRICT_FLAGS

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
    law: LawSpec
    """The controller's law."""
    transport: Transport = Transport.SEMIHOSTING
    """How the firmware talks to the host."""


def _controller_facts(ctl_dir: Path, law: LawLike | None) -> tuple[int, bool, LawSpec]:
    """Joints, precision and law of a generated directory (the law named by ``FJR_LAW_<NAME>`` of the header
    when ``law`` is not given: a built-in law; a user law's spec must be given)."""
    header = (ctl_dir / "fjr_controller.h").read_text()
    n = int(header.split("#define FJR_NJ ", 1)[1].split()[0])
    single = "typedef float fjr_real;" in header
    if law is None:
        name = header.split("#define FJR_LAW_", 1)[1].split()[0].lower()
        law = name
    return n, single, law_spec(law)


def _run(cmd: list[str], cwd: Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"command failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}")


def build_firmware(ctl_dir: str | Path, work: str | Path, board: Board | str = Board.CORTEX_M4,
                   transport: Transport | str = Transport.SEMIHOSTING, law: LawLike | None = None) -> Firmware:
    """Compile and link the controller in ``ctl_dir`` with the generated PIL firmware.

    The controller and the firmware are compiled with the strict warning set as errors
    (:data:`~fjr_symbolic.target.host.STRICT_FLAGS`), ``-O2``, one section per function
    and datum (so ``--gc-sections`` keeps only what is called), newlib-nano and its libm;
    ``-fstack-usage`` and ``-fcallgraph-info=su`` write the per-function frames and the call
    graph beside the objects.

    ``law``: the controller's law (default: the built-in law its header names; a user law's spec
    must be given).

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
    n, single, spec_law = _controller_facts(ctl, law)
    return Firmware(spec, out / "firmware.elf", out / "firmware.map", out, n, single, spec_law, transport)
