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

This package imports only the foundation (robot, gains, model, energy, laws, functions,
errors, defaults), never ``verify`` or ``sim``.
"""

from fjr_symbolic.codegen.generator import FILES, GeneratedController, generate, write_files
from fjr_symbolic.codegen.harness import ControllerLib, compile_shared, find_tool
from fjr_symbolic.codegen.measure import closed_loop, m4_size, measure_controller
from fjr_symbolic.codegen.options import CodegenOptions, Precision

__all__ = ["FILES", "CodegenOptions", "ControllerLib", "GeneratedController", "Precision", "closed_loop",
           "compile_shared", "find_tool", "generate", "m4_size", "measure_controller", "write_files"]
