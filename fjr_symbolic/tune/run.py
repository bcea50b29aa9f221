"""One tuning run, end to end: robots -> search -> certificate -> before/after evaluation.

::

    robot, study ──> perturb.robot_sets ──> tuning set, held-out set
                         │
                         v
    objective.TuneProblem (tuning set) ──> optimise.optimise (DE, Executor, checkpoint)
                         │
                         v
    report.select_certified (LMI over the tuning set, among the candidates that meet
                             fjr verify's discrete obligations: tune.constraints) ──> tuned gains
                         │
                         v
    paper vs tuned on the tuning and the held-out set (objective, indexes, certificates, modes)
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import time
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawGains
from fjr_symbolic.laws import LawLike, law_spec
from fjr_symbolic.robot import Robot, UrdfRobotDescription
from fjr_symbolic.sim import modes_table
from fjr_symbolic.tune.certificate import CERTIFICATE_SCOPE
from fjr_symbolic.tune.cluster import Engine, SchedulerSpec, chunk_count, external_engine, open_engine
from fjr_symbolic.tune.constraints import binding_report, is_feasible
from fjr_symbolic.tune.objective import Evaluation, TuneProblem
from fjr_symbolic.tune.optimise import ExecutorLost, OptimResult, SearchSpace, optimise, population_size
from fjr_symbolic.tune.perturb import RobotSets, robot_sets
from fjr_symbolic.tune.report import LinearReport, compare_table, linear_analysis, select_certified
from fjr_symbolic.tune.robustness import Robustness, evaluate_robustness, limits_lines
from fjr_symbolic.tune.space import gains_from_vector, search_bounds, vector_from_gains
from fjr_symbolic.tune.study import Study

HELD_OUT_CERTIFIED = 16
"""Held-out robots in the held-out LMI certificate [-]: the first 16.  The common Lyapunov LMI
grows with the robots (300 robots: about 6 minutes of cvxpy on this machine); every held-out
robot's own slowest decay rate is checked by the Monte-Carlo (:mod:`fjr_symbolic.tune.robustness`)."""


@dataclass(frozen=True, eq=False)
class TuneOutcome:
    """Everything a tuning run found, for the gains file, the table and the plots."""

    study: Study
    """The study that was run (after --budget / --seed overrides)."""
    sets: RobotSets
    """Tuning and held-out robots."""
    start: LawGains
    """Start gains of the law (the paper's by default)."""
    tuned: LawGains
    """Tuned gains of the law (validated gains dataclass)."""
    x_start: np.ndarray
    """Start gains as tuned scalars (not clipped)."""
    x_tuned: np.ndarray
    """Tuned scalars."""
    evaluations: dict[str, Evaluation]
    """Keys ``start/tuning``, ``tuned/tuning``, ``start/held-out``, ``tuned/held-out``."""
    linear: dict[str, LinearReport]
    """Same keys: certificates over each set and the nominal robot's modes."""
    result: OptimResult
    """The optimiser's record."""
    rank: int
    """Rank of the returned candidate among those tried for the certificate (0 = the best)."""
    seconds: float
    """Wall time of the whole run [s]."""
    robustness: dict[str, Robustness] = dataclasses.field(default_factory=dict)
    """``start`` / ``tuned``: the Monte-Carlo over the held-out robots (empty without held-out robots)."""

    def improvement(self, which: str) -> float:
        """``1 - J(tuned) / J(start)`` on ``"tuning"`` or ``"held-out"`` [-]."""
        a = float(self.evaluations[f"start/{which}"].objective[0])
        b = float(self.evaluations[f"tuned/{which}"].objective[0])
        return 1.0 - b / a if a > 0 else 0.0


def study_for_law(study: Study, law: LawLike) -> Study:
    """The same study (scenarios, uncertainty, objective, budget, seed) for one law: its own tuned and
    fixed gains only.

    Tuned and fixed gains the law does not have are dropped; for a fair comparison the gains
    several laws share keep the same bounds.  A multi-law study (``laws = [...]``) gives each of
    its laws this way.

    Raises
    ------
    FJRInputError
        If none of the study's tuned gains belongs to ``law``.
    """
    spec = law_spec(law)
    if spec == study.law and study.laws == (study.law,):
        return study
    names = set(spec.gain_sizes)
    tune = tuple(b for b in study.tune if b.name in names)
    if not tune:
        raise FJRInputError(study.source, "tune", f"none of the tuned gains belongs to {spec.name}")
    allowed = {f.name for f in dataclasses.fields(spec.gains_class)} if spec.gains_class is not None else set()
    fixed = tuple((k, v) for k, v in study.fixed if k in allowed)
    kw = {f.name: getattr(study, f.name) for f in dataclasses.fields(study)}
    kw.update(law=spec, laws=(spec,), tune=tune, fixed=fixed,
              name=study.name if spec == study.law else f"{study.name} ({spec.name})")
    return Study(**kw)


def search_space(study: Study) -> SearchSpace:
    """The optimiser's box of a study."""
    lo, hi, log = search_bounds(study)
    return SearchSpace(tuple(lo.tolist()), tuple(hi.tolist()), tuple(bool(v) for v in log))


def tune(robot: Robot, study: Study, start: LawGains, checkpoint: str | Path | None = None,
         resume: bool = False, workers: int = 1, executor: Executor | None = None,
         progress: bool = True, scheduler: SchedulerSpec | str | None = None, chunks: int | None = None,
         engine: Engine | None = None) -> TuneOutcome:
    """Tune ``study.law`` on ``robot``: search, certify, and evaluate before/after.

    Parameters
    ----------
    robot : Robot or UrdfRobotDescription
        The nominal robot (controller model).
    study : Study
    start : LawGains
        Start gains of ``study.law``: the untuned gains, DE's ``x0`` and the "before" column.
    checkpoint, resume :
        Checkpoint file and whether to replay it (:func:`fjr_symbolic.tune.optimise.optimise`).
    workers : int
        Without ``scheduler``/``executor``: ``<= 1`` evaluate in this process with 2 simulator
        threads; ``K >= 2`` a local process pool of K workers (one simulator thread each on 2 cores).
    executor : concurrent.futures.Executor, optional
        Use this Executor instead; ``workers`` then sets how many chunks each population is split into.
    progress : bool
        Show the tqdm bar.
    scheduler : SchedulerSpec or str, optional
        ``local:N`` (a Dask LocalCluster for the run) or ``tcp://HOST:PORT`` (a running Dask
        cluster); see :mod:`fjr_symbolic.tune.cluster`.
    chunks : int, optional
        Chunks per population (default :func:`~fjr_symbolic.tune.cluster.chunk_count`: one per
        slot of the engine, none below ``MIN_CHUNK_TICKS``).  The tuned gains do not depend on it.
    engine : Engine, optional
        An engine already open (e.g. shared by two laws); overrides the three above.

    The held-out evaluation is the Monte-Carlo of :func:`fjr_symbolic.tune.robustness.evaluate`
    over the held-out robots, through the same engine (hundreds of robots are fine).
    """
    t0 = time.perf_counter()
    study = study_for_law(study, study.law)          # a multi-law study: its first law's own study
    cls = study.law.gains_class
    if cls is None or not isinstance(start, cls):
        raise FJRInputError("<api>", "start", f"start gains must be the gains of {study.law.name}")
    start.check_joints(robot.n)
    sets = robot_sets(robot, study)
    with contextlib.ExitStack() as stack:
        if engine is None:
            engine = external_engine(executor, max(1, workers)) if executor is not None else \
                stack.enter_context(open_engine(workers, scheduler))
        res, problem = _search(robot, study, start, sets, engine, checkpoint, resume, progress, chunks)
        cores = os.cpu_count() or 2
        local = dataclasses.replace(problem, threads=min(2, cores))
        ok = is_feasible(res.F)
        if not ok.any():  # nothing the search saw meets fjr verify's discrete obligations: say why, write nothing
            raise FJRInputError(study.source, "tune", binding_report(local, res.X, local.constraint_violations(res.X)))
        best, best_f = (res.x, res.fun) if is_feasible(np.array([res.fun]))[0] else \
            (res.X[ok][np.argmin(res.F[ok])], float(np.min(res.F[ok])))
        x_t, _, rep_t, rank = select_certified(local, res.X[ok], res.F[ok], best, best_f)
        tuned = gains_from_vector(study, start, x_t)
        x_start = vector_from_gains(study, start)
        evals, linear, robust = {}, {}, {}
        for name, x in (("start", x_start), ("tuned", x_t)):
            evals[f"{name}/tuning"] = local.evaluate(x[None])
            linear[f"{name}/tuning"] = rep_t if name == "tuned" else linear_analysis(local, x)
            if sets.held_out:
                rob = evaluate_robustness(robot, study, gains_from_vector(study, start, x), sets.held_out, engine,
                                          label=name, chunks=chunks)
                robust[name] = rob
                evals[f"{name}/held-out"] = rob.evaluation
                certified = sets.held_out[:HELD_OUT_CERTIFIED]
                linear[f"{name}/held-out"] = linear_analysis(dataclasses.replace(local, robots=certified), x)
    return TuneOutcome(study, sets, start, tuned, x_start, x_t, evals, linear, res, rank,
                       time.perf_counter() - t0, robust)


def _search(robot: Robot, study: Study, start: LawGains, sets: RobotSets, engine: Engine,
            checkpoint: str | Path | None, resume: bool, progress: bool,
            chunks: int | None) -> tuple[OptimResult, TuneProblem]:
    """The global search (and polish) on the tuning set through ``engine``."""
    problem = TuneProblem(robot, study, start, sets.tuning, threads=engine.threads)
    space = search_space(study)
    pop = population_size(study.optimiser, study.dimension)
    k = chunks or chunk_count(pop, len(sets.tuning) * len(study.scenarios), study.scenarios[0].ticks, engine.slots)
    try:
        res = optimise(problem, space, study.optimiser, study.budget, study.seed,
                       x0=vector_from_gains(study, start), executor=engine.executor, workers=k,
                       checkpoint=checkpoint, resume=resume, progress=progress,
                       run_id=f"{study.fingerprint()}:{robot.name}:{hash_robot(robot)}:verify-constraints")
    except ExecutorLost as exc:
        raise ExecutorLost(engine.label, exc.field, exc.reason) from None
    return res, problem


def hash_robot(robot: Robot) -> str:
    """A short content hash of a robot description (for the checkpoint's run identity)."""
    content: tuple = (robot.gravity, robot.joints, robot.sensors)
    if isinstance(robot, UrdfRobotDescription):
        content += (robot.digest, robot.gravity_vector)
    return hashlib.sha256(repr(content).encode()).hexdigest()[:12]


def outcome_summary(o: TuneOutcome) -> list[str]:
    """Headline lines of a tuning run: objective before/after on both sets, the certificate."""
    s = o.study
    ev = o.evaluations
    broke = int(np.sum(~is_feasible(o.result.F)))
    lines = [f"## {s.law.name}: study {s.name!r}, budget {s.budget}, seed {s.seed}",
             f"evaluations {o.result.evaluations} ({o.result.replayed} replayed from the checkpoint), "
             f"wall time {o.seconds:.1f} s",
             f"{broke} of {len(o.result.F)} candidates broke fjr verify's discrete obligations (explicit proxy bound, "
             "Newton certificate, sampled-data stability at dt, the law's own stability condition: constraints of the "
             "search, not simulated); the tuned "
             "gains meet them",
             f"objective on the tuning set   ({len(o.sets.tuning)} robots x {len(s.scenarios)} scenarios): "
             f"start {float(ev['start/tuning'].objective[0]):.4g} -> tuned {float(ev['tuned/tuning'].objective[0]):.4g}"
             f"  ({100 * o.improvement('tuning'):.1f} % better)"]
    if "start/held-out" in ev:
        lines.append(f"objective on the held-out set ({len(o.sets.held_out)} robots, never seen by the search): "
                     f"start {float(ev['start/held-out'].objective[0]):.4g} -> tuned "
                     f"{float(ev['tuned/held-out'].objective[0]):.4g}  "
                     f"({100 * o.improvement('held-out'):.1f} % better)")
    if o.robustness:
        lines += ["held-out " + line for line in limits_lines(list(o.robustness.values()))]
        if len(o.sets.held_out) > HELD_OUT_CERTIFIED:
            lines.append(f"held-out certificates below are over the first {HELD_OUT_CERTIFIED} of the "
                         f"{len(o.sets.held_out)} held-out robots (each robot's decay rate is checked above)")
    cert = o.linear["tuned/tuning"].certificate
    bound = s.objective.min_decay_rate
    if cert.certified:
        verdict = "meets" if cert.decay_rate >= bound else "DOES NOT meet"
        lines.append(f"certified decay rate (common quadratic Lyapunov function over the tuning set): "
                     f"{cert.decay_rate:.4g} 1/s, {verdict} the study's bound {bound:g} 1/s"
                     + (f" (candidate ranked {o.rank + 1} by objective)" if o.rank else ""))
    else:
        lines.append(f"NOT certified: no common quadratic Lyapunov function over the tuning set "
                     f"(bound {bound:g} 1/s); slowest mode decays at {cert.spectral_decay_rate:.4g} 1/s")
    lines.append(CERTIFICATE_SCOPE)
    return lines


def outcome_report(o: TuneOutcome) -> str:
    """The Markdown results of a tuning run: summary, tuned gains, before/after table, modes."""
    order = [k for k in ("start/tuning", "tuned/tuning", "start/held-out", "tuned/held-out") if k in o.evaluations]
    paper = str(getattr(o.start, "source", "")).endswith("paper.toml")
    label = {k: k.replace("start", "paper" if paper else "start") for k in order}
    cols = {label[k]: o.evaluations[k] for k in order}
    certs = {label[k]: o.linear[k] for k in order}
    gains_line = "tuned gains: " + ", ".join(
        f"{b.name} = {getattr(o.tuned, b.name)}" for b in o.study.tune)
    return "\n".join([*outcome_summary(o), "", gains_line, "",
                      "Worst case over the set's robots (nominal robot in brackets for the tuning set):", "",
                      compare_table(o.study, cols, certs), "",
                      "Slowest modes of the linearised loop at the equilibrium (nominal robot):", "",
                      modes_table({label["start/tuning"]: o.linear["start/tuning"].modes,
                                   label["tuned/tuning"]: o.linear["tuned/tuning"].modes}), ""])
