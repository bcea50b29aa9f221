"""The one helper that makes named ``casadi.Function`` objects.

Every Function of the workbench is made here, so that its inputs and outputs always carry
names: those names become the argument names of the generated C that the firmware sees.
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca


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
