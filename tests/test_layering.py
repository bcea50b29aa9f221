"""The data flow of the package docstring holds in the imports: no cycle anywhere (imports inside
functions count), branches never import each other, the other packages are reached through their faces."""

from __future__ import annotations

import ast
import graphlib
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import PKG

BRANCHES = ("verify", "sim", "tune", "codegen", "target")
ALLOWED = {"verify": set(), "codegen": set(), "sim": set(), "tune": {"sim"}, "target": {"sim", "codegen"}}
"""Branch -> the other branches it may import (tuning sits on the simulator, the target on the
simulator's plant and the generated C)."""
TOP = ("cli", "report", "interactive")
"""Packages on top of everything: no package below imports them."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _face_names(package: str) -> set[str]:
    """Names a package face binds by its own imports (``modes`` of ``fjr_symbolic.sim`` is a function)."""
    path = MODULES.get(package)
    if path is None or path.name != "__init__.py":
        return set()
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {a.asname or a.name for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names}


def _imports(path: Path) -> list[str]:
    """Every ``fjr_symbolic`` module a file imports, at any depth (function bodies included)."""
    return imports_of(path.read_text(encoding="utf-8"), _module_name(path), path.name == "__init__.py")


def imports_of(text: str, me: str, is_package: bool) -> list[str]:
    """The ``fjr_symbolic`` imports of the source ``text`` of module ``me`` (relative ones resolved)."""
    tree = ast.parse(text)
    package = me if is_package else me.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                # ``from pkg import name`` takes the face's attribute when the face binds it, else the submodule
                out.append(full if full in MODULES and alias.name not in _face_names(base) else base)
        elif isinstance(node, ast.Import):
            out.extend(a.name for a in node.names)
    return [m for m in out if m.startswith("fjr_symbolic")]


def _resolve(name: str) -> str:
    while name not in MODULES:
        name = name.rpartition(".")[0]
    return name


def import_graph() -> dict[str, set[str]]:
    """Module -> the modules it imports.  A package face importing its own submodules is its
    definition, not a dependency (the submodules never import their face)."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        deps = {_resolve(m) for m in _imports(path)} - {name}
        if path.name == "__init__.py":
            deps = {d for d in deps if not d.startswith(name + ".")}
        graph[name] = deps
    return graph


def test_no_import_cycle_even_inside_functions() -> None:
    try:
        tuple(graphlib.TopologicalSorter(import_graph()).static_order())
    except graphlib.CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}")


def test_the_cycle_check_sees_an_import_inside_a_function() -> None:
    late = "def late():\n    if True:\n        from . import planar\n        return planar\n"
    found = imports_of(late, "fjr_symbolic.robot.drives", is_package=False)
    assert found == ["fjr_symbolic.robot.planar"]
    graph = import_graph()
    assert "fjr_symbolic.robot.drives" in graph["fjr_symbolic.robot.planar"]
    graph["fjr_symbolic.robot.drives"] |= {_resolve(m) for m in found}
    with pytest.raises(graphlib.CycleError):
        tuple(graphlib.TopologicalSorter(graph).static_order())


def test_submodules_never_import_their_own_face() -> None:
    bad = [f"{name} imports {dep}" for name, deps in import_graph().items() for dep in deps
           if MODULES[dep].name == "__init__.py" and name.startswith(dep + ".") and not name.endswith(".__main__")]
    assert not bad, bad


@pytest.mark.parametrize("branch", BRANCHES)
def test_branches_never_import_each_other(branch: str) -> None:
    bad = []
    for path in sorted((PKG / branch).rglob("*.py")):
        for mod in _imports(path):
            parts = mod.split(".")
            if len(parts) > 1 and parts[1] in BRANCHES + TOP and parts[1] != branch \
                    and parts[1] not in ALLOWED[branch]:
                bad.append(f"{path.name}: {mod}")
    assert not bad, bad


@pytest.mark.parametrize("below", ["robot", "model", "identify", "laws", "verify", "sim", "tune", "codegen",
                                   "target"])
def test_nothing_below_imports_the_top(below: str) -> None:
    bad = [f"{p.name}: {m}" for p in sorted((PKG / below).rglob("*.py")) for m in _imports(p)
           if m.split(".")[1:2] and m.split(".")[1] in TOP]
    assert not bad, bad


@pytest.mark.parametrize("package", ["cli", "report", "tune", "target", "interactive"])
def test_other_packages_are_reached_through_their_faces(package: str) -> None:
    bad = []
    for path in sorted((PKG / package).rglob("*.py")):
        for mod in _imports(path):
            parts = mod.split(".")
            if len(parts) > 2 and parts[1] in BRANCHES + ("report",) and parts[1] != package:
                bad.append(f"{path.name}: {mod}")
    assert not bad, bad


def test_compare_does_not_import_tune() -> None:
    code = ("import sys, fjr_symbolic.cli.compare_cmd as c; "
            "print(sorted(m for m in sys.modules if m.startswith('fjr_symbolic.tune')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_no_module_over_500_lines() -> None:
    long = {str(p.relative_to(PKG)): n for p in PKG.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500}
    assert not long, long
