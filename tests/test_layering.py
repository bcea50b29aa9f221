"""The data flow of the README holds in the imports: branches never import each other, faces are used."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "fjr_symbolic"
BRANCHES = ("verify", "sim", "tune", "codegen")
ALLOWED = {"verify": set(), "codegen": set(), "sim": set(), "tune": {"sim"}}
"""Branch -> the other branches it may import (tuning sits downstream of the simulator)."""


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.append(node.module)
        elif isinstance(node, ast.Import):
            out.extend(a.name for a in node.names)
    return [m for m in out if m.startswith("fjr_symbolic")]


@pytest.mark.parametrize("branch", BRANCHES)
def test_branches_never_import_each_other(branch: str) -> None:
    bad = []
    for path in sorted((PKG / branch).glob("*.py")):
        for mod in _imports(path):
            parts = mod.split(".")
            if len(parts) > 1 and parts[1] in BRANCHES + ("cli", "report") and parts[1] != branch \
                    and parts[1] not in ALLOWED[branch]:
                bad.append(f"{path.name}: {mod}")
    assert not bad, bad


@pytest.mark.parametrize("package", ["cli", "report", "tune", "pil.py"])
def test_other_packages_are_reached_through_their_faces(package: str) -> None:
    bad = []
    paths = [PKG / package] if package.endswith(".py") else sorted((PKG / package).glob("*.py"))
    for path in paths:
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
