"""Evaluating the horizon for one or many parameter sets without per-step Python work.

:class:`~fjr_symbolic.functions.BufferedCall` (re-exported here) evaluates a Function through
``Function.buffer()`` on preallocated numpy arrays (no DM conversion, ~0.25 us call overhead).
:func:`mapped` gives the ``map(B, 'thread', threads)`` of the horizon: B parameter sets (gains, perturbed plants,
set points...) as the B columns of each input, evaluated on ``threads`` threads inside
CasADi (the pip wheel has no OpenMP; threads work, also for ``casadi.external``).
"""

from __future__ import annotations

import casadi as ca

from fjr_symbolic.functions import BufferedCall as BufferedCall  # re-exported (it lived here)

DEFAULT_THREADS = 2
"""Threads of a batch evaluation (the project's machines have 2 cores)."""


def mapped(fn: ca.Function, batch: int, threads: int = DEFAULT_THREADS) -> ca.Function:
    """``fn.map(batch, 'thread', threads)``: the B parameter sets side by side as columns."""
    if batch < 1:
        raise ValueError(f"batch size must be >= 1, got {batch}")
    if batch == 1:
        return fn
    return fn.map(batch, "thread", max(1, min(threads, batch)))
