"""Benchmark of ``fjr tune``: the shipped study on the built-in robot, PBC-LSE and PBC side by side.

Prints, for each law tuned with the same budget, scenarios and robots (the shipped study
``tuning/paper_2dof.toml``; PBC takes the bounds of the gains it shares with PBC-LSE):
the wall time, the evaluations per second, the objective improvement over the paper's
gains on the tuning set and on the held-out set, joint 1's residual amplitude and
overshoot in the nominal and the disturbance case (nominal robot, worst tuning robot,
worst held-out robot), and the certified decay rates.  ``--executor`` also times one
short search in-process against a local process pool of 2.

Run: ``.venv/bin/python benchmarks/bench_tune.py [--budget N] [--executor]``
(the issue's requirement: the PBC-LSE study under 3 minutes on the 2-core machine).
The numbers go to ``benchmarks/results/tune.json`` and ``tune.md`` (:mod:`record`; the docs'
table of the shipped study, with whether the tuned gains equal the committed
``tuning/paper_2dof_tuned_gains.toml``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from record import record, table

from fjr_symbolic.gains import LawName, load_gains, paper_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import load_study, vector_from_gains
from fjr_symbolic.tune.objective import TuneProblem
from fjr_symbolic.tune.optimise import optimise
from fjr_symbolic.tune.perturb import robot_sets
from fjr_symbolic.tune.run import TuneOutcome, search_space, study_for_law, tune


def _joint1(o: TuneOutcome, which: str, index: str) -> list[float]:
    """[nominal robot, worst tuning robot, worst held-out robot] x scenarios for joint 1."""
    out = []
    for s in range(len(o.study.scenarios)):
        t = o.evaluations[f"{which}/tuning"].indexes[index][0, :, s, 0]
        h = o.evaluations[f"{which}/held-out"].indexes[index][0, :, s, 0]
        out += [float(t[0]), float(t.max()), float(h.max())]
    return out


COMMITTED = Path(__file__).resolve().parents[1] / "tuning" / "paper_2dof_tuned_gains.toml"


def summary(o: TuneOutcome) -> dict[str, object]:
    """What the docs' table of the shipped study shows for one law (paper gains -> tuned gains)."""
    out: dict[str, object] = {"seconds": o.seconds, "evaluations": o.result.evaluations}
    for which in ("tuning", "held-out"):
        out[f"objective_{which}"] = [float(o.evaluations[f"{w}/{which}"].objective[0]) for w in ("start", "tuned")]
        out[f"improvement_{which}"] = o.improvement(which)
    rates = {w: o.linear[f"{w}/held-out"].spectral_rates for w in ("start", "tuned")}
    out["held_out_stable"] = [int(np.sum(rates[w] > 0)) for w in ("start", "tuned")]
    out["held_out_robots"] = int(rates["start"].size)
    slow = o.linear["tuned/tuning"].modes[0]
    out["slowest_mode_tuned"] = {"where": slow.dominant, "decay_rate": slow.decay_rate, "frequency": slow.frequency}
    certs = [o.linear[f"{w}/tuning"].certificate for w in ("start", "tuned")]
    out["certified_decay_tuning"] = [c.decay_rate if c.certified else None for c in certs]
    for index in ("amp", "overshoot", "chatter"):
        held = [o.evaluations[f"{w}/held-out"].indexes[index][0, :, :, 0] for w in ("start", "tuned")]
        nominal = [o.evaluations[f"{w}/tuning"].indexes[index][0, 0, :, 0] for w in ("start", "tuned")]
        out[f"{index}_joint1_worst_held_out"] = [float(np.max(v)) for v in held]
        out[f"{index}_joint1_nominal"] = [float(np.max(v)) for v in nominal]
    committed = load_gains(COMMITTED).for_law(o.study.law)
    out["equals_committed_file"] = bool(np.allclose(vector_from_gains(o.study, committed), o.x_tuned,
                                                    rtol=1e-12, atol=0))
    return out


def markdown(base_desc: str, res: dict[str, dict]) -> str:
    """The docs' table of the shipped study, one column per law."""
    laws = list(res)

    def pair(key: str, fmt: str, scale: float = 1.0) -> list[str]:
        return [" -> ".join("not certified" if v is None else format(scale * v, fmt) for v in res[lw][key])
                for lw in laws]

    rows = [
        ["objective, tuning set (paper -> tuned)", *(f"{a} ({100 * res[lw]['improvement_tuning']:.1f} % better)"
                                                     for a, lw in zip(pair("objective_tuning", ".4g"), laws))],
        ["objective, held-out set (paper -> tuned)", *(f"{a} ({100 * res[lw]['improvement_held-out']:.1f} % better)"
                                                       for a, lw in zip(pair("objective_held-out", ".4g"), laws))],
        ["held-out robots whose linearised loop is stable (paper / tuned)",
         *(" / ".join(f"{k} of {res[lw]['held_out_robots']}" for k in res[lw]["held_out_stable"]) for lw in laws)],
        ["slowest mode, nominal robot (tuned)",
         *(f"{res[lw]['slowest_mode_tuned']['where']}, {res[lw]['slowest_mode_tuned']['decay_rate']:.3g} 1/s"
           for lw in laws)],
        ["certified decay rate, tuning set (paper -> tuned) [1/s]", *pair("certified_decay_tuning", ".3g")],
        ["joint 1 Amp, worst held-out robot (paper -> tuned) [mrad]", *pair("amp_joint1_worst_held_out", ".3g", 1e3)],
        ["joint 1 overshoot, worst held-out robot (paper -> tuned) [%]",
         *pair("overshoot_joint1_worst_held_out", ".3g")],
        ["joint 1 chatter, nominal robot (paper -> tuned) [Nm/s]", *pair("chatter_joint1_nominal", ".3g")],
        ["wall time [s]", *(f"{res[lw]['seconds']:.0f}" for lw in laws)],
        ["tuned gains equal the committed `tuning/paper_2dof_tuned_gains.toml`",
         *("yes" if res[lw]["equals_committed_file"] else "no" for lw in laws)],
    ]
    return base_desc + "\n\n" + table(["", *laws], rows)


def _row(label: str, values: list[str]) -> None:
    print(f"  {label:<48}" + "".join(f"{v:>22}" for v in values))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--budget", type=int, help="override the study's budget")
    ap.add_argument("--executor", action="store_true", help="also time in-process vs a process pool of 2")
    args = ap.parse_args()
    robot = load_robot(None)
    base = load_study(None).with_overrides(budget=args.budget)
    outcomes = {}
    for law in (LawName.PBC_LSE, LawName.PBC):
        study = study_for_law(base, law)
        t0 = time.perf_counter()
        outcomes[law] = tune(robot, study, paper_gains(2).for_law(law), progress=False)
        print(f"{law.value}: tuned in {time.perf_counter() - t0:.1f} s wall "
              f"({outcomes[law].result.evaluations} evaluations)", flush=True)
    print(f"\nstudy {base.name!r}: budget {base.budget}, seed {base.seed}, "
          f"{base.uncertainty.tuning_robots} tuning robots, {base.uncertainty.held_out_robots} held-out, "
          f"{len(base.scenarios)} scenarios of {base.duration} s, aggregate {base.objective.aggregate}\n")
    laws = list(outcomes)
    _row("", [law.value for law in laws])
    _row("wall time [s] (limit 180 for the shipped study)", [f"{outcomes[lw].seconds:.1f}" for lw in laws])
    _row("evaluations / s (each = tuning robots x scenarios)",
         [f"{outcomes[lw].result.evaluations / outcomes[lw].seconds:.1f}" for lw in laws])
    for which in ("tuning", "held-out"):
        _row(f"objective paper -> tuned ({which})",
             [f"{float(outcomes[lw].evaluations[f'start/{which}'].objective[0]):.4g} -> "
              f"{float(outcomes[lw].evaluations[f'tuned/{which}'].objective[0]):.4g}" for lw in laws])
        _row(f"improvement over the paper's gains ({which}) [%]",
             [f"{100 * outcomes[lw].improvement(which):.1f}" for lw in laws])
    for which in ("start", "tuned"):
        cells = []
        for lw in laws:
            cert = outcomes[lw].linear[f"{which}/tuning"].certificate
            held = outcomes[lw].linear[f"{which}/held-out"].certificate
            cells.append(f"{cert.decay_rate:.3g} / {held.decay_rate:.3g}" if cert.certified else "not certified")
        _row(f"certified decay tuning/held-out [1/s] ({'paper' if which == 'start' else 'tuned'})", cells)
    names = [sc.name for sc in base.scenarios]
    print("\n  joint 1: nominal robot / worst tuning robot / worst held-out robot, per scenario")
    for index, unit, scale in (("amp", "mrad", 1e3), ("overshoot", "%", 1.0), ("e_ss", "mrad", 1e3),
                               ("t_s", "s", 1.0)):
        for lw in laws:
            for which in ("start", "tuned"):
                v = _joint1(outcomes[lw], which, index)
                cells = "   ".join(f"{name}: " + " / ".join(f"{scale * x:.3g}" for x in v[3 * s:3 * s + 3])
                                   for s, name in enumerate(names))
                label = f"{index} [{unit}] {lw.value} {'paper' if which == 'start' else 'tuned'}"
                print(f"  {label:<34}{cells}")
    if args.executor:
        study = base.with_overrides(budget=10 * base.optimiser.popsize * base.dimension)
        sets = robot_sets(robot, study)
        x0 = vector_from_gains(study, paper_gains(2).pbc_lse)
        for label, workers, threads in (("in-process, 2 simulator threads", 1, 2),
                                        ("process pool of 2, 1 thread each", 2, 1)):
            problem = TuneProblem(robot, study, paper_gains(2).pbc_lse, sets.tuning, threads=threads)
            t0 = time.perf_counter()
            res = optimise(problem, search_space(study), study.optimiser, study.budget, study.seed, x0=x0,
                           workers=workers, progress=False)
            dt = time.perf_counter() - t0
            print(f"  executor: {label:<36} {res.evaluations} evaluations in {dt:.1f} s "
                  f"({res.evaluations / dt:.1f} /s), best {res.fun:.5g}")
    best = {lw: np.round(outcomes[lw].x_tuned, 4).tolist() for lw in laws}
    print(f"\n  tuned scalars: {best}")
    res = {lw.value: summary(outcomes[lw]) for lw in laws}
    desc = (f"The shipped study `{base.name}` (budget {base.budget}, seed {base.seed}, "
            f"{base.uncertainty.tuning_robots} tuning robots, {base.uncertainty.held_out_robots} held-out robots, "
            f"{len(base.scenarios)} scenarios of {base.duration:g} s), each law tuned in this process with the "
            f"same budget, scenarios and robots:")
    doc = {"study": base.name, "budget": base.budget, "laws": res}
    print(f"results written to {record('tune', doc, markdown(desc, res))}")


if __name__ == "__main__":
    main()
