"""Branch 3: the C controller for the firmware (``fjr codegen``).

Data flow::

    RobotDescription --> model.FJRModel --> laws (29)/(28) + energy.newton_qbar (11)
                                                   |
    CodegenOptions (precision, law, Newton cap) ---+--> emit: two CSE'd SX Functions
                                                   |    (one Newton step, the law),
                                                   |    one casadi.CodeGenerator, post-processed
                                                   |    (static kernels, -Wextra clean, cfloat)
                                                   v
    gains classes --> layout.ParamLayout (fjr_params: order, C type, unit, check, default source)
                                                   |    also feeds harness.params_struct (ctypes)
    GainSet (run-time defaults) -------------------+--> render: c_templates/*.in* filled with
                                                        @NAME@ values: fjr_controller.h (the API
                                                        contract), the thin wrapper .c, Makefile,
                                                        README.md (and the benchmark driver)

No C lives in Python strings: the text is in ``c_templates/``; a new generated file is one
template there plus one ``render.render(name, values)`` call.

Building and running the C (host harness, the emulated board, PIL, the target cost) is
the target branch, :mod:`fjr_symbolic.target`, which sits on top of this package.

This package imports only the foundation (robot, gains, model, energy, laws, conditions, functions,
errors, defaults), never ``verify`` or ``sim``: the verdict of ``fjr verify`` reaches the files as a
:class:`VerdictStamp` (its record's lines), which the caller passes to :func:`generate`.
"""

from fjr_symbolic.codegen.generator import FILES, GeneratedController, check_inputs, generate, write_files
from fjr_symbolic.codegen.layout import ParamLayout, param_layout
from fjr_symbolic.codegen.options import CodegenOptions, Precision, VerdictStamp
from fjr_symbolic.codegen.render import fill, render, template_text
from fjr_symbolic.codegen.tolerance import check_newton_tol

__all__ = ["FILES", "CodegenOptions", "GeneratedController", "ParamLayout", "Precision", "VerdictStamp",
           "check_inputs", "check_newton_tol", "fill", "generate", "param_layout", "render", "template_text",
           "write_files"]
