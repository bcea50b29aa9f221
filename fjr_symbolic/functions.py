"""The one helper that makes named ``casadi.Function`` objects, and the fast way to call one.

Every Function of the workbench is made here, so that its inputs and outputs always carry
names: those names become the argument names of the generated C that the firmware sees.
:class:`BufferedCall` evaluates a Function on preallocated numpy arrays (``Function.buffer()``):
no DM conversion, which for a large output costs more than the evaluation (0.27 us a number).
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np


def named_function(
    name: str,
    inputs: Mapping[str, ca.SX | ca.MX],
    outputs: Mapping[str, ca.SX | ca.MX],
    **options: object,
) -> ca.Function:
    """Build a ``casadi.Function`` whose inputs and outputs are named.

    Parameters
    ----------
    name : str
        Function name (a valid C identifier: it becomes the generated symbol).
    inputs, outputs : Mapping[str, casadi.SX or casadi.MX]
        Ordered name -> symbolic expression.  Inputs must be purely symbolic.
    **options
        Passed to ``casadi.Function`` unchanged.

    Returns
    -------
    casadi.Function
    """
    for label in (name, *inputs, *outputs):
        if not label.isidentifier():
            raise ValueError(f"function {name!r}: {label!r} is not a valid C identifier")
    if set(inputs) & set(outputs):
        raise ValueError(f"function {name!r}: names used both as input and output: "
                         f"{sorted(set(inputs) & set(outputs))}")
    return ca.Function(name, list(inputs.values()), list(outputs.values()),
                       list(inputs), list(outputs), dict(options))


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
