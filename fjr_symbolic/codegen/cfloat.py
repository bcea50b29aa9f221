"""Single precision: make CasADi's generated C call only float math and use float literals.

CasADi's generated code calls ``sin``, ``cos``, ``sqrt``, ``fmin`` ... whatever
``casadi_real`` is, and writes literals such as ``2.1020000000000000e+01`` (a double).
With ``float`` data both promote every operation to double; on an FPU without double
support (Cortex-M4F) that means software double arithmetic (``__aeabi_f2d``, ``__aeabi_dmul``)
and the double libm.  :func:`to_single` rewrites the text: every C99 math call becomes its
``f`` variant and every floating literal gets the ``f`` suffix; :func:`check_single` proves
that nothing double is left (the tests also compile with ``-Wdouble-promotion``).
"""

from __future__ import annotations

import re

MATH_FUNCTIONS = (
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
    "atanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "sqrt", "cbrt", "pow", "hypot",
    "fabs", "fmin", "fmax", "fmod", "floor", "ceil", "round", "trunc", "copysign", "erf", "erfc",
    "remainder", "sincos",
)
"""The double-precision math functions of ``<math.h>`` CasADi may call (and glibc's ``sincos``)."""

_CALL = re.compile(r"(?<![\w.])(" + "|".join(MATH_FUNCTIONS) + r")\s*\(")
_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?![\w.])")
_DOUBLE_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?![\w.fF])")


def _strip_comments(code: str) -> str:
    return re.sub(r"/\*.*?\*/", "", code, flags=re.S)


def to_single(code: str) -> str:
    """Rewrite C code for ``float``: ``sin(`` -> ``sinf(``, ``2.5e+00`` -> ``2.5e+00f``.

    Comments are left alone.  The rewrite is purely lexical; the code must not already
    contain float calls or suffixed literals (CasADi's output does not).
    """
    parts = re.split(r"(/\*.*?\*/)", code, flags=re.S)
    for i in range(0, len(parts), 2):  # even entries are code, odd ones comments
        text = _CALL.sub(lambda m: m.group(1) + "f(", parts[i])
        parts[i] = _LITERAL.sub(lambda m: m.group(1) + "f", text)
    return "".join(parts)


def double_constructs(code: str) -> list[str]:
    """The double math calls and unsuffixed floating literals left in ``code`` (comments ignored)."""
    text = _strip_comments(code)
    return ([m.group(1) + "(" for m in _CALL.finditer(text)]
            + [m.group(1) for m in _DOUBLE_LITERAL.finditer(text)])


def check_single(code: str) -> None:
    """Raise ``RuntimeError`` if ``code`` still has a double math call or literal (a generator bug)."""
    left = double_constructs(code)
    if left:
        raise RuntimeError(f"single-precision C still has double constructs: {sorted(set(left))[:10]}")
