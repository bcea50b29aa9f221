"""The tuning stage of the report: PBC-LSE and PBC tuned with the same study, before/after."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from fjr_symbolic.gains import GainSet, LawName, save_gains
from fjr_symbolic.report.document import Block, Image, Paragraph, Section, markdown_blocks, table
from fjr_symbolic.robot import Robot
from fjr_symbolic.tune import Study, TuneOutcome, TuneProblem, outcome_report, plot_steps, study_for_law, tune

LAWS = (LawName.PBC_LSE, LawName.PBC)
"""The laws tuned side by side (same budget, scenarios and robots, so the comparison is fair)."""


def _joint1(o: TuneOutcome, key: str, index: str) -> tuple[float, float]:
    """Joint-1 value of an index on the nominal robot and the worst over the set, scenarios pooled."""
    v = o.evaluations[key].indexes[index][0, :, :, 0]  # (robots, scenarios)
    v = np.where(np.isfinite(v), v, np.nan)
    return float(np.nanmax(v[0])), float(np.nanmax(v))


def tuning_section(robot: Robot, gains: GainSet, study: Study, out_dir: Path,
                   workers: int = 2, laws: tuple[LawName, ...] = LAWS) -> tuple[Section, GainSet]:
    """Tune ``laws`` (PBC-LSE and PBC) with ``study``; returns the section and the gains with them tuned.

    The tuned gains file is written to ``out_dir/tuned_gains.toml``.
    """
    outcomes = [tune(robot, study_for_law(study, law), gains.for_law(law, robot.n), workers=workers)
                for law in laws]
    tuned = gains.with_gains(*(o.tuned for o in outcomes))
    out_dir.mkdir(parents=True, exist_ok=True)
    save_gains(tuned, out_dir / "tuned_gains.toml")
    rows = []
    for o in outcomes:
        held = "held-out" if "start/held-out" in o.evaluations else "tuning"
        amp, over = _joint1(o, f"tuned/{held}", "amp"), _joint1(o, f"tuned/{held}", "overshoot")
        cert = o.linear["tuned/tuning"].certificate
        rows.append([o.study.law.name, f"{100 * o.improvement('tuning'):.1f} %",
                     f"{100 * o.improvement(held):.1f} %", f"{amp[0]:.4g} / {amp[1]:.4g}",
                     f"{over[0]:.2f} / {over[1]:.2f}",
                     f"{cert.decay_rate:.3g}" if cert.certified else "not certified", f"{o.seconds:.0f}"])
    start = ("the paper's gains" if gains.source.endswith("paper.toml") else
             gains.source.strip("<>") if gains.source.startswith("<") else f"the gains of `{gains.source}`")
    fair = (" PBC is tuned with the same budget, scenarios and robots so that the two laws are compared fairly."
            if len(laws) > 1 else "")
    blocks: list[Block] = [
        Paragraph(f"Study `{study.name}` (`{study.source}`): differential evolution over the gains, budget "
                  f"{study.budget} candidates, seed {study.seed}, started from {start}, on a seeded set "
                  f"of perturbed robots; a held-out set of perturbed robots is never seen by the search.{fair} "
                  f"The tuned gains are in `{out_dir / 'tuned_gains.toml'}` (the gains-file format)."),
        table(["law", "objective gain, tuning set", "objective gain, held-out set",
               "joint 1 Amp [rad], nominal robot / worst held-out", "joint 1 mu [%], nominal robot / worst held-out",
               "certified decay [1/s]", "seconds"], rows,
              caption="Tuned vs start gains (objective gain = 1 - J(tuned) / J(start); both cases pooled)"),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for o in outcomes:
            blocks += markdown_blocks(outcome_report(o))
            png = Path(tmp) / f"steps_{o.study.law.name}.png"
            plot_steps(TuneProblem(robot, o.study, o.start, o.sets.tuning), {"start": o.x_start, "tuned": o.x_tuned},
                       png)
            blocks.append(Image(f"tune_{o.study.law.name}", png.read_bytes(),
                                f"{o.study.law.name}: step responses before (start gains) and after tuning, "
                                "nominal robot"))
    return Section("Gain tuning (fjr tune)", tuple(blocks)), tuned
