"""The report's labels of estimated figures come from the constants the estimate uses (issue 23: the
cycle estimate's label was written as the literal "CPI 1.1-1.6 ... 168 MHz")."""

from __future__ import annotations

import pytest

from fjr_symbolic.report import stages
from fjr_symbolic.target import Board


def test_cycle_label_follows_the_cpi_range_and_the_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    label = stages.cycle_label(Board.CORTEX_M4)
    assert "(CPI 1.1-1.6)" in label and "168 MHz" in label
    monkeypatch.setitem(stages.CPI, Board.CORTEX_M4, (1.05, 2.0))
    monkeypatch.setitem(stages.CLOCK_HZ, Board.CORTEX_M4, 180e6)
    label = stages.cycle_label(Board.CORTEX_M4)
    assert "(CPI 1.05-2)" in label and "180 MHz" in label
