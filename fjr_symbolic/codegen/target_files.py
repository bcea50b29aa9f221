"""Text of the target-side files (PIL firmware, CMake) from the package's template files.

The templates live in ``c_templates/pil/`` (start-up code, linker script, firmware main of
the processor-in-the-loop target) and ``c_templates/cmake/`` (``CMakeLists.txt`` of a
generated directory, an ``arm-none-eabi-gcc`` toolchain file).  They are filled by
:func:`render`: each ``@KEY@`` is replaced by its value and a key left over is an error.
No C, linker or CMake text lives in Python strings.
"""

from __future__ import annotations

import re
from importlib import resources

from fjr_symbolic.codegen.templates import HeaderInfo

_KEY = re.compile(r"@([A-Z][A-Z0-9_]*)@")

PIL_SOURCES = ("startup.c", "pil_main.c")
"""C files of the PIL firmware besides the controller (``c_templates/pil/``)."""


def template_text(group: str, name: str) -> str:
    """The raw text of ``c_templates/<group>/<name>``."""
    return resources.files("fjr_symbolic.codegen").joinpath("c_templates", group, name).read_text(encoding="utf-8")


def render(group: str, name: str, values: dict[str, object] | None = None) -> str:
    """``c_templates/<group>/<name>`` with every ``@KEY@`` replaced by ``str(values[KEY])``.

    Raises
    ------
    KeyError
        If the template names a key that ``values`` lacks.
    """
    values = values or {}

    def fill(match: re.Match[str]) -> str:
        key = match.group(1)
        if key not in values:
            raise KeyError(f"template {group}/{name} needs @{key}@")
        return str(values[key])

    return _KEY.sub(fill, template_text(group, name))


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
