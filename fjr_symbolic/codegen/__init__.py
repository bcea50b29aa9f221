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

On the target (``target``, ``target_measure``, ``target_files``, ``tolerance``): the PIL
firmware (start-up code, linker script, firmware main from ``c_templates/pil/``) linked with
the controller for an emulated MPS2 board, a session with it under ``qemu-system-arm``, its
cost (instructions, stack, flash, RAM), the ``CMakeLists.txt`` of a generated directory
(``c_templates/cmake/``), and the smallest Newton tolerance a precision can reach.  The
closed loop with the plant is ``fjr_symbolic.pil`` (above both branches).

This package imports only the foundation (robot, gains, model, energy, laws, functions,
errors, defaults), never ``verify`` or ``sim``.
"""

from fjr_symbolic.codegen.generator import FILES, GeneratedController, generate, write_files
from fjr_symbolic.codegen.harness import ControllerLib, compile_shared, find_tool
from fjr_symbolic.codegen.measure import closed_loop, m4_size, measure_controller
from fjr_symbolic.codegen.options import CodegenOptions, Precision
from fjr_symbolic.codegen.target import (
                                         TARGETS,
                                         Board,
                                         TargetSession,
                                         Transport,
                                         build_firmware,
                                         missing_tools,
                                         require_tools,
)
from fjr_symbolic.codegen.target_measure import format_cost, measure_cost
from fjr_symbolic.codegen.tolerance import check_newton_tol

__all__ = ["FILES", "TARGETS", "Board", "CodegenOptions", "ControllerLib", "GeneratedController", "Precision",
           "TargetSession", "Transport", "build_firmware", "check_newton_tol", "closed_loop", "compile_shared",
           "find_tool", "format_cost", "generate", "m4_size", "measure_controller", "measure_cost", "missing_tools",
           "require_tools", "write_files"]
