"""Reading the figures a docs page states, so that a test can re-measure them.

A figure in the docs that does not come from a benchmark's results file is asserted by a
test that reads it from the page (:func:`quoted`, :func:`markdown_table`) and compares it
with a fresh measurement at about twice the precision it is printed with
(:func:`printed_tolerance`): a page whose figure goes stale fails the test.
"""

from __future__ import annotations

import re
from pathlib import Path

from repo_paths import REPO

DOCS = REPO / "docs"


def page(name: str) -> str:
    """The text of ``docs/<name>`` (e.g. ``"comparison/simulation.md"``)."""
    return (DOCS / name).read_text(encoding="utf-8")


def quoted(text: str, pattern: str) -> str:
    """The one match of ``pattern``'s first group in ``text`` (an error if there is none or more than one)."""
    found = re.findall(pattern, text)
    assert len(found) == 1, f"{pattern!r} matches {len(found)} times in the page, expected once"
    value = found[0]
    return value[0] if isinstance(value, tuple) else value


def number(cell: str) -> float:
    """The number of a table cell such as ``**0.104 rad**``, ``+0.0090``, ``1,015`` or ``never`` (inf)."""
    text = cell.replace("**", "").replace(",", "").strip()
    if text in ("never", "inf"):
        return float("inf")
    m = re.search(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)
    assert m, f"no number in {cell!r}"
    return float(m.group(0))


def printed_tolerance(cell: str) -> float:
    """Twice the rounding of a printed number: one unit of its last printed digit (``0.0090`` -> 1e-4)."""
    text = cell.replace("**", "").replace(",", "").strip()
    m = re.search(r"\d+(?:\.(\d+))?", text)
    assert m, f"no number in {cell!r}"
    return 10.0 ** -len(m.group(1) or "")


def markdown_table(text: str, first_header: str) -> list[list[str]]:
    """The body rows (cells stripped) of the Markdown table whose header row starts with ``| first_header``."""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("| " + first_header)), None)
    assert start is not None, f"no table starting with {first_header!r}"
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
        rows.append([c.strip() for c in cells])
    return rows


def doc_path(name: str) -> Path:
    """``docs/<name>``."""
    return DOCS / name
