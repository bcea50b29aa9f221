"""The linearisation sits below the branches and is the package's only one."""

from __future__ import annotations

import re

from repo_paths import PKG
from test_layering import import_graph

BELOW = {"model", "laws", "energy", "gains", "functions", "defaults", "errors", "checks", "robot", "linear"}
"""What ``fjr_symbolic.linear`` may import (the ground floor and the stages under the branches)."""


def test_linear_imports_nothing_above_the_laws() -> None:
    deps = {d for m, ds in import_graph().items() if m.startswith("fjr_symbolic.linear") for d in ds}
    assert deps and all(d.split(".")[1] in BELOW for d in deps), sorted(deps)
    users = {m.split(".")[1] for m, ds in import_graph().items() if any(d.startswith("fjr_symbolic.linear") for d in ds)}
    assert {"sim", "tune", "verify"} <= users


def test_one_linearise_in_the_package() -> None:
    found = [str(p.relative_to(PKG)) for p in PKG.rglob("*.py")
             for _ in re.finditer(r"^\s*def linearise\(", p.read_text(encoding="utf-8"), re.M)]
    assert found == ["linear/sampled.py"]
