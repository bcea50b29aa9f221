"""Text of the target-side files (PIL firmware, CMake) from the package's template files.

The templates live in ``c_templates/pil/`` (start-up code, linker script, firmware main of
the processor-in-the-loop target) and ``c_templates/cmake/`` (``CMakeLists.txt`` of a
generated directory, an ``arm-none-eabi-gcc`` toolchain file).  They are filled by
:func:`render`, the same ``@KEY@`` filler as the controller's templates
(:mod:`fjr_symbolic.codegen.render`).
No C, linker or CMake text lives in Python strings.
"""

from __future__ import annotations

from fjr_symbolic.codegen.render import fill, template_text
from fjr_symbolic.codegen.templates import HeaderInfo

PIL_SOURCES = ("startup.c", "pil_main.c")
"""C files of the PIL firmware besides the controller (``c_templates/pil/``)."""


def render(group: str, name: str, values: dict[str, object] | None = None) -> str:
    """``c_templates/<group>/<name>`` with every ``@KEY@`` replaced by ``str(values[KEY])``
    (:func:`fjr_symbolic.codegen.render.fill`: a placeholder without a value is an error)."""
    path = f"{group}/{name}"
    return fill(template_text(path), {k: str(v) for k, v in (values or {}).items()}, path)


def cmake_lists(info: HeaderInfo) -> str:
    """``CMakeLists.txt`` of a generated directory: the static library target ``fjr_controller``."""
    return render("cmake", "CMakeLists.txt", {"VERSIONS": info.versions, "ROBOT": info.robot_name,
                                              "LAW": info.law, "CTYPE": info.c_type})


def toolchain_file() -> str:
    """An example CMake toolchain file for ``arm-none-eabi-gcc`` (Cortex-M4F by default)."""
    return render("cmake", "arm-none-eabi-gcc.cmake")


def linker_script(flash_kib: int, ram_kib: int, stack_bytes: int) -> str:
    """``link.ld`` of the PIL firmware for a part with ``flash_kib`` KiB flash and ``ram_kib`` KiB RAM."""
    return render("pil", "link.ld", {"FLASH_KB": flash_kib, "RAM_KB": ram_kib, "STACK_BYTES": stack_bytes})
