"""Collect the controller's casadi Functions, generate them with one options object, post-process.

For a law that reads q_bar (PBC-LSE (29), PBC (28), pd_qbar, torque_fb, a user law reading
``s.qbar``) two SX Functions are built, each with CasADi's common-subexpression elimination:

``fjr_cg_newton(theta, qbar) -> (qbar_next, step_norm)``
    one Newton iteration (11), ``q_j = q_{j-1} - J_t(q_{j-1})^{-1}(g(q_{j-1}) - tau_c(theta - q_{j-1}))``;
``fjr_cg_law(q, theta, dq, dtheta, ep, qbar, qd, gains...) -> (tau, ep_dot)``
    the law (e.g. (29) with the proxy (25)) at a given q_bar, ``ep`` its state.

Every other law (EGC (52), PID (53), pd_cgc, pd_ogc, lqr, a user law without q_bar) is one
straight-line kernel ``fjr_cg_law(q, theta, dq, dtheta, z, qd, params...) -> (tau, z_dot)`` (its
parameters: the gains, or LQR's designed L), wrapped by the direct template.

The wrapper (:mod:`fjr_symbolic.codegen.templates`) runs the Newton iteration in a loop
bounded by the generation-time constant ``FJR_NEWTON_CAP`` that stops at the paper's rule
``||q_j - q_{j-1}|| < e``, exactly as :func:`fjr_symbolic.energy.newton_qbar` unrolls it,
so a warm-started tick pays for one or two iterations instead of the worst case.  (One
Function for Newton and law would share nothing: the law's trigonometry is at the final
iterate and at q, the iterations' at the earlier iterates.)  Their sin/cos are then lifted to
inputs (:mod:`fjr_symbolic.codegen.trig`) so that the wrapper can carry them from one point
to the next, plus a third kernel ``fjr_cg_angles`` gives the trigonometric arguments.

CasADi's text is post-processed (:func:`casadi_c_source`): only the computational kernels
and the helpers they call are kept, all with internal linkage (the firmware sees the
``fjr_*`` API only); their unused ``iw``/``w``/``mem`` parameters are marked ``(void)`` so the
code passes ``-Wall -Wextra -Werror -pedantic``; the null-pointer tests of arguments and
results are dropped (the wrapper always passes all of them); ``casadi_real`` becomes ``fjr_real``; in
single precision every math call and literal becomes float (:mod:`fjr_symbolic.codegen.cfloat`).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import casadi as ca

from fjr_symbolic.codegen.cfloat import check_single, to_single
from fjr_symbolic.codegen.options import CodegenOptions, Precision
from fjr_symbolic.codegen.trig import lift_trig
from fjr_symbolic.energy import static_residual
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import LawLike, ProxyScheme, law_signals, law_spec
from fjr_symbolic.model import FJRModel

CASADI_OPTIONS: dict[str, object] = {
    "with_header": False, "with_export": False, "casadi_real": "fjr_real", "casadi_int": "int",
    "include_math": False,
}
"""The one options object of ``casadi.CodeGenerator`` (the wrapper includes ``<math.h>`` itself)."""


@dataclass(frozen=True)
class Kernel:
    """One generated CasADi kernel as the wrapper calls it."""

    name: str
    """C name of the kernel (internal linkage), e.g. ``fjr_cg_law``."""
    inputs: tuple[str, ...]
    """Input names in argument order."""
    outputs: tuple[str, ...]
    """Output names in result order."""
    sz_arg: int
    """Length of the ``arg`` pointer array [-]."""
    sz_res: int
    """Length of the ``res`` pointer array [-]."""
    sz_iw: int
    """Integer work entries the generated code needs (0: pass a null pointer) [-]."""
    sz_w: int
    """Real work entries the generated code needs (0: pass a null pointer) [-]."""


@dataclass(frozen=True)
class CasadiCode:
    """Post-processed CasADi C and the kernels it defines."""

    source: str
    """C text: static helper functions and kernels, ``fjr_real`` typed."""
    kernels: dict[str, Kernel]
    """Kernel name -> :class:`Kernel`."""
    n_angles: int = 0
    """Number of trigonometric arguments (length of ``fjr_cg_angles``'s output) [-]."""


def controller_functions(model: FJRModel, law: LawLike) -> list[ca.Function]:
    """The named, CSE'd SX Functions of the controller: one Newton step (11) and the law, or the law alone.

    Parameters
    ----------
    model : FJRModel
        Numeric model of the robot (baked into the code).
    law : LawSpec, LawName or str
        Any law (a proxy law with the explicit proxy (25)).
    """
    spec = law_spec(law)
    n = model.n
    sig = law_signals(model, spec)
    params = {k: sig.gains[k] for k in spec.param_sizes}
    if not spec.uses_qbar:
        out = spec.expr(model, sig, ProxyScheme.EXPLICIT)
        inputs = {"q": sig.q, "theta": sig.theta, "dq": sig.dq, "dtheta": sig.dtheta, "z": sig.z, "qd": sig.qd,
                  **params}
        return [named_function("fjr_cg_law", inputs, {"tau": ca.SX(out.tau), "z_dot": ca.SX(out.z_dot)}, cse=True)]
    theta, qbar = ca.SX.sym("theta", n), ca.SX.sym("qbar", n)
    # The same expression as one unrolled iteration of fjr_symbolic.energy.newton_qbar.
    step = -ca.solve(model.J_t(qbar), static_residual(model, qbar, theta))
    newton = named_function("fjr_cg_newton", {"theta": theta, "qbar": qbar},
                            {"qbar_next": qbar + step, "step_norm": ca.norm_2(step)}, cse=True)
    out = spec.expr(model, sig, ProxyScheme.EXPLICIT)
    inputs = {"q": sig.q, "theta": sig.theta, "dq": sig.dq, "dtheta": sig.dtheta, "ep": sig.z,
              "qbar": sig.qbar, "qd": sig.qd, **params}
    law_fn = named_function("fjr_cg_law", inputs, {"tau": ca.SX(out.tau), "ep_dot": ca.SX(out.z_dot)}, cse=True)
    return [newton, law_fn]


_FUNC_START = re.compile(r"^(static\s+)?([A-Za-z_][\w\s\*]*?)\b([A-Za-z_]\w*)\s*\(([^)]*)\)\s*\{")


def _blocks(text: str) -> list[tuple[str, str]]:
    """Top-level function definitions of CasADi's output as (name, text)."""
    lines = text.splitlines()
    out: list[tuple[str, str]] = []
    i = 0
    while i < len(lines):
        m = _FUNC_START.match(lines[i])
        if not m or lines[i].startswith("#"):
            i += 1
            continue
        start = i
        if lines[i].rstrip().endswith("}") and lines[i].count("{") == lines[i].count("}"):
            end = i
        else:
            end = i + 1
            while end < len(lines) and lines[end] != "}":
                end += 1
        comment = lines[start - 1] if start > 0 and lines[start - 1].startswith("/*") else None
        body = "\n".join(([comment] if comment else []) + lines[start:end + 1])
        out.append((m.group(3), body))
        i = end + 1
    return out


def _mark_unused(block: str) -> str:
    """Insert ``(void)p;`` for each unused parameter of a kernel (CasADi's -Wextra issue)."""
    lines = block.splitlines()
    head = next(k for k, line in enumerate(lines) if _FUNC_START.match(line))
    start = _FUNC_START.match(lines[head])
    assert start is not None  # found by the same pattern just above
    params = [p.split()[-1].lstrip("*") for p in start.group(4).split(",")]
    body = "\n".join(lines[head + 1:])
    unused = [p for p in params if not re.search(rf"\b{p}\b", body)]
    k = head + 1
    while k < len(lines) and re.match(r"^\s+(fjr_real|int|const)\b[^=(]*;$", lines[k]):
        k += 1
    return "\n".join(lines[:k] + [f"  (void){p};" for p in unused] + lines[k:])


def casadi_c_source(functions: list[ca.Function], precision: Precision) -> CasadiCode:
    """Generate ``functions`` with one ``casadi.CodeGenerator`` and post-process the text.

    Returns
    -------
    CasadiCode
        Static kernels named as the Functions, the static helpers they call, work sizes.

    Raises
    ------
    RuntimeError
        If CasADi's output has a shape this post-processor does not know (a CasADi upgrade).
    """
    cg = ca.CodeGenerator("fjr_cg", dict(CASADI_OPTIONS))
    for f in functions:
        cg.add(f)
    text = cg.dump()
    text = re.sub(r"\bcasadi_real\b", "fjr_real", text)
    text = re.sub(r"\bcasadi_int\b", "int", text)
    blocks = dict(_blocks(text))
    kernels: dict[str, Kernel] = {}
    kept: dict[str, str] = {}
    for f in functions:
        name = f.name()
        wrapper = blocks.get(name, "")
        m = re.search(r"return (casadi_f\d+)\(arg, res, iw, w, mem\);", wrapper)
        work = re.findall(r"\*sz_(arg|res|iw|w) = (\d+);", blocks.get(f"{name}_work", ""))
        if not m or len(work) != 4:
            raise RuntimeError(f"unexpected CasADi output for {name}: no kernel call or work sizes")
        sizes = {k: int(v) for k, v in work}
        kernels[name] = Kernel(name, tuple(f.name_in()), tuple(f.name_out()), sizes["arg"], sizes["res"],
                               sizes["iw"], sizes["w"])
        kernel = blocks[m.group(1)].replace(f"{m.group(1)}(", f"{name}(", 1)
        kept[name] = _mark_unused(kernel)
    # Helpers (casadi_sq, casadi_fmin, ...) that the kernels call, transitively, made static.
    helpers: dict[str, str] = {}
    pending = "\n".join(kept.values())
    while True:
        new = {h for h in re.findall(r"\b(casadi_\w+)\s*\(", pending) if h not in helpers and h in blocks}
        if not new:
            break
        for h in sorted(new):
            helpers[h] = "static " + blocks[h] if not blocks[h].startswith("static") else blocks[h]
        pending = "\n".join(helpers[h] for h in new)
    source = "\n\n".join([*(helpers[h] for h in sorted(helpers)), *kept.values()]) + "\n"
    # casadi_fmin/fmax: CasADi's own pre-C99 form (a comparison) instead of a libm call; it
    # equals fmin/fmax for numbers and propagates a NaN (which the wrapper then reports).
    source, count = re.subn(r"/\* Pre-c99 compatibility \*/\n#if __STDC_VERSION__ < 199901L\n"
                            r"(  return x[<>]y \? x : y;)\n#else\n  return fm(?:in|ax)\(x, y\);\n#endif\n",
                            r"\1\n", source)
    if count != sum(h in helpers for h in ("casadi_fmin", "casadi_fmax")):
        raise RuntimeError("unexpected form of CasADi's fmin/fmax helpers")
    unknown = set(re.findall(r"\bcasadi_\w+", re.sub(r"/\*.*?\*/", "", source, flags=re.S))) - set(helpers)
    if unknown:
        raise RuntimeError(f"generated kernels reference CasADi symbols that were not kept: {sorted(unknown)}")
    # The wrapper always passes every argument and result, so CasADi's null-pointer tests
    # (``arg[i]? arg[i][j] : 0``, ``if (res[i]!=0)``) are dead code: drop them.
    source = re.sub(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0", r"arg[\1][\2]", source)
    source = re.sub(r"if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)", r"\2", source)
    if re.search(r"arg\[\d+\]\?|res\[\d+\]!=0", source):
        raise RuntimeError("unexpected CasADi argument or result test left in the kernels")
    if precision is Precision.SINGLE:
        source = to_single(source)
        check_single(source)
    return CasadiCode(source=source, kernels=kernels)


def generate_kernels(model: FJRModel, options: CodegenOptions) -> CasadiCode:
    """The post-processed CasADi C of the controller for ``model`` and ``options``.

    Kernels of a law that reads q_bar: ``fjr_cg_angles`` (the trigonometric arguments),
    ``fjr_cg_newton`` and ``fjr_cg_law`` with their sin/cos lifted to inputs
    (:mod:`fjr_symbolic.codegen.trig`).  (A single kernel for the whole warm-started tick was
    tried: fewer instructions, but slower on x86-64 at -O2, 156-170 ns vs 147 ns, from register
    pressure in one long block.)  Of any other law: ``fjr_cg_law`` alone (nothing to share).
    """
    functions = controller_functions(model, options.law)
    if not law_spec(options.law).uses_qbar:
        return casadi_c_source(functions, options.precision)
    lifted = lift_trig(functions)
    code = casadi_c_source([lifted.angles, *lifted.functions], options.precision)
    return dataclasses.replace(code, n_angles=int(lifted.angles.size1_out(0)))
