"""``generate``: robot + gains + options -> the files of a C controller; ``write_files``.

Generation is deterministic: the same robot, gains and options give the same bytes (no
time stamps, no absolute paths; the banner names the robot file by its base name and the
generator and CasADi versions).  Every file is a template in ``c_templates/``
(:mod:`fjr_symbolic.codegen.render`).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.codegen.emit import generate_kernels
from fjr_symbolic.codegen.layout import ParamLayout, Source, param_layout
from fjr_symbolic.codegen.options import CodegenOptions
from fjr_symbolic.codegen.render import render
from fjr_symbolic.codegen.templates import LAW_TITLES, HeaderInfo, banner_values, cmake_lists, header, toolchain_file
from fjr_symbolic.codegen.tolerance import check_newton_tol
from fjr_symbolic.codegen.wrapper_c import wrapper
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.gains import GainSet, PBCGains, PBCLSEGains
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import Robot
from fjr_symbolic.version import __version__

FILES = ("fjr_controller.h", "fjr_controller.c", "Makefile", "README.md", "CMakeLists.txt", "arm-none-eabi-gcc.cmake")
"""The files ``fjr codegen`` writes into its output directory (the last: an example CMake toolchain file for
arm-none-eabi-gcc, so that the folder builds for a Cortex-M on its own)."""


@dataclass(frozen=True)
class GeneratedController:
    """The generated files and what they were made from."""

    files: dict[str, str]
    """File name -> text (see :data:`FILES`)."""
    info: HeaderInfo
    """Robot, law, precision, cap and the defaults printed into the code."""


_PRECISION_NOTES = {
    "float": "* Single precision: only float math (`sinf`, `cosf`, `sqrtf`) and float literals, for FPUs\n"
             "  without double support (Cortex-M4F).",
    "double": "* For an FPU without double support, generate with `--precision single`.",
}
"""The last line of the generated README, by ``fjr_real`` type."""


def _makefile(info: HeaderInfo) -> str:
    return render("Makefile.in", banner_values(info))


def _readme(info: HeaderInfo) -> str:
    short, _, eq = LAW_TITLES[info.law]
    return render("README.in.md", {**banner_values(info), "LAW": f"{short} {eq}",
                                   "NEWTON_CAP": str(info.newton_cap), "PRECISION_NOTE": _PRECISION_NOTES[info.c_type]})


def _default_values(layout: ParamLayout, robot: Robot, g: PBCLSEGains | PBCGains,
                    options: CodegenOptions) -> dict[str, tuple[float, ...]]:
    """Each ``fjr_params`` field's generation-time default, from the source its layout names
    (scalars as 1-tuples; ``int`` fields as ints)."""
    arrays = g.arrays()
    out: dict[str, tuple[float, ...]] = {}
    for f in layout.fields:
        if f.source is Source.GAINS:
            value = arrays[f.name] if f.name in arrays else getattr(g, f.name)
        elif f.source is Source.ROBOT:
            value = robot.vector(f.name)
        elif f.name == "qd" and options.qd is None:
            value = np.zeros(robot.n)
        else:
            value = getattr(options, f.name)
        flat = np.atleast_1d(np.asarray(value)).ravel()
        out[f.name] = tuple(int(x) for x in flat) if f.c_type == "int" else tuple(float(x) for x in flat)
    return out


def build_info(robot: Robot, gains: GainSet, options: CodegenOptions) -> HeaderInfo:
    """The non-kernel content of the files: defaults, versions, names.

    Raises
    ------
    FJRInputError
        If the gains do not fit the robot, the law's table is missing, or the gains'
        ``newton_max_iter`` exceeds an explicit ``options.newton_cap`` (without one the cap
        follows the gains: :meth:`CodegenOptions.cap_for`).
    """
    n = robot.n
    options.check_joints(n)
    g = gains.for_proxy_law(options.law, n)
    cap = options.cap_for(g.newton_max_iter)
    if g.newton_max_iter > cap:
        raise FJRInputError(g.source, f"{options.law}.newton_max_iter",
                            f"{g.newton_max_iter} exceeds the generation-time Newton cap {cap} "
                            f"(raise --newton-cap, or omit it to follow the gains file)")
    defaults = _default_values(param_layout(options.law), robot, g, options)
    defaults["newton_tol"] = (check_newton_tol(robot, float(g.newton_tol), options.precision, options.tolerance_policy,
                                               g.source),)
    return HeaderInfo(
        robot_name=robot.name.replace("*/", "* /").replace('"', "'"),
        robot_source=os.path.basename(robot.source) if robot.source != "<api>" else "<api>",
        n=n, law=options.law, c_type=options.precision.c_type, newton_cap=cap,
        versions=f"fjr-workbench {__version__}, CasADi {ca.__version__}", defaults=defaults)


def generate(robot: Robot, gains: GainSet, options: CodegenOptions | None = None,
             model: FJRModel | None = None) -> GeneratedController:
    """Generate the C controller for ``robot`` with ``gains`` as the run-time defaults.

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
        The robot (its model is baked into the code).
    gains : GainSet
        Gains file; the table of ``options.law`` gives the defaults of ``fjr_params``.
    options : CodegenOptions, optional
        Precision, law, Newton cap, default ``dt`` and ``qd``.
    model : FJRModel, optional
        The model to bake in; default ``build_model(robot)``.  (Tests pass a deliberately
        broken variant to show that the checks catch it.)

    Returns
    -------
    GeneratedController
    """
    options = options or CodegenOptions()
    info = build_info(robot, gains, options)
    kernels = generate_kernels(model if model is not None else build_model(robot), options)
    info = dataclasses.replace(info, n_angles=kernels.n_angles)
    files = {
        "fjr_controller.h": header(info),
        "fjr_controller.c": wrapper(info, kernels.kernels, kernels.source, kernels.n_angles),
        "Makefile": _makefile(info),
        "README.md": _readme(info),
        "CMakeLists.txt": cmake_lists(info),
        "arm-none-eabi-gcc.cmake": toolchain_file(),
    }
    return GeneratedController(files=files, info=info)


def write_files(generated: GeneratedController, out_dir: str | Path) -> list[Path]:
    """Write the files into ``out_dir`` (created if needed), each atomically; returns the paths."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FJRInputError(str(out), "--out", f"cannot create the directory: {exc.strerror}") from None
    paths = []
    for name, text in generated.files.items():
        paths.append(atomic_write(out / name, text, "--out"))
    return paths
