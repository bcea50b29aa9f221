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
from fjr_symbolic.codegen.layout import ParamLayout, Source, has_proxy, param_layout
from fjr_symbolic.codegen.options import CodegenOptions, VerdictStamp
from fjr_symbolic.codegen.render import render
from fjr_symbolic.codegen.templates import (
    LAW_TITLES,
    HeaderInfo,
    banner_values,
    cmake_lists,
    header,
    readme_banner,
    record_lines,
    toolchain_file,
)
from fjr_symbolic.codegen.tolerance import check_newton_tol
from fjr_symbolic.codegen.wrapper_c import wrapper
from fjr_symbolic.conditions import newton_drift, planar_newton_constants
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.gains import GainSet, LawGains
from fjr_symbolic.laws import LawSpec, gain_vector, param_sizes
from fjr_symbolic.linear import law_parameters
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import Robot, RobotDescription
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


_NEWTON_NOTES = """\
* The model of the robot is compiled in; the gains, `qd`, `dt`, `newton_tol`,
  `newton_max_iter` (1..{cap}) and `torque_limit` are run-time fields of `fjr_params`.
* Worst case per tick: {cap} Newton iterations (`FJR_NEWTON_CAP`, fixed at generation;
  twice that only when `fjr_step` recovers from an overflow by a cold restart); warm-started
  from the previous tick, one or two are typical.  sin/cos of the link angles are carried
  from one Newton iterate to the next (and to q) by angle addition, so libm is called only
  for large steps and to refresh the cache in `fjr_state` every few dozen ticks.
* `fjr_step` returns `FJR_E_NEWTON` when Newton did not reach `newton_tol`: the torque is
  still finite and saturated, the state usable.  Non-finite inputs or parameters give
  `FJR_E_INPUT` / `FJR_E_PARAM` and `tau = 0`."""
"""The generated README's notes on the run-time fields and the worst case, for a law with Newton (11)."""

_DIRECT_NOTES = """\
* The model of the robot is compiled in; the gains, `qd`, `dt` and `torque_limit` are run-time
  fields of `fjr_params`{design}.
* Every tick runs the same straight-line kernel (no iteration: this law solves no (11) for q_bar);
  `fjr_state` holds the law's state `z`.  Non-finite inputs or parameters give `FJR_E_INPUT` /
  `FJR_E_PARAM` and `tau = 0`."""
"""The same for a law without (11)."""


def _readme(info: HeaderInfo) -> str:
    spec = info.law_spec
    if spec.name in LAW_TITLES:
        short, _, eq = LAW_TITLES[spec.name]
        label = f"{short} {eq}"
    else:
        label = f"{spec.name} ({spec.equation})"
    notes = (_NEWTON_NOTES.format(cap=info.newton_cap) if spec.uses_qbar
             else _DIRECT_NOTES.format(design=info.design_note))
    return render("README.in.md", {**banner_values(info), "LAW": label, "LAW_NOTES": notes,
                                   "NEWTON_CAP": str(info.newton_cap), "PRECISION_NOTE": _PRECISION_NOTES[info.c_type],
                                   "BANNER_MD": readme_banner(info), "RECORD_MD": "\n".join(record_lines(info))})


def parameter_values(spec: LawSpec, robot: Robot, g: LawGains, options: CodegenOptions) -> dict[str, object]:
    """The law Function's parameters at generation time, by name: the gains, or for a law with a design
    step (LQR) its parameters designed at the options' default q_d and dt (column-major)."""
    n = robot.n
    qd = np.zeros(n) if options.qd is None else np.asarray(options.qd, dtype=float)
    flat = law_parameters(spec, build_model(robot), gain_vector(spec, g, n), qd, options.dt)
    out: dict[str, object] = {}
    offset = 0
    for name, size in param_sizes(spec, n).items():
        out[name] = np.asarray(flat[offset:offset + size])
        offset += size
    out.update({k: getattr(g, k) for k in ("newton_tol", "newton_max_iter") if hasattr(g, k)})
    return out


def _default_values(layout: ParamLayout, robot: Robot, g: LawGains,
                    options: CodegenOptions, spec: LawSpec | None = None) -> dict[str, tuple[float, ...]]:
    """Each ``fjr_params`` field's generation-time default, from the source its layout names
    (scalars as 1-tuples; ``int`` fields as ints)."""
    arrays = parameter_values(spec or options.spec, robot, g, options)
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


def newton_check(robot: Robot, options: CodegenOptions, layout_has_proxy: bool) -> tuple[float | None, float]:
    """The Newton certificate's ``c`` and drift coefficient for the C's check, when they are closed forms
    (a planar chain: :func:`fjr_symbolic.conditions.planar_newton_constants`); ``(None, 0)`` otherwise."""
    if not (layout_has_proxy and isinstance(robot, RobotDescription)):
        return None, 0.0
    k = planar_newton_constants(robot.gravity_coefficients(), robot.vector("stiffness"), robot.gravity_hessian_bound())
    if not k.certified:
        return None, 0.0
    return k.c, newton_drift(k, options.dtheta_max, 1.0, robot.n)


def build_info(robot: Robot, gains: GainSet, options: CodegenOptions,
               stamp: VerdictStamp | None = None) -> HeaderInfo:
    """The non-kernel content of the files: defaults, versions, names.

    Raises
    ------
    FJRInputError
        If the gains do not fit the robot, the law's table is missing, or (a law with Newton (11))
        the gains' ``newton_max_iter`` exceeds an explicit ``options.newton_cap`` (without one the
        cap follows the gains: :meth:`CodegenOptions.cap_for`).
    """
    n = robot.n
    options.check_joints(n)
    spec = options.spec
    g = gains.for_law(spec.name, n)
    cap = 0
    source = str(getattr(g, "source", "<api>"))
    newton = {k: getattr(g, k) for k in ("newton_tol", "newton_max_iter") if hasattr(g, k)}
    if spec.uses_qbar:
        it = int(newton["newton_max_iter"])
        cap = options.cap_for(it)
        if it > cap:
            raise FJRInputError(source, f"{spec.name}.newton_max_iter",
                                f"{it} exceeds the generation-time Newton cap {cap} "
                                f"(raise --newton-cap, or omit it to follow the gains file)")
    layout = param_layout(spec)
    defaults = _default_values(layout, robot, g, options, spec)
    if spec.uses_qbar:
        defaults["newton_tol"] = (check_newton_tol(robot, float(newton["newton_tol"]), options.precision,
                                                   options.tolerance_policy, source),)
    design = ""
    if spec.design.value != "none":
        qd = [0.0] * n if options.qd is None else list(options.qd)
        design = (f"; L (LQR) was designed from the gains file's Q, R at q_d = {qd} rad, dt = {options.dt:g} s "
                  "(another set point or period needs another L)")
    c, drift = newton_check(robot, options, spec.uses_qbar and has_proxy(layout))
    return HeaderInfo(
        robot_name=robot.name.replace("*/", "* /").replace('"', "'"),
        robot_source=os.path.basename(robot.source) if robot.source != "<api>" else "<api>",
        n=n, law=spec.name, c_type=options.precision.c_type, newton_cap=cap,
        versions=f"fjr-workbench {__version__}, CasADi {ca.__version__}", defaults=defaults, spec=spec,
        design_note=design, stamp=stamp, newton_c=c, newton_drift=drift, dtheta_max=float(options.dtheta_max))


def check_inputs(robot: Robot, gains: GainSet, options: CodegenOptions) -> None:
    """Refuse what :func:`generate` would refuse about the inputs (joints, the law's table, the Newton cap, the
    tolerance the precision reaches), cheaply: callers check before they consult ``fjr verify``.

    Raises
    ------
    FJRInputError
        As :func:`build_info`.
    """
    build_info(robot, gains, options)


def generate(robot: Robot, gains: GainSet, options: CodegenOptions | None = None,
             model: FJRModel | None = None, stamp: VerdictStamp | None = None) -> GeneratedController:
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
    stamp : VerdictStamp, optional
        ``fjr verify``'s verdict for these gains (``fjr codegen`` passes it): its record goes into the
        first comment block of ``fjr_controller.h`` and the README, with an UNVERIFIED banner on top
        when it failed.  Without one the files say that no record was given.

    Returns
    -------
    GeneratedController
    """
    options = options or CodegenOptions()
    info = build_info(robot, gains, options, stamp)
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
