"""Branch 3: the C controller for the firmware (``fjr codegen``).

Data flow::

    RobotDescription --> model.FJRModel --> laws (29)/(28) + energy.newton_qbar (11)
                                                   |
    CodegenOptions (precision, law, Newton cap) ---+--> emit: two CSE'd SX Functions
                                                   |    (one Newton step, the law),
                                                   |    one casadi.CodeGenerator, post-processed
                                                   |    (static kernels, -Wextra clean, cfloat)
                                                   v
    GainSet (run-time defaults) --> templates: fjr_controller.h (the API contract),
                                    the thin wrapper .c, Makefile, README.md

On the target (``target``, ``target_measure``, ``target_files``, ``tolerance``): the PIL
firmware (start-up code, linker script, firmware main from ``c_templates/pil/``) linked with
the controller for an emulated MPS2 board, a session with it under ``qemu-system-arm``, its
cost (instructions, stack, flash, RAM), the ``CMakeLists.txt`` of a generated directory
(``c_templates/cmake/``), and the smallest Newton tolerance a precision can reach.  The
closed loop with the plant is ``fjr_symbolic.pil`` (above both branches).

This package imports only the foundation (robot, gains, model, energy, laws, functions,
errors), never ``verify`` or ``sim``.
"""

from fjr_symbolic.codegen.generator import FILES, GeneratedController, generate, write_files
from fjr_symbolic.codegen.options import CodegenOptions, Precision

__all__ = ["FILES", "CodegenOptions", "GeneratedController", "Precision", "generate", "write_files"]
