"""A session with the firmware under ``qemu-system-arm``: the controller's API over its transport.

:class:`TargetSession` starts the emulator with a :class:`~fjr_symbolic.target.firmware.Firmware`
(semihosting console or UART0 on QEMU's stdin/stdout pipes, semihosting for the exit status)
and speaks the binary frames of ``c_templates/pil/pil_main.c``: reset, step, set_params, the
fault campaign and the measurement ticks.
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
from pathlib import Path
from typing import Any

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.target.firmware import QEMU, RETURN_CODES, Firmware, Transport
from fjr_symbolic.target.host import params_struct


class TargetError(RuntimeError):
    """The target broke the protocol, faulted, or the emulator ended or hung."""


class TargetSession:
    """A running emulator with the firmware: the controller's API over the firmware's transport.

    Use as a context manager; :meth:`close` ends the emulator (command ``'Q'``) and returns
    its exit status.  ``trace`` writes QEMU's one-instruction-per-block execution trace of
    every address but the UART busy-wait to that file (for :mod:`fjr_symbolic.target.measure`).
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

        Params = params_struct(firmware.law, n, real)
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
