"""The Pareto filter used to inspect the tuning trade-offs (notebook 03)."""

from __future__ import annotations

import numpy as np

from fjr_symbolic.tune.report import pareto_mask


def test_pareto_mask_on_known_points():
    pts = np.array([[1.0, 5.0], [2.0, 2.0], [5.0, 1.0], [3.0, 3.0], [2.0, 2.0], [1.0, np.inf]])
    mask = pareto_mask(pts)
    # (3, 3) is dominated by (2, 2); (1, inf) by (1, 5); the duplicate (2, 2) pair dominates neither
    assert mask.tolist() == [True, True, True, False, True, False]


def test_single_point_and_all_equal():
    assert pareto_mask(np.array([[1.0, 2.0, 3.0]])).tolist() == [True]
    assert pareto_mask(np.ones((3, 2))).all()
