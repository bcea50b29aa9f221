"""Generated C for the whole horizon, compiled once, cached on disk, loaded with ``casadi.external``.

The horizon Function (``mapaccum`` of the SX tick, :func:`~fjr_symbolic.sim.closed_loop.build_horizon`)
is generated to C with ``casadi.CodeGenerator``, compiled with the system C compiler
(``$CC``, else ``gcc``, else ``cc``; ``-O3 -shared -fPIC``) and loaded back with
``casadi.external``.

Cache.  The shared object lives in ``$FJR_CACHE_DIR`` (default ``~/.cache/fjr-workbench``)
under the SHA-256 of everything that determines its content: the structural description
(robot file values, law, scheme, number of ticks, substeps, sensors, Newton cap), the
source text of the modules that build the expressions (``model``, ``energy``, ``laws``,
``sim``, ``functions``, ``gains``), the CasADi version and the compiler command.  A hit
therefore never builds a symbolic expression: it costs a hash and a ``dlopen``.  The file is
written to a temporary name and renamed, so concurrent processes never load a partial file.

Fallback.  Without a compiler (or when compiling fails) the same Function is evaluated by
CasADi's virtual machine (``Backend.INTERPRETED``), about 10x slower, same numbers.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum
from importlib import resources
from pathlib import Path

import casadi as ca

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.progress import stage

CFLAGS = ("-O3", "-shared", "-fPIC")
"""Compiler flags of the horizon library (others change the speed by <= 5 %)."""

_SOURCE_DIRS = ("sim", "laws", "model", "robot", "gains")
_SOURCE_FILES = ("energy.py", "functions.py")


class Backend(str, Enum):
    """How the horizon Function is evaluated."""

    AUTO = "auto"
    """Compiled if a C compiler is found, else interpreted."""
    COMPILED = "compiled"
    """Generated C, compiled and loaded (error if no compiler)."""
    INTERPRETED = "interpreted"
    """CasADi's virtual machine (no compiler needed)."""


@dataclass(frozen=True)
class LoadInfo:
    """How a horizon Function was obtained."""

    backend: Backend
    """``COMPILED`` or ``INTERPRETED`` (never ``AUTO``)."""
    cache_hit: bool
    """True if the shared object came from the disk cache."""
    seconds: float
    """Wall time to obtain the Function (build + generate + compile + load, or load) [s]."""
    path: Path | None
    """The shared object, when compiled."""
    note: str = ""
    """Why the interpreted fallback was used, if it was."""


def cache_dir() -> Path:
    """``$FJR_CACHE_DIR`` or ``~/.cache/fjr-workbench``."""
    env = os.environ.get("FJR_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "fjr-workbench"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, ``gcc`` or ``cc`` on the PATH; ``None`` if there is none."""
    for cand in (os.environ.get("CC"), "gcc", "cc"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def source_fingerprint() -> str:
    """SHA-256 over the source text of the modules that build the simulated expressions."""
    root = Path(str(resources.files("fjr_symbolic")))
    digest = hashlib.sha256(ca.__version__.encode())
    paths = [root / f for f in _SOURCE_FILES]
    for d in _SOURCE_DIRS:
        paths += sorted((root / d).glob("*.py"))
    for p in paths:
        digest.update(str(p.relative_to(root)).encode())
        digest.update(p.read_bytes())
    return digest.hexdigest()


def cache_key(description: Mapping[str, object], compiler: str | None) -> str:
    """Content hash of a horizon: its structural description, the sources, CasADi, the compiler."""
    text = json.dumps({"description": description, "sources": source_fingerprint(),
                       "compiler": [compiler, *CFLAGS]}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def compile_function(fn: ca.Function, target: Path, compiler: str) -> None:
    """Generate C for ``fn``, compile it to the shared object ``target`` (atomic rename).

    Raises
    ------
    RuntimeError
        If the compiler fails (its stderr is in the message).
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fjr_cg_") as tmp:
        cname = f"{fn.name()}.c"
        gen = ca.CodeGenerator(cname, {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        so_tmp = Path(tmp) / "out.so"
        proc = subprocess.run([compiler, *CFLAGS, "-o", str(so_tmp), str(Path(tmp) / cname), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{compiler} failed: {proc.stderr.strip()[:2000]}")
        partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        shutil.copyfile(so_tmp, partial)
        os.replace(partial, target)


def obtain(name: str, description: Mapping[str, object], build: Callable[[], ca.Function],
           backend: Backend = Backend.AUTO, directory: Path | None = None) -> tuple[ca.Function, LoadInfo]:
    """The Function ``name`` for ``description``: from the cache, compiled now, or interpreted.

    Parameters
    ----------
    name : str
        Name of the Function ``build()`` returns (the C symbol).
    description : mapping
        Everything structural that determines the generated code (JSON-serialisable).
    build : callable
        Builds the (symbolic) Function; called only on a cache miss or when interpreted.
    backend : Backend
    directory : Path, optional
        Cache directory (default :func:`cache_dir`).
    """
    start = time.perf_counter()
    backend = Backend(backend)
    if backend is Backend.INTERPRETED:
        fn = build()
        return fn, LoadInfo(Backend.INTERPRETED, False, time.perf_counter() - start, None, "requested")
    compiler = find_compiler()
    if compiler is None:
        if backend is Backend.COMPILED:
            raise FJRInputError("<api>", "backend", "no C compiler found ($CC, gcc, cc): cannot use the compiled "
                                "backend (use 'auto' or 'interpreted')")
        fn = build()
        return fn, LoadInfo(Backend.INTERPRETED, False, time.perf_counter() - start, None, "no C compiler found")
    target = (directory or cache_dir()) / f"{name}_{cache_key(description, compiler)}.so"
    if target.exists():
        try:
            fn = ca.external(name, str(target))
            return fn, LoadInfo(Backend.COMPILED, True, time.perf_counter() - start, target)
        except RuntimeError:
            target.unlink(missing_ok=True)  # a corrupt entry: rebuild it
    with stage(f"compiling {name} (once: cached in {target.parent})"):
        fn = build()
        try:
            compile_function(fn, target, compiler)
        except (RuntimeError, OSError) as exc:
            if backend is Backend.COMPILED:
                raise
            return fn, LoadInfo(Backend.INTERPRETED, False, time.perf_counter() - start, None, str(exc))
    loaded = ca.external(name, str(target))
    return loaded, LoadInfo(Backend.COMPILED, False, time.perf_counter() - start, target)


@dataclass(frozen=True)
class BackendStatus:
    """Which backend a run with ``Backend.AUTO`` gets on this machine, and why."""

    backend: Backend
    """``COMPILED`` or ``INTERPRETED``."""
    reason: str
    """The compiler used, or why there is none (e.g. ``"no C compiler found ($CC, gcc, cc)"``)."""

    def message(self) -> str:
        """One line for the user."""
        if self.backend is Backend.COMPILED:
            return f"simulator backend: compiled C ({self.reason})"
        return (f"simulator backend: INTERPRETED, about 10x slower ({self.reason}); install gcc or set $CC "
                "for the compiled backend")


@functools.lru_cache(maxsize=4)
def backend_status(backend: Backend = Backend.AUTO) -> BackendStatus:
    """What :func:`obtain` will use for ``backend``: a trial compile of a one-line function.

    Cached per process.  ``Backend.INTERPRETED`` is reported as requested; ``COMPILED`` and
    ``AUTO`` look for a compiler and check that it builds and loads a shared object.
    """
    backend = Backend(backend)
    if backend is Backend.INTERPRETED:
        return BackendStatus(Backend.INTERPRETED, "requested with --backend interpreted")
    compiler = find_compiler()
    if compiler is None:
        return BackendStatus(Backend.INTERPRETED, "no C compiler found ($CC, gcc, cc)")
    x = ca.SX.sym("x")
    probe = ca.Function("fjr_probe", [x], [2 * x], ["x"], ["y"])
    with tempfile.TemporaryDirectory(prefix="fjr_probe_") as tmp:
        target = Path(tmp) / "fjr_probe.so"
        try:
            compile_function(probe, target, compiler)
            ok = float(ca.external("fjr_probe", str(target))(1.5)) == 3.0
        except (RuntimeError, OSError) as exc:
            return BackendStatus(Backend.INTERPRETED, f"the C compiler {compiler} does not work: {exc}"[:300])
    if not ok:
        return BackendStatus(Backend.INTERPRETED, f"code compiled by {compiler} gives wrong results")
    return BackendStatus(Backend.COMPILED, compiler)
