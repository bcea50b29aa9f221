"""Trigonometry as kernel inputs, so the wrapper can reuse sin/cos across Newton and the law.

libm's ``sincos`` is two thirds of a naive controller call (measured with callgrind; README,
"Dropping the C into firmware").  A Newton iteration
(11) evaluates sin/cos at the link angles of q_{j-1}, the law at those of q_bar and of q;
these points are close to each other (a warm-started Newton step is ~1e-3 rad, the spring
deflection q - q_bar ~1e-1 rad).  :func:`lift_trig` rewrites a CSE'd SX Function so that
every ``sin(a)`` / ``cos(a)`` whose argument depends on one joint-vector input ``X`` only
(``q`` or ``qbar``) reads ``sin_X[j]`` / ``cos_X[j]`` instead, with ``a = angles(X)[j]`` for
one shared Function ``angles`` (the planar chain's absolute link angles).  The wrapper
then gets sin/cos at a new point from the old one by the angle-addition formulas with a
Taylor series of the (small) difference, and calls libm only when the difference is large.

The rewrite is checked numerically against the original Function when it is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fjr_symbolic.functions import named_function

_TRIG = (ca.OP_SIN, ca.OP_COS)

SHIFT_TINY = 1.0 / 512
"""Below this |d| [rad] the shortest Taylor series is used (a warm-started Newton step)."""
SHIFT_SMALL = 1.0 / 32
"""Below this |d| [rad] the short Taylor series is used."""
SHIFT_MAX = 0.25
"""Below this |d| [rad] the long Taylor series is used (a spring deflection q - q_bar); above, libm."""

TERMS = {("double", "tiny"): (2, 3), ("double", "small"): (3, 4), ("double", "large"): (6, 7),
         ("float", "tiny"): (1, 2), ("float", "small"): (2, 2), ("float", "large"): (3, 4)}
"""(c_type, tier) -> terms of the Taylor series of sin d (odd powers from d^3) and cos d - 1
(even powers from d^2) for |d| below the tier's bound: truncation < 1e-18 (double) or
< 1e-10 (float), far below the rounding of the type (checked by the tests)."""


def taylor_coefficients(c_type: str, tier: str) -> tuple[list[float], list[float]]:
    """Coefficients of ``sin d = d (1 + d^2 (s_1 + d^2 (s_2 ...)))`` and ``cos d - 1 = d^2 (c_1 + ...)``."""
    n_sin, n_cos = TERMS[(c_type, tier)]
    return ([(-1) ** k / math.factorial(2 * k + 1) for k in range(1, n_sin + 1)],
            [(-1) ** k / math.factorial(2 * k) for k in range(1, n_cos + 1)])


def shift_sx(s0: ca.SX, c0: ca.SX, d: ca.SX, c_type: str, tier: str) -> tuple[ca.SX, ca.SX]:
    """sin/cos at ``a + d`` from ``s0 = sin a``, ``c0 = cos a`` (SX; the C wrapper's formula)."""
    sin_c, cos_c = taylor_coefficients(c_type, tier)
    d2 = d * d
    sp, cp = ca.SX(sin_c[-1]), ca.SX(cos_c[-1])
    for c in reversed(sin_c[:-1]):
        sp = c + d2 * sp
    for c in reversed(cos_c[:-1]):
        cp = c + d2 * cp
    sd, cm = d * (1 + d2 * sp), d2 * cp
    return s0 + (s0 * cm + c0 * sd), c0 + (c0 * cm - s0 * sd)


@dataclass(frozen=True)
class LiftedTrig:
    """The rewritten Functions and the shared angle map."""

    angles: ca.Function
    """``fjr_cg_angles(x[n]) -> a[m]``: the trigonometric arguments as functions of a joint vector."""
    functions: list[ca.Function]
    """The input Functions with extra inputs ``sin_X``, ``cos_X`` (length m) for each lifted X."""
    lifted: dict[str, tuple[str, ...]]
    """Function name -> the joint-vector inputs whose trigonometry was lifted."""


def _walk(f: ca.Function, on_trig):
    """Rebuild ``f``'s outputs from its instruction list; ``on_trig(op, arg, deps)`` may replace a sin/cos."""
    inputs = f.sx_in()
    work: dict[int, tuple[ca.SX, int]] = {}
    outputs = [ca.SX.zeros(f.sparsity_out(i)) for i in range(f.n_out())]
    for k in range(f.n_instructions()):
        op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[outs[0]] = (inputs[ins[0]].nz[ins[1]], 1 << ins[0])
        elif op == ca.OP_OUTPUT:
            outputs[outs[0]].nz[outs[1]] = work[ins[0]][0]
        elif op == ca.OP_CONST:
            work[outs[0]] = (ca.SX(f.instruction_constant(k)), 0)
        elif len(ins) == 1:
            arg, deps = work[ins[0]]
            replaced = on_trig(op, arg, deps) if op in _TRIG else None
            work[outs[0]] = (replaced, deps) if replaced is not None else (ca.SX.unary(op, arg), deps)
        elif len(ins) == 2:
            (x, dx), (y, dy) = work[ins[0]], work[ins[1]]
            work[outs[0]] = (ca.SX.binary(op, x, y), dx | dy)
        else:
            raise RuntimeError(f"{f.name()}: instruction {k} with {len(ins)} inputs is not supported")
    return outputs


def lift_trig(functions: list[ca.Function], joint_inputs: tuple[str, ...] = ("q", "qbar"),
              seed: int = 0) -> LiftedTrig:
    """Lift the sin/cos of joint-vector inputs of ``functions`` out as inputs.

    Parameters
    ----------
    functions : list of casadi.Function
        SX Functions (CSE'd) of the controller.
    joint_inputs : tuple of str
        Input names that are joint vectors of length n (link angles).
    seed : int
        Seed of the numerical matching of arguments and of the self-check.

    Returns
    -------
    LiftedTrig
    """
    n = int(next(f.size1_in(f.index_in(x)) for f in functions for x in joint_inputs if x in f.name_in()))
    x = ca.SX.sym("x", n)
    rng = np.random.default_rng(seed)
    probes = rng.uniform(-np.pi, np.pi, (n, 4))
    angles: list[ca.SX] = []
    values: list[np.ndarray] = []

    def index_of(arg_x: ca.SX) -> int:
        v = np.array(ca.Function("a", [x], [arg_x]).map(probes.shape[1])(probes)).ravel()
        for j, w in enumerate(values):
            if np.allclose(v, w, rtol=1e-14, atol=1e-14):
                return j
        angles.append(arg_x)
        values.append(v)
        return len(angles) - 1

    def lifted_inputs(f: ca.Function) -> dict[int, str]:
        return {f.index_in(name): name for name in joint_inputs if name in f.name_in()}

    def as_x(f: ca.Function, arg: ca.SX, i: int) -> ca.SX:
        return ca.substitute([arg], [f.sx_in(i)], [x])[0]

    # Pass 1: collect the arguments (so every Function sees the same m).
    for f in functions:
        lift = lifted_inputs(f)

        def collect(op, arg, deps, f=f, lift=lift):
            for i in lift:
                if deps == 1 << i:
                    index_of(as_x(f, arg, i))
            return None

        _walk(f, collect)
    m = len(angles)
    out_functions, lifted = [], {}
    for f in functions:
        lift = lifted_inputs(f)
        syms = {i: (ca.SX.sym(f"sin_{name}", m), ca.SX.sym(f"cos_{name}", m)) for i, name in lift.items()}

        def replace(op, arg, deps, f=f, lift=lift, syms=syms):
            for i in lift:
                if deps == 1 << i:
                    j = index_of(as_x(f, arg, i))
                    return syms[i][0][j] if op == ca.OP_SIN else syms[i][1][j]
            return None

        outs = _walk(f, replace)
        if len(angles) != m:
            raise RuntimeError("trigonometric arguments changed between passes")
        inputs = {name: f.sx_in(i) for i, name in enumerate(f.name_in())}
        for i, name in lift.items():
            inputs[f"sin_{name}"], inputs[f"cos_{name}"] = syms[i]
        g = named_function(f.name(), inputs, dict(zip(f.name_out(), outs)), cse=True)
        _self_check(f, g, lift, angles, x, rng)
        out_functions.append(g)
        lifted[f.name()] = tuple(lift.values())
    angle_fn = named_function("fjr_cg_angles", {"x": x}, {"a": ca.vertcat(*angles) if angles else ca.SX(0, 1)},
                              cse=True)
    return LiftedTrig(angles=angle_fn, functions=out_functions, lifted=lifted)


def _self_check(f: ca.Function, g: ca.Function, lift: dict[int, str], angles: list[ca.SX], x: ca.SX,
                rng: np.random.Generator) -> None:
    """The lifted Function with exact sin/cos inputs must equal the original (a generator bug otherwise)."""
    angle_fn = ca.Function("angles", [x], [ca.vertcat(*angles) if angles else ca.SX(0, 1)])
    for _ in range(3):
        args = [rng.uniform(-1.0, 1.0, f.sparsity_in(i).shape) + 0.5 for i in range(f.n_in())]
        extra = []
        for i in lift:
            a = np.array(angle_fn(args[i])).ravel()
            extra += [np.sin(a), np.cos(a)]
        want = [np.array(v) for v in f(*args)] if f.n_out() > 1 else [np.array(f(*args))]
        got = [np.array(v) for v in g(*args, *extra)] if g.n_out() > 1 else [np.array(g(*args, *extra))]
        for w, v in zip(want, got):
            if not np.allclose(w, v, rtol=1e-10, atol=1e-10):
                raise RuntimeError(f"{f.name()}: lifting sin/cos changed the result ({w.ravel()} vs {v.ravel()})")
