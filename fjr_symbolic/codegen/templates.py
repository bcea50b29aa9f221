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

from fjr_symbolic.codegen.layout import ParamLayout, c_fields, c_gain_docs, param_layout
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


def header(info: HeaderInfo) -> str:
    """``fjr_controller.h``: the public API (a contract: firmware links against it)."""
    _, title, eq = LAW_TITLES[info.law]
    layout = info.layout
    return render("fjr_controller.in.h", {
        **banner_values(info), "LAW_TITLE": title, "EQ": eq, "NEWTON_CAP": str(info.newton_cap),
        "LAW_UPPER": info.law.upper(), "NA": str(info.n_angles), "GAIN_DOCS": c_gain_docs(layout),
        "PARAM_FIELDS": c_fields(layout)})


def cmake_lists(info: HeaderInfo) -> str:
    """``CMakeLists.txt`` of a generated directory: the static library target ``fjr_controller``
    (``c_templates/cmake/CMakeLists.txt``)."""
    return render("cmake/CMakeLists.txt", {"VERSIONS": info.versions, "ROBOT": info.robot_name,
                                           "LAW": info.law, "CTYPE": info.c_type})


def toolchain_file() -> str:
    """An example CMake toolchain file for ``arm-none-eabi-gcc`` (Cortex-M4F by default)."""
    return render("cmake/arm-none-eabi-gcc.cmake", {})
