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
               if not ("*" in p and list(REPO.glob(p))) and not (REPO / p).exists()]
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
