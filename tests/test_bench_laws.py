"""The committed results of ``benchmarks/bench_laws.py`` and ``bench_laws_compare.py`` say what their JSON says.

Each table (``benchmarks/results/laws_target.md``, ``laws_compare.md``) is read back cell by cell
and compared with the JSON of the same run, so a hand-edited or stale table, or a renderer that
puts a figure in the wrong column or row, fails; the README's reading of the comparison is the
table's. The expected values are the JSON's figures, not a second rendering.
"""

from __future__ import annotations

import json
import math
import re

import pytest
from repo_paths import REPO

RESULTS = REPO / "benchmarks" / "results"
LAWS = ("egc", "pid", "pbc", "pbc_lse", "pd_cgc", "pd_ogc", "pd_qbar", "torque_fb", "lqr")
"""Every built-in law: each must have its row."""


def _load(name: str) -> tuple[dict, list[str]]:
    doc = json.loads((RESULTS / f"{name}.json").read_text())
    return doc, (RESULTS / f"{name}.md").read_text().splitlines()


def _rows(lines: list[str], start: int = 0) -> dict[str, list[str]]:
    """The first Markdown table at or after line ``start``: law (first cell) -> its cells."""
    i = next(k for k in range(start, len(lines)) if lines[k].startswith("| law |"))
    out = {}
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        out[cells[0]] = cells[1:]
    return out


def _number(text: str) -> float:
    return float(text.replace(",", ""))


def test_the_target_table_is_the_json() -> None:
    doc, lines = _load("laws_target")
    assert lines[0].startswith("*Measured by `benchmarks/bench_laws.py` on ")   # the script that wrote it
    rows = doc["results"]["laws"]
    table = _rows(lines)
    assert set(LAWS) <= {r["law"] for r in rows} == set(table)
    ref = next(r for r in rows if r["law"] == "pbc_lse")["instructions_worst"]
    for r in rows:
        newton, instructions, ratio, _share, stack, flash, pil = table[r["law"]]
        assert newton == ("yes" if r["newton"] else "no")
        rest, worst = (int(_number(x)) for x in instructions.split("/"))
        assert (rest, worst) == (r["instructions_rest"], r["instructions_worst"])
        assert rest <= worst
        assert _number(ratio) == pytest.approx(r["instructions_worst"] / ref, abs=0.006)
        assert int(stack) == r["stack_static"] and int(_number(flash)) == r["flash"]
        assert _number(pil) == pytest.approx(r["pil_max_q_difference"], rel=0.06)
        assert r["pil_matches"], f"{r['law']}: the PIL run left the host simulation"
    assert _number(table["pbc_lse"][2]) == 1.0


INDEX_COLUMNS = (("amp", 1e3), ("e_ss", 1e3), ("t_s", 1.0), ("overshoot_pct", 1.0), ("peak_torque", 1.0))
"""The per-joint columns of the comparison's case tables, in order, and the table's unit (mrad for Amp, e_ss)."""


def _close(cell: str, values: list[float | None], scale: float) -> bool:
    parts = [p.strip() for p in cell.split("/")]
    if len(parts) != len(values):
        return False
    for text, v in zip(parts, values, strict=True):
        if v is None:
            if text != "never":
                return False
        elif not math.isclose(_number(text), v * scale, rel_tol=5e-3, abs_tol=0.0051):
            return False
    return True


def test_the_comparison_tables_are_the_json() -> None:
    doc, lines = _load("laws_compare")
    compare = doc["results"]["compare"]
    assert doc["results"]["command"].startswith("fjr compare --laws all --gains tuning/all_laws_2dof_tuned_gains.toml")
    assert compare["setup"]["robot"] == "nankai-2dof"
    for heading, case in (("**Case 1", "nominal"), ("**Case 2", "disturbance")):
        start = next(k for k, line in enumerate(lines) if line.startswith(heading))
        table = _rows(lines, start)
        assert set(LAWS) <= set(compare[case]) == set(table), case
        for law, d in compare[case].items():
            cells = table[law]
            for (key, scale), cell in zip(INDEX_COLUMNS, cells, strict=False):
                assert _close(cell, [j[key] for j in d["joints"]], scale), (case, law, key, cell)
            assert _number(cells[-2]) == pytest.approx(d["effort"], rel=5e-3)
            assert _number(cells[-1]) == pytest.approx(100 * d["saturated_fraction"], abs=0.0051)
    start = next(k for k, line in enumerate(lines) if line.startswith("**Slowest modes"))
    modes = _rows(lines, start)
    assert set(modes) == set(compare["modes"])
    for law, ms in compare["modes"].items():
        name, rate = modes[law][:2]
        assert name == ms[0]["name"]
        assert (rate == "inf") if ms[0]["rate"] is None else _number(rate) == pytest.approx(ms[0]["rate"], rel=1e-3)


def _reading(lines: list[str]) -> list[str]:
    """The comparison's two verdict lines on PBC-LSE (where it is best, where it is not)."""
    return [line.lstrip("- ").strip() for line in lines
            if re.match(r"- Where (pbc_lse is best|it is not):", line)]


def test_the_readme_reading_is_the_comparison_s() -> None:
    """The README's plain-words verdict is copied from the committed run, not typed from memory."""
    _, lines = _load("laws_compare")
    reading = _reading(lines)
    assert len(reading) == 2
    readme = (REPO / "README.md").read_text()
    assert "docs/comparison/practitioners.md" in readme
    for line in reading:
        assert line in " ".join(readme.split()), f"README.md lacks the comparison's reading: {line}"


def test_the_readme_cost_table_is_the_benchmarks() -> None:
    """The README's table of instructions per tick on the emulated Cortex-M4F is ``laws_target.json``'s,
    row by row (every law of the run, the user law included)."""
    doc, _ = _load("laws_target")
    readme = (REPO / "README.md").read_text().splitlines()
    start = next(i for i, line in enumerate(readme) if line.startswith("| law | Newton (11) | instructions"))
    rows = _rows(readme, start)
    assert set(rows) == {r["law"] for r in doc["results"]["laws"]} >= set(LAWS)
    for r in doc["results"]["laws"]:
        newton, counts = rows[r["law"]]
        assert newton == ("yes" if r["newton"] else "no"), r["law"]
        rest, worst = (int(x.replace(",", "")) for x in counts.split("/"))
        assert (rest, worst) == (r["instructions_rest"], r["instructions_worst"]), r["law"]


def test_the_readme_comparison_table_is_the_runs() -> None:
    """The README's case-1 table of ``fjr compare --laws all`` is the first columns of ``laws_compare.md``'s
    case-1 table, row by row (that table is the JSON's: :func:`test_the_comparison_tables_are_the_json`)."""
    _, md = _load("laws_compare")
    readme = (REPO / "README.md").read_text().splitlines()
    start = next(i for i, line in enumerate(readme) if line.startswith("| law | Amp [mrad]"))
    ours, theirs = _rows(readme, start), _rows(md)
    assert readme[start] == "| law | Amp [mrad] | e_ss [mrad] | t_s [s] | overshoot [%] |"
    assert set(ours) == set(theirs) >= set(LAWS)
    for law, cells in ours.items():
        assert cells == theirs[law][:4], law
