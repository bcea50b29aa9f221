"""The public header ``fjr_controller.h`` (and the C literal helper, the shared file info).

The header is a contract (other code links against it): ``FJR_NJ``, ``fjr_real``,
``fjr_params``, ``fjr_state`` and the four functions ``fjr_default_params``, ``fjr_reset``,
``fjr_step``, ``fjr_law``, the same for every law.  Its text is the template
``c_templates/fjr_controller.in.h`` for a law that solves (11) for q_bar (``fjr_state`` holds
e_p, q_bar, the Newton count, the trigonometric cache) and ``fjr_controller_direct.in.h`` for the
others (``fjr_state`` holds the law state z; ``fjr_law`` takes z, returns z'); the ``fjr_params``
fields and their documentation come from :func:`fjr_symbolic.codegen.layout.param_layout`.  The
wrapper is :mod:`fjr_symbolic.codegen.wrapper_c`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fjr_symbolic.codegen.layout import ParamLayout, c_conditions, c_fields, c_gain_docs, param_layout
from fjr_symbolic.codegen.options import VerdictStamp
from fjr_symbolic.codegen.render import render
from fjr_symbolic.laws import LawSpec, law_spec

LAW_TITLES = {"pbc_lse": ("PBC-LSE", "PBC-LSE, proxy-based sliding mode control with link-side energy feedback",
                          "(29)"),
              "pbc": ("PBC", "PBC, proxy-based sliding mode control", "(28)")}
"""Short name, banner title and equation number of the paper's proxy laws (their banners are unchanged)."""


def law_line(spec: LawSpec) -> str:
    """The header's first line: the proxy laws as ``"<title>, eq. (29) with the proxy (25)"``, any other law by
    its name and title."""
    if spec.name in LAW_TITLES:
        _, title, eq = LAW_TITLES[spec.name]
        return f"{title}, eq. {eq} with the proxy (25)"
    return f"{spec.name}, {spec.title}"


def step_line(spec: LawSpec) -> str:
    """What ``fjr_step`` runs, for its comment."""
    if spec.name in LAW_TITLES:
        return f"law {LAW_TITLES[spec.name][2]} with (25) at the current e_p"
    return f"law {spec.name} ({spec.equation})"


def state_doc(spec: LawSpec) -> str:
    """What ``fjr_state``'s law state is for ``spec``."""
    if spec.name in LAW_TITLES:
        return "proxy error e_p = p - q_bar [rad]"
    if spec.name == "pid":
        return "z = the integral of q_d - q [rad s] (PID (53))"
    if spec.has_state:
        return f"the law's own state {'ep' if spec.uses_qbar else 'z'} (the law file's state_rate)"
    return f"{'ep' if spec.uses_qbar else 'z'}, unused by this law (always 0)"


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
    """The law's name."""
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
    spec: LawSpec | None = None
    """The law's spec (``None``: the built-in law named :attr:`law`)."""
    design_note: str = ""
    """How designed parameters were made (LQR: the q_d and dt of L), for the banner."""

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
    def law_spec(self) -> LawSpec:
        """The law's spec."""
        return self.spec if self.spec is not None else law_spec(self.law)

    @property
    def layout(self) -> ParamLayout:
        """The ``fjr_params`` layout of :attr:`law`."""
        return param_layout(self.law_spec)

    @property
    def newton_max_iter(self) -> int:
        """Default run-time Newton iteration limit (``fjr_default_params``) [-] (0 for a law without (11))."""
        return int(self.defaults["newton_max_iter"][0]) if "newton_max_iter" in self.defaults else 0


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
    spec = info.law_spec
    layout = info.layout
    template = "fjr_controller.in.h" if spec.uses_qbar else "fjr_controller_direct.in.h"
    return render(template, {
        **banner_values(info), "LAW_LINE": law_line(spec), "STEP_LINE": step_line(spec),
        "STATE_DOC": state_doc(spec), "NEWTON_CAP": str(info.newton_cap), "DESIGN_NOTE": info.design_note,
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
