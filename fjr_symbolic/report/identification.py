"""The report's identification stage: logs -> the identified robot the other stages then use."""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.identify import build_regressor, identify, read_log, validate
from fjr_symbolic.identify.report import report_data, write_torque_plot
from fjr_symbolic.identify.robot_file import identified_files
from fjr_symbolic.report.document import Block, Image, Paragraph, Section, table
from fjr_symbolic.robot import Robot, UrdfRobotDescription, load_robot


def identification_section(prior: Robot, logs: Sequence[str | Path], checks: Sequence[str | Path] = (),
                           out_dir: Path | None = None) -> tuple[Section, Robot]:
    """Identify the robot of ``prior`` from ``logs`` (``fjr identify``); returns the section and the robot.

    With ``out_dir`` the identified robot file (and URDF) are written there as ``identified_robot.toml``
    (``identified_robot.urdf``), and the robot returned is that file read back.
    """
    fit = [read_log(p, prior.n) for p in logs]
    val = [read_log(p, prior.n) for p in checks]
    reg = build_regressor(prior)
    result = identify(prior, fit, regressor=reg)
    traces = validate(result, val, regressor=reg) if val else ()
    data = report_data(result, traces)
    written, robot = "", result.robot
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        files = identified_files(result, Path(out_dir) / "identified_robot.toml", traces, prior.source,
                                 f"identified by fjr report from {', '.join(str(p) for p in logs)}")
        for path, text in files:
            atomic_write(path, text)
        written = " Written: " + ", ".join(f"`{path.name}`" for path, _ in reversed(files)) + "."
        robot = load_robot(files[-1][0])  # the later stages use the file as written (what `fjr verify` reads)
    measured = ("the URDF's geometry, gravity, torque limits and sensors" if isinstance(prior, UrdfRobotDescription)
                else "its gravity, link lengths, torque limits and sensors")
    rows = [[bp["combination"], f"{bp['value']:.6g}", f"{bp['standard_error']:.2g}", bp["unit"]]
            for bp in data["base_parameters"]]
    nrmse = [[src, kind, *(f"{100 * v:.2f}" for v in vals)] for kind, key in (("fit", "fit_nrmse"),
                                                                           ("validation", "validation_nrmse"))
             for src, vals in data[key].items()]
    cut = ", ".join(f"{Path(src).name}: {fc:.3g} Hz" for src, fc, _ in result.cutoffs)
    blocks: list[Block] = [
        Paragraph(f"The robot of this report was identified (`fjr identify`) from {len(fit)} log(s) with the prior "
                  f"`{prior.source}` ({measured}). {result.base.r} base "
                  f"parameters, condition number of the normalised regressor {result.condition:.3g}, derivative "
                  f"filter cut-off {cut}. Weighted least squares with physical consistency as constraints "
                  f"(cvxpy, Clarabel); the identified robot passes the robot validation and A1.{written}"),
        table(["base parameter", "value", "standard error", "unit"], rows),
        Paragraph("Not separately identifiable (set to the consistent values nearest the prior that keep the base "
                  "parameters): " + ", ".join(data["not_separately_identifiable"]) + "."),
        table(["log", "use", *(f"NRMSE joint {i + 1} [%]" for i in range(prior.n))], nrmse,
              caption="Torque fit: rms(tau - tau_hat) / rms(tau) in the filter band"),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        png = Path(tmp) / "torques.png"
        write_torque_plot(list(result.fit_traces) + list(traces), png,
                          ["fit"] * len(result.fit_traces) + ["validation"] * len(traces))
        blocks.append(Image("identify_torques", png.read_bytes(), "Measured vs predicted motor torques"))
    return Section("Identification from logs (fjr identify)", tuple(blocks)), robot
