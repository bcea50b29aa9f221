"""The target branch: the generated C built and run, on the host and on an emulated Cortex-M.

It sits on top of ``codegen`` (which only writes text) and ``sim`` (whose plant closes the
loop); neither imports it.  Layout (imports flow down; this face re-exports)::

    host.py          compile the generated C for the host, call it through ctypes (the tests'
                     equivalence with CasADi), the strict warning flags
    host_measure.py  ns and instructions per fjr_step on the host (callgrind), the M4 code size
    files.py         the PIL firmware's templates (c_templates/pil: start-up, linker script, main)
    firmware.py      build_firmware: arm-none-eabi-gcc for an MPS2 board (Cortex-M4F / M3)
    session.py       TargetSession: the firmware under qemu-system-arm, frames over semihosting/UART
    measure.py       the cost on the target: instructions per tick, stack, flash, RAM
    pil.py           processor in the loop: sim's plant on the host, fjr_step on the board
"""

from fjr_symbolic.target.firmware import (
           TARGETS,
           Board,
           Firmware,
           Transport,
           build_firmware,
           missing_tools,
           require_tools,
)
from fjr_symbolic.target.host import STRICT_FLAGS, ControllerLib, compile_shared, find_tool, param_fields, params_struct
from fjr_symbolic.target.host_measure import closed_loop, m4_size, measure_controller
from fjr_symbolic.target.measure import CLOCK_HZ, CPI, TargetCost, costs_markdown, format_cost, measure_cost
from fjr_symbolic.target.pil import PIL_LAWS, PILResult, check_tolerance, match_tolerance, run_pil
from fjr_symbolic.target.session import TargetError, TargetSession

__all__ = ["CLOCK_HZ", "CPI", "PIL_LAWS", "STRICT_FLAGS", "TARGETS", "Board", "ControllerLib",
           "Firmware", "PILResult", "TargetCost", "TargetError", "TargetSession", "Transport", "build_firmware",
           "check_tolerance", "closed_loop", "compile_shared", "costs_markdown", "find_tool", "format_cost", "m4_size",
           "match_tolerance",
           "measure_controller", "measure_cost", "missing_tools", "param_fields", "params_struct", "require_tools",
           "run_pil"]
