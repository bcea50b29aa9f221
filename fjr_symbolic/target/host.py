"""Host-side harness for the generated controller: compile it, call it through ctypes.

Used by the tests and ``benchmarks/bench_codegen.py`` to check the C against the CasADi
Functions and to run the compiled controller in a closed loop.  Nothing here is needed to
*use* the generated code.
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.codegen import param_layout
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import LawLike, law_spec
from fjr_symbolic.model import FJRModel, rk4_hold

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
"""The warning flags the generated code must pass."""

M4_FLAGS = ("-mthumb", "-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
"""Cortex-M4F code generation flags."""


def find_tool(name: str) -> str | None:
    """Full path of an executable on PATH, or ``None``."""
    return shutil.which(name)


def run(cmd: list[str], cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    """Run a command, raising ``RuntimeError`` with its output if it fails."""
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"command failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}")
    return proc


def compile_object(src_dir: str | Path, out: str | Path, cc: str = "gcc", flags: tuple[str, ...] = ("-O2",),
                   source: str = "fjr_controller.c") -> Path:
    """Compile ``src_dir/source`` with :data:`STRICT_FLAGS` plus ``flags`` into ``out``."""
    run([cc, *STRICT_FLAGS, *flags, "-c", str(Path(src_dir) / source), "-o", str(out)])
    return Path(out)


def compile_shared(src_dir: str | Path, out: str | Path, cc: str = "gcc",
                   flags: tuple[str, ...] = ("-O2",)) -> Path:
    """Build the controller as a shared library (for ctypes) with the strict flags."""
    run([cc, *STRICT_FLAGS, *flags, "-fPIC", "-shared", str(Path(src_dir) / "fjr_controller.c"),
         "-o", str(out), "-lm"])
    return Path(out)


def undefined_symbols(obj: str | Path, nm: str = "nm") -> list[str]:
    """Undefined symbols of an object file (``nm -u``)."""
    out = run([nm, "-u", str(obj)]).stdout
    return sorted({line.split()[-1] for line in out.splitlines() if line.strip()})


def data_symbols(obj: str | Path, nm: str = "nm") -> list[str]:
    """Symbols in writable data sections (``D d B b C G g S s``): static mutable state."""
    out = run([nm, str(obj)]).stdout
    return sorted(line.split()[-1] for line in out.splitlines()
                  if len(line.split()) >= 2 and line.split()[-2] in "DdBbCGgSs")


def _length(f, n: int) -> int:
    """Entries of a ``fjr_params`` field: 0 for an ``int``, 1 for a scalar, n (4 n) per joint (state), 4 n^2."""
    if f.c_type == "int":
        return 0
    if f.matrix:
        return 4 * n * n
    return n * f.rows if f.vector else 1


def param_fields(law: LawLike, n: int) -> list[tuple[str, int]]:
    """``fjr_params`` fields in declaration order (:func:`fjr_symbolic.codegen.layout.param_layout`),
    as (name, length); length 0 = an ``int``, 1 = a scalar ``fjr_real``."""
    return [(f.name, _length(f, n)) for f in param_layout(law).fields]


def params_struct(law: LawLike, n: int, real: type[ctypes.c_double] | type[ctypes.c_float] = ctypes.c_double
                  ) -> type[ctypes.Structure]:
    """The ctypes twin of ``fjr_params`` (:func:`fjr_symbolic.codegen.layout.param_layout`) for
    ``n`` joints with ``fjr_real`` = ``real``."""
    fields = []
    for f in param_layout(law).fields:
        k = _length(f, n)
        fields.append((f.name, ctypes.c_int if k == 0 else (real * k if (f.vector or f.matrix) else real)))
    return type("Params", (ctypes.Structure,), {"_fields_": fields})


@dataclass
class ControllerLib:
    """ctypes view of a compiled controller (the API of ``fjr_controller.h``)."""

    path: Path
    """Shared library path."""
    n: int
    """Number of joints."""
    law: LawLike
    """The law (a name of a built-in law or any law's spec)."""
    single: bool = False
    """``fjr_real`` is ``float``."""
    n_angles: int = 0
    """``FJR_NA`` of the header (0: read it from ``fjr_controller.h`` next to the library)."""

    def __post_init__(self) -> None:
        real = ctypes.c_float if self.single else ctypes.c_double
        self.real = real
        self.np_real = np.float32 if self.single else np.float64
        n = self.n

        self.spec = law_spec(self.law)
        self.newton = self.spec.uses_qbar
        Params = params_struct(self.spec, n, real)
        if not self.newton:
            class Direct(ctypes.Structure):
                _fields_ = [("z", real * n)]
            self._setup(Params, Direct, 8)
            return

        if not self.n_angles:
            header = (Path(self.path).parent / "fjr_controller.h").read_text()
            found = re.search(r"#define FJR_NA (\d+)", header)
            if found is None:
                raise RuntimeError(f"{self.path}: fjr_controller.h defines no FJR_NA")
            self.n_angles = int(found.group(1))
        na = self.n_angles

        class State(ctypes.Structure):
            _fields_ = [("ep", real * n), ("qbar", real * n), ("newton_iter", ctypes.c_int),
                        ("trig_a", real * na), ("trig_s", real * na), ("trig_c", real * na),
                        ("trig_age", ctypes.c_int)]

        self._setup(Params, State, 9)

    def _setup(self, Params: type, State: type, law_args: int) -> None:
        self.Params, self.State = Params, State
        self.lib = ctypes.CDLL(str(self.path))
        vp = ctypes.c_void_p
        self.lib.fjr_default_params.argtypes = [vp]
        self.lib.fjr_reset.argtypes = [vp] * 4
        self.lib.fjr_step.argtypes = [vp] * 7
        self.lib.fjr_law.argtypes = [vp] * law_args
        for f in ("fjr_reset", "fjr_step", "fjr_law"):
            getattr(self.lib, f).restype = ctypes.c_int

    def default_params(self) -> ctypes.Structure:
        """``fjr_default_params`` into a fresh struct."""
        p = self.Params()
        self.lib.fjr_default_params(ctypes.byref(p))
        return p

    def params_dict(self, p: ctypes.Structure) -> dict[str, np.ndarray]:
        """The struct as name -> float array (``newton_max_iter`` as a 1-array)."""
        out = {}
        for k, _ in param_fields(self.spec, self.n):
            v = getattr(p, k)
            out[k] = np.array(list(v) if isinstance(v, ctypes.Array) else [v], dtype=float)
        return out

    def set_params(self, p: ctypes.Structure, values: dict[str, np.ndarray | float | int]) -> None:
        """Write fields of a params struct from arrays / scalars."""
        for k, v in values.items():
            cur = getattr(p, k)
            if isinstance(cur, ctypes.Array):
                for i, x in enumerate(np.atleast_1d(v)):
                    cur[i] = float(x)
            elif isinstance(cur, int):
                setattr(p, k, int(np.atleast_1d(v)[0]))
            else:
                setattr(p, k, float(np.atleast_1d(v)[0]))

    def vec(self, x: np.ndarray) -> np.ndarray:
        """A contiguous array of ``fjr_real`` (keep a reference while C uses it)."""
        return np.ascontiguousarray(np.asarray(x, dtype=self.np_real).reshape(self.n))

    def reset(self, s: ctypes.Structure, p: ctypes.Structure, q: np.ndarray, theta: np.ndarray) -> int:
        """``fjr_reset``."""
        q, theta = self.vec(q), self.vec(theta)
        return self.lib.fjr_reset(ctypes.byref(s), ctypes.byref(p), q.ctypes.data, theta.ctypes.data)

    def step(self, s: ctypes.Structure, p: ctypes.Structure, q: np.ndarray, theta: np.ndarray, dq: np.ndarray,
             dtheta: np.ndarray) -> tuple[int, np.ndarray]:
        """``fjr_step``; returns (code, tau)."""
        args = [self.vec(x) for x in (q, theta, dq, dtheta)]
        tau = np.zeros(self.n, dtype=self.np_real)
        rc = self.lib.fjr_step(ctypes.byref(s), ctypes.byref(p), *(a.ctypes.data for a in args), tau.ctypes.data)
        return rc, tau.astype(float)

    def law_call(self, p: ctypes.Structure, q: np.ndarray, theta: np.ndarray, dq: np.ndarray, dtheta: np.ndarray,
                 ep: np.ndarray, qbar: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """``fjr_law``; returns (code, qbar out, tau, ep_dot).  ``ep`` is the law state (z of a law without
        (11), whose ``fjr_law`` takes no q_bar: ``qbar`` is returned as given)."""
        args = [self.vec(x) for x in (q, theta, dq, dtheta, ep)]
        qb = self.vec(qbar).copy()
        tau = np.zeros(self.n, dtype=self.np_real)
        epd = np.zeros(self.n, dtype=self.np_real)
        extra = [qb.ctypes.data] if self.newton else []
        rc = self.lib.fjr_law(ctypes.byref(p), *(a.ctypes.data for a in args), *extra, tau.ctypes.data,
                              epd.ctypes.data)
        return rc, qb.astype(float), tau.astype(float), epd.astype(float)


def rk4_plant_step(model: FJRModel, dt: float, substeps: int = 2) -> ca.Function:
    """Plant (1) over one control period with the torque held: ``x+ = RK4(x, tau)``.

    A small fixed-step integrator for the closed-loop checks of the generated code
    (the simulator proper lives in another branch).
    """
    x = model.state
    tau = ca.SX.sym("tau", model.n)
    rhs = named_function("rhs", {"x": x, "tau": tau}, {"dx": model.rhs(tau)})
    x_next = rk4_hold(rhs, x, dt / substeps, substeps, tau)
    return named_function("plant_step", {"x": x, "tau": tau}, {"x_next": x_next})
