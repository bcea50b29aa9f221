"""The public header ``fjr_controller.h`` (and the C literal helper, the shared file info).

The header is a contract (other code links against it): ``FJR_NJ``, ``fjr_real``,
``fjr_params``, ``fjr_state`` and the four functions ``fjr_default_params``, ``fjr_reset``,
``fjr_step``, ``fjr_law``.  Its text is the template ``c_templates/fjr_controller.in.h``;
the ``fjr_params`` fields and their documentation come from
:func:`fjr_symbolic.codegen.layout.param_layout`.  The wrapper is
:mod:`fjr_symbolic.codegen.wrapper_c`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fjr_symbolic.codegen.layout import ParamLayout, c_conditions, c_fields, c_gain_docs, param_layout
from fjr_symbolic.codegen.options import VerdictStamp
from fjr_symbolic.codegen.render import render

LAW_TITLES = {"pbc_lse": ("PBC-LSE", "PBC-LSE, proxy-based sliding mode control with link-side energy feedback",
                          "(29)"),
              "pbc": ("PBC", "PBC, proxy-based sliding mode control", "(28)")}
"""Short name, banner title and equation number of each law the generator supports."""


@dataclass(frozen=True)
class HeaderInfo:
    """Everything the templates print besides the CasADi kernels."""

    robot_name: str
    """Robot name (free text, from the robot file)."""
    robot_source: str
    """Robot file name (without directories), for the banner."""
    n: int
    """Number of joints [-]."""
    law: str
    """``"pbc_lse"`` or ``"pbc"``."""
    c_type: str
    """``"double"`` or ``"float"``."""
    newton_cap: int
    """Generation-time Newton cap ``FJR_NEWTON_CAP`` [-]."""
    versions: str
    """Generator and CasADi versions for the banner."""
    defaults: dict[str, tuple[float, ...]]
    """``fjr_params`` field -> default values (scalars as 1-tuples), every field of :attr:`layout`."""
    n_angles: int = 0
    """Number of trigonometric arguments (``FJR_NA``) [-]."""
    stamp: VerdictStamp | None = None
    """``fjr verify``'s verdict for these defaults (``None``: generated without one)."""
    newton_c: float | None = None
    """The Newton certificate's ``c`` [1/rad] when it is a closed form of the arm (the C then checks the
    premise), else ``None``."""
    newton_drift: float = 0.0
    """``kappa sqrt(n) |theta'|_max`` of the certificate [rad/s]."""
    dtheta_max: float = 0.0
    """The |theta'|_max the C's Newton check covers [rad/s]."""

    @property
    def layout(self) -> ParamLayout:
        """The ``fjr_params`` layout of :attr:`law`."""
        return param_layout(self.law)

    @property
    def newton_max_iter(self) -> int:
        """Default run-time Newton iteration limit (``fjr_default_params``) [-]."""
        return int(self.defaults["newton_max_iter"][0])


def c_literal(x: float, c_type: str) -> str:
    """A C literal of the right type: ``55.0`` / ``55.0f``; ``+inf`` is ``INFINITY``."""
    if math.isinf(x) and x > 0:
        return "INFINITY"
    if not math.isfinite(x):
        raise ValueError(f"no C literal for {x!r}")
    text = repr(float(x))
    return text + "f" if c_type == "float" else text


def banner_values(info: HeaderInfo) -> dict[str, str]:
    """The placeholders every generated file's banner may use (robot, source, versions, joints, type)."""
    return {"ROBOT": info.robot_name, "SOURCE": info.robot_source, "VERSIONS": info.versions, "NJ": str(info.n),
            "CTYPE": info.c_type}


def record_lines(info: HeaderInfo) -> list[str]:
    """The verdict record's lines (or the note that there is none)."""
    if info.stamp is None:
        return ["fjr verify record: none (generated through fjr_symbolic.codegen.generate without a verdict;",
                "  `fjr codegen` consults `fjr verify` and prints its record here)"]
    return list(info.stamp.lines)


def banner_lines(info: HeaderInfo) -> list[str]:
    """The UNVERIFIED banner (empty for verified gains or without a record)."""
    if info.stamp is None or info.stamp.verified:
        return []
    return ["UNVERIFIED: fjr verify rejects these gains (generated with --allow-unverified); failed:",
            *(f"  {x}" for x in info.stamp.failures)]


def header_banner(info: HeaderInfo) -> str:
    """The banner at the top of the header's first comment block (ends with the line break before the title)."""
    lines = banner_lines(info)
    return "\n * ".join(lines) + "\n *\n * " if lines else ""


def readme_banner(info: HeaderInfo) -> str:
    """The banner at the top of the generated README (Markdown quote, blank line after)."""
    lines = banner_lines(info)
    return "".join(f"> {'**' + x + '**' if i == 0 else x}\n" for i, x in enumerate(lines)) + ("\n" if lines else "")


def header(info: HeaderInfo) -> str:
    """``fjr_controller.h``: the public API (a contract: firmware links against it)."""
    _, title, eq = LAW_TITLES[info.law]
    layout = info.layout
    return render("fjr_controller.in.h", {
        **banner_values(info), "LAW_TITLE": title, "EQ": eq, "NEWTON_CAP": str(info.newton_cap),
        "LAW_UPPER": info.law.upper(), "NA": str(info.n_angles), "GAIN_DOCS": c_gain_docs(layout),
        "PARAM_FIELDS": c_fields(layout), "BANNER": header_banner(info),
        "RECORD": "\n".join(f" * {x}".rstrip() for x in record_lines(info)),
        "CONDITIONS": c_conditions(layout, info.dtheta_max if info.newton_c is not None else None)})


def cmake_lists(info: HeaderInfo) -> str:
    """``CMakeLists.txt`` of a generated directory: the static library target ``fjr_controller``
    (``c_templates/cmake/CMakeLists.txt``)."""
    return render("cmake/CMakeLists.txt", {"VERSIONS": info.versions, "ROBOT": info.robot_name,
                                           "LAW": info.law, "CTYPE": info.c_type})


def toolchain_file() -> str:
    """An example CMake toolchain file for ``arm-none-eabi-gcc`` (Cortex-M4F by default)."""
    return render("cmake/arm-none-eabi-gcc.cmake", {})
