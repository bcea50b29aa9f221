"""The README is a front page and the docs site hangs together (the build itself is ``make docs``).

``make docs`` runs Sphinx with ``-W``, which also fails on a page outside every toctree; these
checks need no Sphinx and run in ``make test``: the README's length and content, every page
reachable from the index, every local link and every repository path a page names existing,
and the API reference covering every package face.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from repo_paths import PKG, REPO

DOCS = REPO / "docs"
README = REPO / "README.md"
README_MAX_LINES = 250
SKIP_DIRS = {"_build", "generated", "jupyter_execute", "_templates", ".ipynb_checkpoints"}

PLACEHOLDER = re.compile(r"\b(BENCH_LINE|TODO|TBD|FIXME|XXX)\b|\?\?\?|\b[A-Z]+_(LINE|FIGURE|VALUE|HERE)\b")
"""What an unfilled figure or a note to self looks like."""
MEASURED = re.compile(r"\d[\d,.]*\s*(?:-\s*\d[\d,.]*\s*)?(?:ns|us|µs|ms|s|min|h|x|%|/s|Hz|kHz|MHz|B|KB|MB|"
                      r"rad|mrad|Nm|sims/s|runs/s)(?![\w-])")
"""A number with a unit: a measured figure (the README copies none; the docs pages hold them)."""


def _pages() -> list[Path]:
    """Every source page of the site (Markdown pages and the notebooks through ``docs/notebooks``)."""
    out = []
    for root, dirs, files in os.walk(DOCS, followlinks=True):   # Path.rglob does not enter the link
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
        out += [Path(root) / f for f in files if f.endswith((".md", ".ipynb"))]
    return sorted(out)


def _docname(path: Path) -> str:
    return path.relative_to(DOCS).with_suffix("").as_posix()


def _toctree_entries(page: Path) -> list[str]:
    """The documents a page's ``{toctree}`` blocks list, as docnames relative to ``docs/``."""
    if page.suffix != ".md":
        return []
    entries = []
    for block in re.findall(r"```\{toctree\}\n(.*?)```", page.read_text(), flags=re.S):
        for line in block.splitlines():
            line = line.strip()
            if line and not line.startswith(":"):
                target = os.path.normpath(page.parent / line)   # not resolve(): docs/notebooks is a link
                entries.append(Path(target).relative_to(DOCS).as_posix())
    return entries


def _reachable() -> set[str]:
    seen, todo = set(), ["index"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for suffix in (".md", ".ipynb"):
            if (DOCS / (name + suffix)).exists():
                todo += _toctree_entries(DOCS / (name + suffix))
    return seen


def test_readme_is_a_front_page() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines; the manual is docs/"


def test_readme_has_no_placeholder_and_no_measured_figure() -> None:
    text = README.read_text()
    assert not PLACEHOLDER.findall(text), "README.md: unfilled placeholder"
    figures = [m.group(0) for m in MEASURED.finditer(text)]
    assert not figures, f"README.md copies measured figures {figures}: they belong on a docs page"


@pytest.mark.parametrize("page", _pages(), ids=_docname)
def test_docs_page_has_no_placeholder(page: Path) -> None:
    text = page.read_text()
    if page.suffix == ".md":
        assert not PLACEHOLDER.findall(text), f"{page.relative_to(REPO)}: unfilled placeholder"


def test_every_docs_page_is_reachable_from_the_index() -> None:
    names = {_docname(p) for p in _pages()}
    listed = _reachable()
    assert names - listed == set(), "pages outside every toctree (add them to a toctree)"
    assert listed - names == set(), "toctree entries without a page"


def _local_links(page: Path) -> list[str]:
    """Targets of Markdown links ``[text](target)`` that are files of the repository."""
    out = []
    for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if "://" in target or target.startswith(("#", "mailto:")):
            continue
        out.append(target.split("#", 1)[0])
    return out


@pytest.mark.parametrize("page", [README] + [p for p in _pages() if p.suffix == ".md"],
                         ids=lambda p: p.relative_to(REPO).as_posix())
def test_local_links_exist(page: Path) -> None:
    missing = [t for t in _local_links(page) if t and not (page.parent / t).exists()]
    assert not missing, f"{page.relative_to(REPO)}: links to missing files {missing}"


REPO_PATH = re.compile(r"`((?:fjr_symbolic|tests|benchmarks|tuning|notebooks|codegen|docs)/[^`\s:]*)")
"""A repository path named in a page (``path`` or ``path::name``)."""


@pytest.mark.parametrize("page", [README] + [p for p in _pages() if p.suffix == ".md"],
                         ids=lambda p: p.relative_to(REPO).as_posix())
def test_repository_paths_named_exist(page: Path) -> None:
    """A page that names ``fjr_symbolic/model_urdf.py`` after the module moved is out of date."""
    missing = [p for p in REPO_PATH.findall(page.read_text())
               if not ("*" in p and list(REPO.glob(p))) and not (REPO / p).exists()
               and not p.startswith("docs/_build/")]  # what `make docs` writes, not a source path
    assert not missing, f"{page.relative_to(REPO)}: names paths that do not exist {missing}"


def test_api_reference_covers_every_package_face() -> None:
    """``docs/api/index.md`` lists the package, its ground-floor faces and every subpackage but the CLI."""
    text = (DOCS / "api" / "index.md").read_text()
    block = text.split(".. autosummary::", 1)[1].split("```", 1)[0]
    listed = [line.strip() for line in block.splitlines() if line.strip().startswith("fjr_symbolic")]
    packages = {f"fjr_symbolic.{p.parent.name}" for p in PKG.glob("*/__init__.py")} - {"fjr_symbolic.cli"}
    expected = {"fjr_symbolic", "fjr_symbolic.gains", "fjr_symbolic.energy", "fjr_symbolic.conditions"} | packages
    assert len(listed) == len(set(listed))
    assert set(listed) == expected


PERFORMANCE = re.compile(r"(?<![\w./])\d[\d,.]*(?:\s*-\s*\d[\d,.]*)?\s*(?:ns|us|µs|ms|s|min|minutes|seconds|"
                         r"KB|kB|MB|bytes|instructions|cycles)(?![\w(-])|(?<![\w./])\d[\d,.]*(?:x|/s)(?![\w-])")
"""A time, size, instruction count, ratio (``40x``) or rate (``629/s``): the figures benchmarks measure."""
SPECIFIED: dict[str, dict[str, str]] = {
    "benchmarks.md": {"4 s": "the length of the benchmarked run", "3 s": "a study run's length",
                      "100 ms": "the panel's target", "30 s": "the identification log's length"},
    "comparison/simulation.md": {"1 ms": "the control period", "4 s": "the length of a compare run",
                                 "2 ms": "the robot file's velocity filter", "3 s": "the step the chatter is measured on",
                                 "2.4 s": "PBC-LSE's simulated t_s (Table 1, asserted with the table)",
                                 "0.47 s": "the paper's t_s (Table 1)"},
    "comparison/shipped-study.md": {"2 ms": "the robot file's velocity filter"},
    "guide/commands.md": {"4x": "bench_cli's limit", "8x": "bench_cli's limit"},
    "guide/firmware.md": {"1 s": "the length of the PIL run"},
    "guide/identification.md": {"30 s": "the experiment's length"},
    "guide/law-file.md": {"1 ms": "the control period"},
    "guide/panel.md": {"4 s": "the panel's run length"},
    "guide/tuning.md": {"1 ms": "the control period", "0.001 s": "the study's dt in the example refusal",
                        "0.0002 s": "the example refusal's 2 min(S, Kd/Kp) (tests/tune/test_tune_gate.py)",
                        "5 s": "the tail of 5e-5 s, the smallest Kd_i/Kp_i of the gate's search box"},
    "guide/robot-file.md": {"1 ms": "the control period", "4x": "quadrature decoding",
                            "11 minutes": "why the URDF identities are sampled: SymPy had not finished (an "
                                          "observation, not a benchmark of the code)"},
    "guide/verify.md": {"1 ms": "the control period", "2 s": "the length of the reference step single_precision replays",
                        "8.5 ms": "sampled-data limit (tests/test_docs_figures.py)",
                        "18 ms": "sampled-data limit (tests/test_docs_figures.py)",
                        "0.33 ms": "sampled-data limit (tests/test_docs_figures.py)"},
    "theory/architecture.md": {"1 ms": "the control period"},
}
"""Per page, the figures with a benchmark's units that are specifications or analysis results, each with why."""


def _prose(page: Path) -> str:
    """A page's text without its code blocks (example output) and without decay rates ``... 1/s``."""
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    return re.sub(r"\s1/s\b", " per_second", text)


@pytest.mark.parametrize("page", [p for p in _pages() if p.suffix == ".md"], ids=_docname)
def test_no_benchmark_figure_is_typed_into_a_page(page: Path) -> None:
    """Benchmark figures come from ``benchmarks/results/*.md`` through ``{include}``; a page that types one
    (a time, size, count, ratio or rate) fails unless it is a listed specification."""
    allowed = SPECIFIED.get(page.relative_to(DOCS).as_posix(), {})
    typed = sorted({m.group(0) for m in PERFORMANCE.finditer(_prose(page))} - set(allowed))
    assert not typed, f"{page.relative_to(REPO)} types benchmark figures {typed}: include benchmarks/results/*.md"


def test_specified_figures_are_on_their_pages() -> None:
    """Every listed specification still appears on its page (a stale list hides nothing)."""
    for name, figures in SPECIFIED.items():
        found = {m.group(0) for m in PERFORMANCE.finditer(_prose(DOCS / name))}
        assert set(figures) <= found, f"docs/{name}: listed but not on the page: {set(figures) - found}"


INCLUDE = re.compile(r"```\{include\} (\S+)\n```")


@pytest.mark.parametrize("page", [p for p in _pages() if p.suffix == ".md"], ids=_docname)
def test_included_results_exist_and_name_their_run(page: Path) -> None:
    """An ``{include}`` of a benchmark's results names an existing file whose first line says which run
    (``benchmarks/record.py``'s provenance: script, date, commit, machine, load)."""
    for target in INCLUDE.findall(page.read_text()):
        path = (page.parent / target).resolve()
        assert path.is_file(), f"{page.relative_to(REPO)} includes {target}, which does not exist"
        if "benchmarks/results" in path.as_posix():
            first = path.read_text().splitlines()[0]
            assert re.match(r"\*Measured by `benchmarks/bench_\w+\.py` on \d{4}-\d\d-\d\d, commit \w+", first), first


def test_every_results_table_is_in_the_docs() -> None:
    """Each ``benchmarks/results/*.md`` is included by some page (a benchmark whose figures nobody shows is
    dead weight, or its page forgot it)."""
    included = {(p.parent / t).resolve() for p in _pages() if p.suffix == ".md" for t in INCLUDE.findall(p.read_text())}
    results = set((REPO / "benchmarks" / "results").glob("*.md"))
    assert results, "no benchmark results committed"
    assert results <= included, f"not shown in the docs: {sorted(r.name for r in results - included)}"
