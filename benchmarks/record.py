"""Where a benchmark writes what it measured: ``benchmarks/results/<name>.json`` and ``<name>.md``.

Every benchmark calls :func:`record` once at the end of its run with its numbers and the
Markdown tables it renders from them; the files say which machine and which commit they
come from, so a figure the docs show can be traced to the run that produced it::

    {"benchmark": "cli", "date": "2026-01-01T12:00:00+00:00", "commit": "abc123..." (+ "-dirty"),
     "machine": {"arch": "x86_64", "cores": 2, "python": "3.11.7", "load_average": [..]},
     "results": {...}}

The docs pages include the ``.md`` files (MyST ``{include}``); no benchmark figure is typed
into a page (``tests/test_docs.py`` fails on one). ``make bench`` rewrites them all; the
committed files are the last run's.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
from collections.abc import Mapping, Sequence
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
    """``git rev-parse HEAD`` of the repository, ``-dirty`` appended if the work tree has changes (other than
    the results files themselves, which every benchmark run rewrites)."""
    def git(*argv: str) -> str:
        return subprocess.run(["git", *argv], cwd=RESULTS.parent, capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
    try:
        head = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no", "--", ":(top)",
                         ":(top,exclude)benchmarks/results"))
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}-dirty" if dirty and head else (head or None)


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table (cells as given: format the numbers before)."""
    def line(cells: Sequence[object]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"
    return "\n".join([line(header), line(["---"] * len(header)), *(line(r) for r in rows)])


def provenance(doc: dict[str, Any]) -> str:
    """One line saying where the figures of a results document come from."""
    m = doc["machine"]
    load = "/".join(f"{x:g}" for x in m["load_average"])
    commit = (doc["commit"] or "unknown")[:12] + (" (uncommitted changes)" if str(doc["commit"]).endswith("-dirty")
                                                  else "")
    script = doc.get("script") or f"bench_{doc['benchmark']}.py"
    return (f"*Measured by `benchmarks/{script}` on {doc['date'][:10]}, commit {commit}, "
            f"{m['arch']}, {m['cores']} cores, load average {load} at the end of the run.*")


def record(name: str, results: dict[str, Any], markdown: str | Mapping[str, str] | None = None,
           directory: Path = RESULTS, script: str | None = None) -> Path:
    """Write ``results`` (JSON-serialisable) with the machine, date and commit to ``<directory>/<name>.json``,
    and ``markdown`` (the benchmark's tables), under a :func:`provenance` line, to ``<name>.md``; a mapping
    ``{part: text}`` writes ``<name>_<part>.md`` per part (``<name>.md`` for the part ``""``), for pages
    that show one table of a benchmark.

    ``script``: the benchmark's file name when it is not ``bench_<name>.py`` (one script that writes
    several results, e.g. ``bench_laws.py``'s ``laws_target``); the JSON keeps it and the provenance
    line names it.  The files are replaced atomically; returns the JSON file's path.
    """
    if not name or not name.replace("_", "").isalnum():
        raise ValueError(f"benchmark name must be letters, digits and '_', got {name!r}")
    doc = {"benchmark": name, "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
           "commit": _commit(), "machine": machine(), "results": results}
    if script is not None:
        doc["script"] = script
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.json"
    texts = {path: json.dumps(doc, indent=2, allow_nan=False) + "\n"}
    parts = {"": markdown} if isinstance(markdown, str) else dict(markdown or {})
    for part, text in parts.items():
        texts[directory / (f"{name}_{part}.md" if part else f"{name}.md")] = provenance(doc) + "\n\n" + \
            text.strip() + "\n"
    for target, text in texts.items():
        tmp = target.with_name(target.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(target)
    return path
