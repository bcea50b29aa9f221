"""One run's indexes printed and written: the text table, JSON, the per-tick CSV, the plot.

Shared by ``fjr simulate`` (host simulation) and ``--pil`` (the target's run), which print and
write the same things.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.laws import LawLike, law_name
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.sim import Case, SimResult


def metrics_json(law: LawLike, case: Case, metrics: RunMetrics) -> dict[str, object]:
    """``{"law", "case", "joints": [...], "effort", "saturated_fraction"}``."""
    return {"law": law_name(law), "case": case.value, **metrics.to_dict()}


def write_json(doc: dict[str, object], path: str | Path, flag: str = "--json") -> None:
    """``doc`` as indented JSON, atomically (errors name ``flag``)."""
    atomic_write(path, json.dumps(doc, indent=2) + "\n", flag)


def format_metrics(metrics: RunMetrics) -> str:
    """A small text table of the indexes, joints numbered from 1."""
    lines = ["joint       Amp [rad]    e_ss [rad]    t_s [s]   overshoot [%]   peak |tau| [Nm]"]
    for i, j in enumerate(metrics.joints, start=1):
        ts = f"{j.t_s:9.3f}" if math.isfinite(j.t_s) else "    never"
        lines.append(f"{i:5d}   {j.amp:11.4f}   {j.e_ss:11.5f}   {ts}   {j.overshoot_pct:13.3f}   "
                     f"{j.peak_torque:15.3f}")
    lines.append(f"effort int tau^T tau dt = {metrics.effort:.4g} Nm^2 s, "
                 f"torque saturated in {100 * metrics.saturated_fraction:.2f} % of the periods")
    return "\n".join(lines)


def write_csv(result: SimResult, path: str | Path) -> None:
    """One row per control tick, t = 0 included (true states, applied torque)."""
    np.savetxt(path, result.table(), delimiter=",", header=result.csv_header(), comments="", fmt="%.10g")


def write_plot(result: SimResult, path: str | Path) -> None:
    """q_i with q_d marked, and tau_m,i, against time."""
    import matplotlib  # matplotlib only when a plot is asked for
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = result.q.shape[0]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(n):
        line, = axes[0].plot(result.t, result.q[i], label=f"q{i + 1}")
        axes[0].axhline(result.qd[i], color=line.get_color(), ls="--", lw=0.8)
        axes[1].step(result.t, result.tau[i], where="post", lw=0.8, label=f"tau_m{i + 1}")
    axes[0].set_ylabel("link position [rad]")
    axes[1].set_ylabel("motor torque [Nm]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{law_name(result.law)}, {result.scenario.case.value} (dashed: q_d)")
    for ax in axes:
        ax.legend(loc="best")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
