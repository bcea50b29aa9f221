"""Benchmark: every law beside the others at the shipped tuned gains, through ``fjr compare`` (issue 24).

Runs the real command in a subprocess, on the built-in robot (nankai-2dof), both cases::

    fjr compare --laws all --gains tuning/all_laws_2dof_tuned_gains.toml --json F

(every law at gains tuned by one study with one budget, ``tuning/all_laws_2dof.toml``), and
renders the document it writes with :func:`fjr_symbolic.sim.side_by_side_markdown`: per case
and law, Amp, e_ss, t_s, overshoot mu and peak torque per joint (``joint 1 / joint 2``), effort
and time at the torque limit; each law's two slowest modes of the linearised sampled loop; and
:func:`fjr_symbolic.sim.plain_words`, where PBC-LSE is best and where it is not.

Writes ``benchmarks/results/laws_compare.json`` (the command, its wall time and the whole JSON
document) and ``laws_compare.md`` (the tables, included by ``docs/comparison/practitioners.md``;
``tests/test_bench_laws.py`` keeps the table's figures equal to the JSON's, and the README's
reading equal to the table's).

Usage: ``python benchmarks/bench_laws_compare.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path

from record import record

from fjr_symbolic.sim import plain_words, side_by_side_markdown

REPO = Path(__file__).resolve().parent.parent
TUNED = Path("tuning") / "all_laws_2dof_tuned_gains.toml"
"""The shipped tuned gains of every law (relative to the repository: the command runs there)."""
COMMAND = ("compare", "--laws", "all", "--gains", str(TUNED))
"""``fjr compare``'s arguments (``--json F`` is appended)."""


def markdown(doc: Mapping) -> str:
    """The comparison's tables and the plain-words reading of PBC-LSE, from ``fjr compare``'s JSON ``doc``."""
    titles = {law: info["title"] for law, info in doc.get("laws", {}).items()}
    words = "\n".join(f"- {line}" for line in plain_words(doc))
    return side_by_side_markdown(doc, titles) + "\n**In plain words** (worst joint of each law counts)\n\n" + words


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="bench_laws_compare_") as tmp:
        out = Path(tmp) / "compare.json"
        argv = [sys.executable, "-m", "fjr_symbolic.cli", *COMMAND, "--json", str(out)]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))}
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, check=False)
        seconds = time.perf_counter() - t0
        if proc.returncode != 0:
            sys.exit(f"bench_laws_compare: fjr compare exited {proc.returncode}: {proc.stderr.strip()}")
        doc = json.loads(out.read_text())
    text = markdown(doc)
    print(text)
    path = record("laws_compare", {"command": "fjr " + " ".join(COMMAND) + " --json F",
                                   "seconds": round(seconds, 1), "compare": doc}, text)
    print(f"written to {path}")


if __name__ == "__main__":
    main()
