"""What an identification reports: a text summary, JSON, a torque plot (the robot file: :mod:`.robot_file`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fjr_symbolic.identify.estimate import Identification, TorqueTrace
from fjr_symbolic.identify.parameters import lumped_parameters, parameter_unit
from fjr_symbolic.identify.robot_file import Mark, field_marks
from fjr_symbolic.robot import Robot


def file_fields_not_identifiable(result: Identification) -> tuple[str, ...]:
    """Robot-file fields (``joint[k].link_mass``, ``link.<name>.inertia`` ...) the data cannot fix on their own.

    Planar: ``link_mass_k`` needs the lumped mass, ``link_com_k = h_k / m_k`` and
    ``link_inertia_k = Izz_k - h_k^2 / m_k`` need the mass and the first moment (and Izz); URDF:
    a link's mass, centre of mass and inertia need its body's mass, first moments and inertias
    (:func:`~fjr_symbolic.identify.robot_file.field_marks`).
    """
    return tuple(key for key, mark in field_marks(result).items() if mark is Mark.NOT_SEPARATELY_IDENTIFIABLE)


def report_data(result: Identification, validation: Sequence[TorqueTrace] = ()) -> dict[str, Any]:
    """The report as JSON-ready data (the same content as :func:`report_text`)."""
    base = result.base
    separately = result.separately_identified()
    return {
        "robot": result.robot.name,
        "base_parameters": [
            {"name": base.names[j], "combination": desc, "unit": parameter_unit(base.names[j]),
             "value": float(result.beta[k]), "wls_value": float(result.beta_wls[k]),
             "standard_error": float(result.beta_se[k])}
            for k, (j, desc) in enumerate(zip(base.independent, base.descriptions()))],
        "parameters": [
            {"name": name, "unit": parameter_unit(name), "value": float(result.pi[j]),
             "standard_error": separately[name][1] if name in separately else None,
             "identifiable": name in separately}
            for j, name in enumerate(base.names)],
        "not_separately_identifiable": list(base.not_separately_identifiable()),
        "file_fields_not_separately_identifiable": list(file_fields_not_identifiable(result)),
        "field_marks": {key: mark.value for key, mark in field_marks(result).items()},
        "unidentifiable": [base.names[j] for j in base.zero],
        "structural_reduction_neglects": base.neglected,
        "condition_number": result.condition,
        "solver_status": list(result.solver_status),
        "samples": result.samples,
        "equation_rms": [float(s) for s in result.sigma],
        "cutoff_hz": [{"log": src, "cutoff": fc, "chosen_from_log": chosen} for src, fc, chosen in result.cutoffs],
        "fit_nrmse": {tr.source: [float(x) for x in tr.nrmse] for tr in result.fit_traces},
        "validation_nrmse": {tr.source: [float(x) for x in tr.nrmse] for tr in validation},
        "fit_link_nrmse": {tr.source: [float(x) for x in tr.link_nrmse] for tr in result.fit_traces},
        "validation_link_nrmse": {tr.source: [float(x) for x in tr.link_nrmse] for tr in validation},
    }


def report_text(result: Identification, validation: Sequence[TorqueTrace] = ()) -> str:
    """A plain-text summary: base parameters with standard errors, identifiability, torque fit."""
    data = report_data(result, validation)
    out = [(f"identified {result.robot.name}: {result.base.r} base parameters from {result.samples} samples per "
            f"equation, condition number {result.condition:.3g}")]
    for src, fc, chosen in result.cutoffs:
        out.append(f"  {src}: derivative filter cut-off {fc:.3g} Hz ({'chosen from the log' if chosen else 'given'})")
    if any(status != "optimal" for status in result.solver_status):
        out.append(f"  constrained fit, null-space choice (cvxpy): {', '.join(result.solver_status)}")
    out.append("base parameters (value, standard error of the weighted LS):")
    for bp in data["base_parameters"]:
        out.append(f"  {bp['combination']:58s} {bp['value']:12.6g} +- {bp['standard_error']:.2g} {bp['unit']}")
    out.append("never enter the model (1) (kept at the prior's value, within the constraints): "
               + (", ".join(data["unidentifiable"]) or "none"))
    out.append("not separately identifiable (set to the value nearest the prior that keeps the base parameters): "
               + ", ".join(data["not_separately_identifiable"]))
    out.append("robot-file fields that follow from those (M(q) and g(q) are determined, these fields are not): "
               + ", ".join(data["file_fields_not_separately_identifiable"]))
    for label, key in (("torque NRMSE on the fitting logs", "fit_nrmse"),
                       ("torque NRMSE on the validation logs", "validation_nrmse"),
                       ("link-side NRMSE (M, C, g, link friction vs the spring torque) on the fitting logs",
                        "fit_link_nrmse"),
                       ("link-side NRMSE on the validation logs", "validation_link_nrmse")):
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


def relative_errors(result: Identification, true: Robot) -> dict[str, float]:
    """Relative error of each separately identified lumped parameter against a known robot [-]."""
    pt = lumped_parameters(true)
    sep = result.separately_identified()
    return {name: float((result.pi[j] - pt[j]) / pt[j]) for j, name in enumerate(result.base.names)
            if name in sep and pt[j] != 0}


__all__ = ["file_fields_not_identifiable", "parameters_table", "relative_errors", "report_data", "report_text",
           "write_torque_plot"]
