"""Evaluating the horizon for one or many parameter sets without per-step Python work.

:class:`BufferedCall` evaluates a Function through ``Function.buffer()`` on preallocated
numpy arrays (no DM conversion, ~0.25 us call overhead).  :func:`mapped` gives the
``map(B, 'thread', threads)`` of the horizon: B parameter sets (gains, perturbed plants,
set points...) as the B columns of each input, evaluated on ``threads`` threads inside
CasADi (the pip wheel has no OpenMP; threads work, also for ``casadi.external``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

DEFAULT_THREADS = 2
"""Threads of a batch evaluation (the project's machines have 2 cores)."""


class BufferedCall:
    """Evaluate ``fn`` on preallocated 1-D buffers (column-major, as CasADi stores them).

    Parameters
    ----------
    fn : casadi.Function
        Dense inputs and outputs.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self._buf, self._eval = fn.buffer()
        self.inputs = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.outputs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self.inputs):
            self._buf.set_arg(i, a.data)
        for i, a in enumerate(self.outputs):
            self._buf.set_res(i, a.data)
        self._index = {name: i for i, name in enumerate(fn.name_in())}
        self._out_index = {name: i for i, name in enumerate(fn.name_out())}

    def set(self, name: str, columns: np.ndarray) -> None:
        """Write input ``name``; ``columns`` is (rows,) for every column or (rows, ncols)."""
        i = self._index[name]
        rows, cols = self.fn.size_in(i)
        value = np.asarray(columns, dtype=float)
        if value.ndim <= 1:
            value = value.reshape(-1, 1)
        if value.ndim == 2 and value.shape[0] == rows and value.shape[1] == 1:
            value = np.broadcast_to(value, (rows, cols))
        if value.shape != (rows, cols):
            raise ValueError(f"input {name}: expected shape {(rows, cols)}, got {value.shape}")
        self.inputs[i][:] = value.ravel(order="F")

    def __call__(self) -> None:
        """Evaluate; results are in :meth:`get`."""
        self._eval()
        status = self._buf.ret()
        if status != 0:
            raise RuntimeError(f"{self.fn.name()} returned status {status}")

    def get(self, name: str) -> np.ndarray:
        """Output ``name`` as a (rows, cols) array view (Fortran order)."""
        i = self._out_index[name]
        rows, cols = self.fn.size_out(i)
        return self.outputs[i].reshape(cols, rows).T


def mapped(fn: ca.Function, batch: int, threads: int = DEFAULT_THREADS) -> ca.Function:
    """``fn.map(batch, 'thread', threads)``: the B parameter sets side by side as columns."""
    if batch < 1:
        raise ValueError(f"batch size must be >= 1, got {batch}")
    if batch == 1:
        return fn
    return fn.map(batch, "thread", max(1, min(threads, batch)))
