"""Text of the PIL firmware's own files from the target package's template files.

The templates live in ``fjr_symbolic/target/c_templates/pil/`` (start-up code, linker script,
firmware main of the processor-in-the-loop target).  They are filled by :func:`render`, the
same ``@KEY@`` filler as the controller's templates (:func:`fjr_symbolic.codegen.render.fill`).
No C or linker text lives in Python strings.
"""

from __future__ import annotations

from fjr_symbolic.codegen import fill, template_text

TEMPLATE_PACKAGE = "fjr_symbolic.target"
"""The package whose ``c_templates/`` holds the firmware templates."""
PIL_SOURCES = ("startup.c", "pil_main.c")
"""C files of the PIL firmware besides the controller (``c_templates/pil/``)."""


def render(group: str, name: str, values: dict[str, object] | None = None) -> str:
    """``c_templates/<group>/<name>`` with every ``@KEY@`` replaced by ``str(values[KEY])``
    (:func:`fjr_symbolic.codegen.render.fill`: a placeholder without a value is an error)."""
    path = f"{group}/{name}"
    return fill(template_text(path, TEMPLATE_PACKAGE), {k: str(v) for k, v in (values or {}).items()}, path)


def linker_script(flash_kib: int, ram_kib: int, stack_bytes: int) -> str:
    """``link.ld`` of the PIL firmware for a part with ``flash_kib`` KiB flash and ``ram_kib`` KiB RAM."""
    return render("pil", "link.ld", {"FLASH_KB": flash_kib, "RAM_KB": ram_kib, "STACK_BYTES": stack_bytes})
