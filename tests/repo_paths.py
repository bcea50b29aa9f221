"""Paths of the repository that tests read (the tests live one or two folders below ``tests/``)."""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent
"""``tests/``."""
REPO = TESTS.parent
"""The repository root."""
DATA = TESTS / "data"
"""``tests/data/``: robot files, gains, logs and golden files of the tests."""
TUNING = REPO / "tuning"
"""``tuning/``: the shipped study files and tuned gains."""
NOTEBOOKS = REPO / "notebooks"
"""``notebooks/``."""
PKG = REPO / "fjr_symbolic"
"""The package's source folder."""
