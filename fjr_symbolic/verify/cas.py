"""SX -> SymPy translation and the zero test used by the exact obligations.

An identity is checked as a residual that must vanish: the CasADi expression is wrapped
in a Function whose inputs are its scalar symbols, the Function's algorithm (one
instruction per SX node) is replayed with SymPy objects, and the result is expanded
until it is structurally zero.  No printed formula is ever compared.

Nonsmooth nodes are translated faithfully (``fmin``/``fmax`` -> ``Min``/``Max``,
``fabs`` -> ``Abs``, ``sign`` -> ``sign``) or, with ``opaque_minmax=True``, each
``fmin``/``fmax`` node becomes a fresh atom: an identity that holds for every value of
``sat[...]`` (as (36)-(40) does) is then checked without expanding what is inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

_BINARY = {
    ca.OP_ADD: lambda a, b: a + b,
    ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b,
    ca.OP_DIV: lambda a, b: a / b,
    ca.OP_POW: lambda a, b: a ** b,
    ca.OP_CONSTPOW: lambda a, b: a ** b,
    ca.OP_ATAN2: sp.atan2,
    ca.OP_COPYSIGN: lambda a, b: sp.Abs(a) * sp.sign(b),
}
_UNARY = {
    ca.OP_ASSIGN: lambda a: a,
    ca.OP_NEG: lambda a: -a,
    ca.OP_SQ: lambda a: a ** 2,
    ca.OP_TWICE: lambda a: 2 * a,
    ca.OP_INV: lambda a: 1 / a,
    ca.OP_SQRT: sp.sqrt,
    ca.OP_SIN: sp.sin,
    ca.OP_COS: sp.cos,
    ca.OP_TAN: sp.tan,
    ca.OP_EXP: sp.exp,
    ca.OP_LOG: sp.log,
    ca.OP_TANH: sp.tanh,
    ca.OP_SINH: sp.sinh,
    ca.OP_COSH: sp.cosh,
    ca.OP_FABS: sp.Abs,
    ca.OP_SIGN: sp.sign,
    ca.OP_ATAN: sp.atan,
    ca.OP_ASIN: sp.asin,
    ca.OP_ACOS: sp.acos,
}


@dataclass(frozen=True)
class Translation:
    """SymPy images of SX expressions."""

    exprs: list
    """One SymPy expression per entry of the dense input (column-major)."""
    symbols: dict
    """SX symbol name -> SymPy symbol."""
    atoms: tuple
    """The opaque atoms made for ``fmin``/``fmax`` nodes (empty unless ``opaque_minmax``)."""


def _constant(value: float) -> sp.Expr:
    if value == int(value) and abs(value) < 2 ** 53:
        return sp.Integer(int(value))
    return sp.Rational(value)  # the exact binary value of the double


def to_sympy(expr: ca.SX, opaque_minmax: bool = False,
             positive: tuple[str, ...] = (), atoms: dict | None = None) -> Translation:
    """Translate a (matrix) SX expression into SymPy by replaying its algorithm.

    Parameters
    ----------
    expr : casadi.SX
        Any SX matrix; structural zeros become ``0``.
    opaque_minmax : bool
        Replace each ``fmin``/``fmax`` node by a fresh atom (identities that hold for any
        value of the saturation), instead of ``Min``/``Max``.
    positive : tuple of str
        Base names of SX symbols declared positive in SymPy (``"Kp"`` covers ``Kp_0``, ...).
    atoms : dict, optional
        SymPy expression -> symbol: any node whose image equals a key is replaced by the
        symbol as soon as it is computed (before SymPy can distribute a factor into it).

    Returns
    -------
    Translation
    """
    dense = ca.densify(ca.SX(expr))
    syms = ca.symvar(dense)
    fn = ca.Function("cas_translate", syms, [ca.vec(dense)])
    images = {}
    inputs = []
    for s in syms:
        name = base = s.name()
        pos = base in positive or base.rsplit("_", 1)[0] in positive
        while name in images:  # distinct SX symbols with one name stay distinct in SymPy
            name += "'"
        sym = sp.Symbol(name, real=True, positive=True) if pos else sp.Symbol(name, real=True)
        images[name] = sym
        inputs.append(sym)
    work: dict[int, sp.Expr] = {}
    out = [sp.Integer(0)] * dense.numel()
    opaque = []
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        i = fn.instruction_input(k)
        o = fn.instruction_output(k)
        if op == ca.OP_CONST:
            work[o[0]] = _constant(fn.instruction_constant(k))
        elif op == ca.OP_INPUT:
            work[o[0]] = inputs[i[0]]
        elif op == ca.OP_OUTPUT:
            out[o[1]] = work[i[0]]
        elif op in (ca.OP_FMIN, ca.OP_FMAX):
            if opaque_minmax:
                atom = sp.Symbol(f"minmax_{k}", real=True)
                opaque.append(atom)
                work[o[0]] = atom
            else:
                f = sp.Min if op == ca.OP_FMIN else sp.Max
                work[o[0]] = f(work[i[0]], work[i[1]])
        elif op in _BINARY:
            work[o[0]] = _BINARY[op](work[i[0]], work[i[1]])
        elif op in _UNARY:
            work[o[0]] = _UNARY[op](work[i[0]])
        elif op == ca.OP_IF_ELSE_ZERO:
            work[o[0]] = sp.Piecewise((work[i[1]], sp.Ne(work[i[0]], 0)), (0, True))
        elif op in (ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE):
            rel = {ca.OP_LT: sp.Lt, ca.OP_LE: sp.Le, ca.OP_EQ: sp.Eq, ca.OP_NE: sp.Ne}[op]
            work[o[0]] = sp.Piecewise((1, rel(work[i[0]], work[i[1]])), (0, True))
        else:
            raise NotImplementedError(f"SX operation {op} has no SymPy translation")
        if atoms and op not in (ca.OP_OUTPUT, ca.OP_INPUT, ca.OP_CONST):
            hit = atoms.get(work[o[0]])
            if hit is not None:
                work[o[0]] = hit
    return Translation(exprs=out, symbols=images, atoms=tuple(opaque))


def _pythagoras(e: sp.Expr) -> sp.Expr:
    """Reduce a trig polynomial modulo sin^2 + cos^2 = 1 (arguments already expanded)."""
    trig = sorted({a.args[0] for a in e.atoms(sp.sin, sp.cos)}, key=sp.default_sort_key)
    if not trig:
        return e
    s_sym = [sp.Dummy(f"s{j}") for j in range(len(trig))]
    c_sym = [sp.Dummy(f"c{j}") for j in range(len(trig))]
    rep = {}
    for x, s, c in zip(trig, s_sym, c_sym):
        rep[sp.sin(x)] = s
        rep[sp.cos(x)] = c
    poly_expr = sp.expand(e.xreplace(rep))
    if poly_expr == 0:
        return sp.Integer(0)
    _, rest = sp.reduced(poly_expr, [s ** 2 + c ** 2 - 1 for s, c in zip(s_sym, c_sym)], *s_sym, *c_sym)
    return sp.expand(rest)


def is_zero(e: sp.Expr) -> bool:
    """Whether ``e`` simplifies to 0: expand, then expand_trig, then Pythagoras, then cancel."""
    e = sp.expand(e)
    if e == 0:
        return True
    e = sp.expand(sp.expand_trig(e))
    if e == 0:
        return True
    num = sp.numer(sp.together(e))
    num = sp.expand(num)
    if num == 0:
        return True
    try:
        return _pythagoras(num) == 0
    except (sp.PolynomialError, sp.CoercionFailed, NotImplementedError):  # pragma: no cover
        return False


def exact_zero(expr: ca.SX, opaque_minmax: bool = False, positive: tuple[str, ...] = (),
               atoms: tuple[ca.SX, ...] = ()) -> tuple[bool, int]:
    """Whether every entry of ``expr`` is identically zero; also the number of nonzero entries.

    ``atoms`` are scalar subexpressions (e.g. the energy H) first replaced by fresh symbols
    wherever their SymPy image occurs: an expression that vanishes for a free atom also
    vanishes for the atom's value (sound), and far less has to be expanded.  An entry
    that is not zero with the atoms is retried without them.
    """
    rep = {}
    if atoms:
        imgs = to_sympy(ca.vertcat(*(ca.SX(a) for a in atoms)), opaque_minmax=opaque_minmax,
                        positive=positive).exprs
        rep = {img: sp.Symbol(f"atom_{j}", real=True) for j, img in enumerate(imgs) if not img.is_Atom}
    tr = to_sympy(expr, opaque_minmax=opaque_minmax, positive=positive, atoms=rep)
    plain = None
    bad = 0
    for k, e in enumerate(tr.exprs):
        if is_zero(e):
            continue
        if rep:  # retry with the atoms expanded
            plain = plain or to_sympy(expr, opaque_minmax=opaque_minmax, positive=positive)
            if is_zero(plain.exprs[k]):
                continue
        bad += 1
    return bad == 0, bad
