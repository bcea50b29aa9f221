"""``fjr_controller.c``: the CasADi kernels plus the thin wrapper around them.

The wrapper validates parameters and inputs (comparisons and ``x - x`` tests only, no libm),
runs Newton (11) in a loop bounded by the compile-time constant ``FJR_NEWTON_CAP`` with the
paper's stopping rule, carries sin/cos of the link angles from one point to the next
(:mod:`fjr_symbolic.codegen.trig`: angle addition with a Taylor series of the difference,
libm only for a large difference or a refresh), calls the law kernel, saturates and updates
``e_p``.  No heap, no I/O, no static mutable data; work arrays live on the stack with sizes
fixed at generation time.

The C text is the template ``c_templates/fjr_controller.in.c`` (``@NAME@`` placeholders,
:mod:`fjr_symbolic.codegen.render`); the parameter checks and defaults come from the
``fjr_params`` layout (:mod:`fjr_symbolic.codegen.layout`).
"""

from __future__ import annotations

from fjr_symbolic.codegen.emit import Kernel
from fjr_symbolic.codegen.layout import ParamLayout, c_checks, c_defaults
from fjr_symbolic.codegen.render import render
from fjr_symbolic.codegen.templates import HeaderInfo, banner_values, c_literal
from fjr_symbolic.codegen.trig import SHIFT_MAX, SHIFT_SMALL, SHIFT_TINY, TERMS, taylor_coefficients

__all__ = ["SHIFT_MAX", "SHIFT_SMALL", "SHIFT_TINY", "TERMS", "TRIG_REFRESH", "direct_wrapper", "trig_polynomials",
           "wrapper"]

TRIG_REFRESH = {"double": 64, "float": 16}
"""Ticks after which ``fjr_step`` recomputes the cached sin/cos with libm (bounds the drift)."""


def _horner(coeffs: list[float], c_type: str) -> str:
    """``c0 + d2 * (c1 + d2 * (...))`` with C literals."""
    text = c_literal(coeffs[-1], c_type)
    for c in reversed(coeffs[:-1]):
        text = f"{c_literal(c, c_type)} + d2 * ({text})"
    return text


def trig_polynomials(c_type: str, tier: str) -> tuple[str, str]:
    """C expressions of sin d and cos d - 1 in ``d``, ``d2`` for the ``"tiny"``, ``"small"`` or ``"large"`` bound."""
    sin_c, cos_c = taylor_coefficients(c_type, tier)
    return f"d * (1 + d2 * ({_horner(sin_c, c_type)}))", f"d2 * ({_horner(cos_c, c_type)})"


def _work_decls(k: Kernel) -> tuple[str, str]:
    """Stack declarations of a kernel's work arrays and the argument text to pass them."""
    decls = [f"    const fjr_real *arg[{k.sz_arg}];", f"    fjr_real *res[{k.sz_res}];"]
    iw, w = "0", "0"
    if k.sz_iw:
        decls.append(f"    int iw[{k.sz_iw}];")
        iw = "iw"
    if k.sz_w:
        decls.append(f"    fjr_real w[{k.sz_w}];")
        w = "w"
    return "\n".join(decls), f"arg, res, {iw}, {w}, 0"


def _kernel_args(k: Kernel, local: dict[str, str], layout: ParamLayout, indent: str = "    ") -> str:
    """Assignments of a kernel's ``arg`` pointers; inputs not in ``local`` are ``fjr_params``
    fields: ``p->name`` (an array) or ``&p->name`` (a scalar)."""
    scalar = {f.name for f in layout.fields if not f.vector and not f.matrix}
    return "\n".join(f"{indent}arg[{i}] = {local.get(name, ('&p->' if name in scalar else 'p->') + name)};"
                     for i, name in enumerate(k.inputs))


def direct_wrapper(info: HeaderInfo, kernels: dict[str, Kernel], casadi_source: str) -> str:
    """``fjr_controller.c`` of a law without (11): the law kernel and the direct wrapper
    (``c_templates/fjr_controller_direct.in.c``)."""
    ct = info.c_type
    law = kernels["fjr_cg_law"]
    decl, call = _work_decls(law)
    return render("fjr_controller_direct.in.c", {
        **banner_values(info), "LAW": info.law, "FLOATNOTE": ", float math and literals" if ct == "float" else "",
        "CASADI": casadi_source, **c_checks(info.layout), "ARRAY_HELPERS": render("array_helpers.in.c", {}),
        "DEFAULTS": c_defaults(info.layout, info.defaults, lambda x: c_literal(x, ct)),
        "LAW_ARGS": _kernel_args(law, {"q": "q", "theta": "theta", "dq": "dq", "dtheta": "dtheta", "z": "z"},
                                 info.layout),
        "LAW_DECL": decl, "LAW_CALL": call})


def wrapper(info: HeaderInfo, kernels: dict[str, Kernel], casadi_source: str, n_angles: int) -> str:
    """``fjr_controller.c`` for ``info`` with the post-processed CasADi kernels."""
    if "fjr_cg_newton" not in kernels:
        return direct_wrapper(info, kernels, casadi_source)
    if n_angles < 1:
        raise RuntimeError("the model has no trigonometric arguments to lift (not a planar chain?)")
    ct = info.c_type
    angles, newton, law = kernels["fjr_cg_angles"], kernels["fjr_cg_newton"], kernels["fjr_cg_law"]
    sin_tiny, cos_tiny = trig_polynomials(ct, "tiny")
    sin_small, cos_small = trig_polynomials(ct, "small")
    sin_large, cos_large = trig_polynomials(ct, "large")
    repl = {
        **banner_values(info), "LAW": info.law, "FLOATNOTE": ", float math and literals" if ct == "float" else "",
        "CASADI": casadi_source, "SHIFT_TINY": c_literal(SHIFT_TINY, ct),
        "SHIFT_SMALL": c_literal(SHIFT_SMALL, ct), "SHIFT_MAX": c_literal(SHIFT_MAX, ct),
        "REFRESH": str(TRIG_REFRESH[ct]),
        "NEWTON_CHECK": "1" if info.newton_c is not None else "0",
        "NEWTON_C": c_literal(info.newton_c or 0.0, ct), "NEWTON_DRIFT": c_literal(info.newton_drift, ct),
        "DTHETA_MAX": f"{info.dtheta_max:g}",
        **c_checks(info.layout), "ARRAY_HELPERS": render("array_helpers.in.c", {}),
        "SIN": "sinf" if ct == "float" else "sin", "COS": "cosf" if ct == "float" else "cos",
        "SIN_TINY": sin_tiny, "COS_TINY": cos_tiny, "SIN_SMALL": sin_small, "COS_SMALL": cos_small,
        "SIN_LARGE": sin_large, "COS_LARGE": cos_large,
        "DEFAULTS": c_defaults(info.layout, info.defaults, lambda x: c_literal(x, ct)),
        "NEWTON_ARGS": _kernel_args(newton, {"theta": "theta", "qbar": "qbar", "sin_qbar": "s", "cos_qbar": "c"},
                                    info.layout, "        "),
        "LAW_ARGS": _kernel_args(law, {"q": "q", "theta": "theta", "dq": "dq", "dtheta": "dtheta", "ep": "ep",
                                       "qbar": "qb", "sin_q": "sq", "cos_q": "cq",
                                       "sin_qbar": "s", "cos_qbar": "c"}, info.layout),
    }
    for key, kernel in (("ANGLES", angles), ("NEWTON", newton), ("LAW", law)):
        repl[f"{key}_DECL"], repl[f"{key}_CALL"] = _work_decls(kernel)
    return render("fjr_controller.in.c", repl)
