"""What an identification reports: the robot file, a text summary, JSON, a torque plot."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fjr_symbolic.identify.estimate import Identification, TorqueTrace
from fjr_symbolic.identify.regressor import UNITS
from fjr_symbolic.robot import RobotDescription

_JOINT_KEYS = ("link_mass", "link_length", "link_com", "link_inertia")
_DRIVE_KEYS = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb",
               "torque_limit")


def robot_toml(robot: RobotDescription, header: str = "") -> str:
    """The robot file of a description (``repr`` of every float: it reloads to the same numbers)."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"name = {_quote(robot.name)}", f"gravity = {float(robot.gravity)!r}", ""]
    for joint in robot.joints:
        lines.append("[[joint]]")
        for key in _JOINT_KEYS:
            lines.append(f"{key} = {float(getattr(joint, key))!r}")
        for key in _DRIVE_KEYS:
            value = float(getattr(joint.drive, key))
            if key == "torque_limit" and math.isinf(value):
                continue
            lines.append(f"{key} = {value!r}")
        lines.append("")
    if robot.sensors is not None:
        lines += ["[sensors]", f"motor_counts_per_rev = {list(robot.sensors.motor_counts_per_rev)}",
    f"link_counts_per_rev = {list(robot.sensors.link_counts_per_rev)}", ""]
    return "\n".join(lines)


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _unit(name: str) -> str:
    return UNITS[name.rsplit("_", 1)[0]]


def file_fields_not_identifiable(result: Identification) -> tuple[str, ...]:
    """Robot-file fields (``joint[k].link_mass`` ...) the data cannot fix on their own.

    ``link_mass_k`` needs the lumped mass, ``link_com_k = h_k / m_k`` and
    ``link_inertia_k = Izz_k - h_k^2 / m_k`` need the mass and the first moment (and Izz).
    """
    sep = result.separately_identified()
    out = []
    for k in range(1, result.prior.n + 1):
        m, h, izz = (f"{kind}_{k}" in sep for kind in ("link_mass", "link_first_moment", "link_joint_inertia"))
        if not m:
            out.append(f"joint[{k}].link_mass")
        if not (m and h):
            out.append(f"joint[{k}].link_com")
        if not (m and h and izz):
            out.append(f"joint[{k}].link_inertia")
    return tuple(out)


def report_data(result: Identification, validation: Sequence[TorqueTrace] = ()) -> dict[str, Any]:
    """The report as JSON-ready data (the same content as :func:`report_text`)."""
    base = result.base
    separately = result.separately_identified()
    return {
        "robot": result.robot.name,
        "base_parameters": [
            {"name": base.names[j], "combination": desc, "unit": _unit(base.names[j]), "value": float(result.beta[k]),
             "wls_value": float(result.beta_wls[k]), "standard_error": float(result.beta_se[k])}
            for k, (j, desc) in enumerate(zip(base.independent, base.descriptions()))],
        "parameters": [
            {"name": name, "unit": _unit(name), "value": float(result.pi[j]),
             "standard_error": separately[name][1] if name in separately else None,
             "identifiable": name in separately}
            for j, name in enumerate(base.names)],
        "not_separately_identifiable": list(base.not_separately_identifiable()),
        "file_fields_not_separately_identifiable": list(file_fields_not_identifiable(result)),
        "unidentifiable": [base.names[j] for j in base.zero],
        "condition_number": result.condition,
        "samples": result.samples,
        "equation_rms": [float(s) for s in result.sigma],
        "cutoff_hz": [{"log": src, "cutoff": fc, "chosen_from_log": chosen} for src, fc, chosen in result.cutoffs],
        "fit_nrmse": {tr.source: [float(x) for x in tr.nrmse] for tr in result.fit_traces},
        "validation_nrmse": {tr.source: [float(x) for x in tr.nrmse] for tr in validation},
    }


def report_text(result: Identification, validation: Sequence[TorqueTrace] = ()) -> str:
    """A plain-text summary: base parameters with standard errors, identifiability, torque fit."""
    data = report_data(result, validation)
    out = [(f"identified {result.robot.name}: {result.base.r} base parameters from {result.samples} samples per "
            f"equation, condition number {result.condition:.3g}")]
    for src, fc, chosen in result.cutoffs:
        out.append(f"  {src}: derivative filter cut-off {fc:.3g} Hz ({'chosen from the log' if chosen else 'given'})")
    out.append("base parameters (value, standard error of the weighted LS):")
    for bp in data["base_parameters"]:
        out.append(f"  {bp['combination']:58s} {bp['value']:12.6g} +- {bp['standard_error']:.2g} {bp['unit']}")
    out.append("not separately identifiable (set to the value nearest the prior that keeps the base parameters): "
               + ", ".join(data["not_separately_identifiable"]))
    out.append("robot-file fields that follow from those (M(q) and g(q) are determined, these fields are not): "
               + ", ".join(data["file_fields_not_separately_identifiable"]))
    for label, key in (("torque NRMSE on the fitting logs", "fit_nrmse"), ("torque NRMSE on the validation logs",
                                                                          "validation_nrmse")):
        for src, vals in data[key].items():
            out.append(f"{label}: {src}: " + ", ".join(f"joint {i + 1} {100 * v:.2f} %" for i, v in enumerate(vals)))
    return "\n".join(out)


def write_torque_plot(traces: Sequence[TorqueTrace], path: str | Path, labels: Sequence[str] = ()) -> None:
    """Measured vs predicted motor torque per joint, one column per log."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = traces[0].measured.shape[0]
    fig, axes = plt.subplots(n, len(traces), figsize=(6 * len(traces), 2.2 * n + 0.8), squeeze=False, sharex="col")
    for c, tr in enumerate(traces):
        for i in range(n):
            ax = axes[i, c]
            ax.plot(tr.t, tr.measured[i], lw=0.7, label="measured")
            ax.plot(tr.t, tr.predicted[i], lw=0.7, ls="--", label="predicted")
            ax.set_ylabel(f"tau_{i + 1} [Nm]")
            ax.grid(alpha=0.3)
            ax.set_title(f"{labels[c] if c < len(labels) else ''} {Path(tr.source).name}: joint {i + 1}, "
                         f"NRMSE {100 * tr.nrmse[i]:.2f} %", fontsize=9)
        axes[-1, c].set_xlabel("t [s]")
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def parameters_table(result: Identification) -> list[tuple[str, float, float | None]]:
    """(name, value, standard error or None) of every lumped parameter."""
    sep = result.separately_identified()
    return [(name, float(result.pi[j]), sep[name][1] if name in sep else None)
            for j, name in enumerate(result.base.names)]


def relative_errors(result: Identification, true: RobotDescription) -> dict[str, float]:
    """Relative error of each separately identified lumped parameter against a known robot [-]."""
    from fjr_symbolic.identify.regressor import lumped_parameters

    pt = lumped_parameters(true)
    sep = result.separately_identified()
    return {name: float((result.pi[j] - pt[j]) / pt[j]) for j, name in enumerate(result.base.names)
            if name in sep and pt[j] != 0}


__all__ = ["file_fields_not_identifiable", "parameters_table", "relative_errors", "report_data", "report_text",
           "robot_toml", "write_torque_plot"]
