"""Where a benchmark writes what it measured: ``benchmarks/results/<name>.json``.

Every benchmark calls :func:`record` once at the end of its run with its numbers; the file
says which machine and which commit they come from, so a figure quoted in the README can be
traced to the run that produced it::

    {"benchmark": "cli", "date": "2026-01-01T12:00:00+00:00", "commit": "abc123..." (+ "-dirty"),
     "machine": {"arch": "x86_64", "cores": 2, "python": "3.11.7", "load_average": [..]},
     "results": {...}}
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"
"""``benchmarks/results/``."""


def machine() -> dict[str, Any]:
    """The machine a run measured: ``uname -m``, logical cores, Python version, load average."""
    return {"arch": platform.machine(), "cores": os.cpu_count(), "python": platform.python_version(),
            "implementation": platform.python_implementation(),
            "load_average": [round(x, 2) for x in os.getloadavg()]}


def _commit() -> str | None:
    """``git rev-parse HEAD`` of the repository, ``-dirty`` appended if the work tree has changes."""
    def git(*argv: str) -> str:
        return subprocess.run(["git", *argv], cwd=RESULTS.parent, capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
    try:
        head = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}-dirty" if dirty and head else (head or None)


def record(name: str, results: dict[str, Any], directory: Path = RESULTS) -> Path:
    """Write ``results`` (JSON-serialisable) with the machine, date and commit to ``<directory>/<name>.json``.

    The file is replaced atomically; returns its path.
    """
    if not name or not name.replace("_", "").isalnum():
        raise ValueError(f"benchmark name must be letters, digits and '_', got {name!r}")
    doc = {"benchmark": name, "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
           "commit": _commit(), "machine": machine(), "results": results}
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.json"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path
