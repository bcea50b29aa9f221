"""Monte-Carlo robustness of given gains: a population of robots x the study's scenarios.

The population is drawn from the study's uncertainty box (:func:`draw_population`: the
held-out stream of :func:`fjr_symbolic.tune.perturb.robot_sets`, so robot ``i`` is the same
robot as the ``i``-th held-out robot of ``fjr tune``) or given as robot files.  Every robot
runs every scenario of the study with the gains, in chunks of robots through an
:class:`~fjr_symbolic.tune.cluster.Engine` (this process, a process pool or Dask), each
chunk one batched call of the compiled simulator
(:meth:`fjr_symbolic.tune.objective.TuneProblem.simulate`) plus the linearised loops'
decay rates (:meth:`~fjr_symbolic.tune.objective.TuneProblem.decay_rates`); chunks are
gathered in submission order, so the numbers do not depend on where they ran.

What "meets the study's limits" means (:class:`Limits`), per robot, over all its runs:

* ``saturation``: the largest fraction of a run during which some joint sat at its
  torque limit is ``<= objective.saturation_fraction`` in every scenario;
* ``decay``: the slowest eigenvalue decay rate of the linearised sampled loop
  (:func:`fjr_symbolic.linear.linearise`; the largest-modulus eigenvalue of ``A``, at every set
  point) is ``>= objective.min_decay_rate``, or ``> 0`` (stable) when the study's bound is 0
  (the objective's stability-margin penalty counts exactly these);
* optional per-index thresholds (``--limit amp=2e-3,2e-3``): an upper bound per joint of
  amp, e_ss [rad], t_s [s] (never settled counts as ``inf``), overshoot [%], chatter
  [Nm/s], in every scenario.

Statistics per index, scenario and joint, over the robots (:meth:`Robustness.stats`): the
empirical quantiles 50/90/99 % (``numpy.quantile(..., method="inverted_cdf")``: the
smallest sample whose empirical CDF reaches q, so ``inf`` settling times stay ``inf``), the
worst case (the maximum) and, for an index with a threshold, the fraction of robots that
meet it.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.gains import LawGains
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim import gain_vector
from fjr_symbolic.tune.cluster import Engine, EngineKind, chunk_count
from fjr_symbolic.tune.objective import PER_JOINT, Evaluation, TuneProblem, score
from fjr_symbolic.tune.perturb import robot_sets
from fjr_symbolic.tune.study import Study

QUANTILES: tuple[float, ...] = (0.5, 0.9, 0.99)
"""Quantiles reported per index [-]."""

UNITS: dict[str, str] = {"amp": "rad", "e_ss": "rad", "t_s": "s", "overshoot": "%", "chatter": "Nm/s"}
"""Units of the per-joint indexes."""


@dataclass(frozen=True)
class Limits:
    """What a robot must meet (module docstring)."""

    saturation_fraction: float
    """Largest allowed fraction of a run with a joint at its torque limit [-]."""
    min_decay_rate: float
    """Smallest allowed decay rate of the linearised loop [1/s] (0: must be stable, > 0)."""
    thresholds: tuple[tuple[str, tuple[float, ...]], ...] = ()
    """(index, upper bound per joint) for indexes in :data:`PER_JOINT` [index's unit]."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.saturation_fraction) and 0.0 <= self.saturation_fraction <= 1.0):
            raise FJRInputError("<api>", "saturation_fraction", f"must be in [0, 1], got {self.saturation_fraction}")
        if not (math.isfinite(self.min_decay_rate) and self.min_decay_rate >= 0.0):
            raise FJRInputError("<api>", "min_decay_rate", f"must be finite and >= 0, got {self.min_decay_rate}")
        seen = set()
        for name, values in self.thresholds:
            if name not in PER_JOINT or name in seen:
                raise FJRInputError("<command line>", "--limit", f"{name!r} is not one of {', '.join(PER_JOINT)} "
                                                                "or is given twice")
            seen.add(name)
            if not values or not all(isinstance(v, float) and v >= 0 and not math.isnan(v) for v in values):
                raise FJRInputError("<command line>", "--limit", f"{name}: bounds must be numbers >= 0, got {values}")

    @classmethod
    def from_study(cls, study: Study, thresholds: Sequence[tuple[str, tuple[float, ...]]] = ()) -> Limits:
        """The study's saturation and decay-rate limits, plus per-index thresholds."""
        out = cls(study.objective.saturation_fraction, study.objective.min_decay_rate, tuple(thresholds))
        for name, values in out.thresholds:
            if len(values) != study.n:
                raise FJRInputError("<command line>", "--limit", f"{name} needs {study.n} bounds (one per joint), "
                                                                f"got {len(values)}")
        return out


def parse_limit(text: str, n: int) -> tuple[str, tuple[float, ...]]:
    """``INDEX=V`` (all joints) or ``INDEX=V1,...,Vn`` -> (index, bounds)."""
    name, sep, rest = text.partition("=")
    try:
        values = tuple(float(v) for v in rest.split(",")) if sep else ()
    except ValueError:
        values = ()
    if not values or name.strip() not in PER_JOINT:
        raise FJRInputError("<command line>", "--limit", f"must be INDEX=VALUE[,VALUE...] with INDEX one of "
                                                        f"{', '.join(PER_JOINT)}, got {text!r}")
    if len(values) == 1:
        values = values * n
    return name.strip(), values


def draw_population(robot: Robot, study: Study, count: int) -> tuple[Robot, ...]:
    """``count`` robots drawn from the study's uncertainty box (the held-out stream of its seed).

    Raises
    ------
    FJRInputError
        If ``count < 1``, the joint counts differ, or the spreads are too wide for A1.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise FJRInputError("<command line>", "--count", f"must be an integer >= 1, got {count!r}")
    unc = dataclasses.replace(study.uncertainty, held_out_robots=count, tuning_robots=1)
    return robot_sets(robot, dataclasses.replace(study, uncertainty=unc)).held_out


BATCH_RUNS = 64
"""Runs per simulator call of the Monte-Carlo [-].  Every call has exactly this many columns
(the last group of robots is padded with copies of its last robot, dropped afterwards): the
mapped horizon is built once per process and size (building it costs ~5 ms per column,
:func:`fjr_symbolic.sim.batch.mapped`), so a varying last batch would cost more than its runs."""


def _chunk(problem: TuneProblem, G: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Indexes and decay rates of gain vectors ``G`` on the chunk's robots (runs on a worker)."""
    R, S = len(problem.robots), len(problem.study.scenarios)
    per_call = max(1, BATCH_RUNS // S)
    padded = -(-R // per_call) * per_call
    robots = problem.robots + (problem.robots[-1],) * (padded - R)
    sim = dataclasses.replace(problem, robots=robots, max_batch=per_call * S)
    full = sim.simulate(G)
    assert isinstance(full, dict)
    return {k: v[:, :R] for k, v in full.items()}, problem.decay_rates(G)


@dataclass(frozen=True, eq=False)
class Robustness:
    """One gain set on a population (arrays over robots R, scenarios S, joints n)."""

    study: Study
    """The study (scenarios, limits)."""
    label: str
    """Name of the gains (e.g. the gains file)."""
    robots: tuple[str, ...]
    """Robot names, population order."""
    evaluation: Evaluation
    """Indexes (1, R, S, ...), decay rates (1, R), run costs and objective of the gains."""
    limits: Limits
    """What a robot must meet."""
    failures: tuple[tuple[int, str], ...] = field(repr=False)
    """(robot index, 0-based, every reason it fails), population order; printed and written 1-based
    (robot ``i + 1``, the ``held-out i + 1`` of ``fjr tune``)."""

    @property
    def passed(self) -> np.ndarray:
        """Robots that meet every limit, (R,) bool."""
        ok = np.ones(len(self.robots), dtype=bool)
        ok[[i for i, _ in self.failures]] = False
        return ok

    @property
    def pass_fraction(self) -> float:
        """Fraction of the robots that meet every limit [-]."""
        return float(np.mean(self.passed))

    def values(self, index: str) -> np.ndarray:
        """Index values, (R, S, n) for a per-joint index, (R, S) for effort / saturated_fraction."""
        return self.evaluation.indexes[index][0]

    def stats(self) -> list[dict[str, object]]:
        """Per index, scenario and joint: quantiles, worst case, fraction meeting its threshold."""
        thr = dict(self.limits.thresholds)
        rows = []
        for k in PER_JOINT:
            v = self.values(k)
            for s, sc in enumerate(self.study.scenarios):
                for j in range(v.shape[2]):
                    col = v[:, s, j]
                    q = np.quantile(col, QUANTILES, method="inverted_cdf")
                    frac = float(np.mean(col <= thr[k][j])) if k in thr else None
                    rows.append({"index": k, "unit": UNITS[k], "scenario": sc.name, "joint": j + 1,
                                 "quantiles": {f"{100 * p:g}": float(x) for p, x in zip(QUANTILES, q)},
                                 "worst": float(np.max(col)), "threshold": thr[k][j] if k in thr else None,
                                 "fraction_meeting": frac})
        return rows

    def limit_fractions(self) -> dict[str, float]:
        """Fraction of robots meeting the saturation limit, the decay-rate limit and all limits."""
        sat = self.values("saturated_fraction").max(axis=1)
        return {"saturation": float(np.mean(sat <= self.limits.saturation_fraction)),
                "decay": float(np.mean(_decay_ok(self.evaluation.decay_rate[0], self.limits))),
                "all": self.pass_fraction}

    def to_json(self) -> dict[str, object]:
        """JSON-ready summary (``inf`` as ``null``)."""
        out = _finite({"study": self.study.name, "gains": self.label, "robots": len(self.robots),
                        "scenarios": [sc.name for sc in self.study.scenarios],
                        "limits": {"saturation_fraction": self.limits.saturation_fraction,
                                   "min_decay_rate": self.limits.min_decay_rate,
                                   "thresholds": {k: list(v) for k, v in self.limits.thresholds}},
                        "fraction_meeting": self.limit_fractions(), "stats": self.stats(),
                        "decay_rate": {"worst": float(np.min(self.evaluation.decay_rate[0])),
                                       "quantiles_low": {f"{100 * (1 - p):g}": float(x) for p, x in zip(
                                           QUANTILES, np.quantile(self.evaluation.decay_rate[0],
                                                                  [1 - p for p in QUANTILES], method="inverted_cdf"))}},
                        "saturated_fraction_worst": float(np.max(self.values("saturated_fraction"))),
                        "failing": [{"robot": i + 1, "name": self.robots[i], "reasons": r}
                                    for i, r in self.failures]})
        assert isinstance(out, dict)
        return out


def _finite(obj: object) -> object:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _decay_ok(rate: np.ndarray, limits: Limits) -> np.ndarray:
    return rate >= limits.min_decay_rate if limits.min_decay_rate > 0 else rate > 0


def failures(study: Study, ev: Evaluation, limits: Limits) -> tuple[tuple[int, str], ...]:
    """Every robot that misses a limit, with the reasons (module docstring)."""
    ind, names = ev.indexes, [sc.name for sc in study.scenarios]
    sat, rate = ind["saturated_fraction"][0], ev.decay_rate[0]
    thr = dict(limits.thresholds)
    out = []
    for r in range(rate.shape[0]):
        why = []
        for s, name in enumerate(names):
            if sat[r, s] > limits.saturation_fraction:
                why.append(f"saturated {100 * sat[r, s]:.3g} % of {name!r} > {100 * limits.saturation_fraction:g} %")
        if not _decay_ok(rate[r:r + 1], limits)[0]:
            why.append(f"decay rate {rate[r]:.4g} 1/s < {limits.min_decay_rate:g} 1/s" if limits.min_decay_rate > 0
                       else f"linearised loop not stable (decay rate {rate[r]:.4g} 1/s)")
        for k, bounds in thr.items():
            v = ind[k][0, r]
            for s, name in enumerate(names):
                for j, b in enumerate(bounds):
                    if not v[s, j] <= b:
                        why.append(f"{k} joint {j + 1} = {v[s, j]:.4g} {UNITS[k]} > {b:g} in {name!r}")
        if why:
            out.append((r, "; ".join(why)))
    return tuple(out)


def evaluate_robustness(robot: Robot, study: Study, gains: LawGains, robots: Sequence[Robot],
             engine: Engine | None = None, limits: Limits | None = None, label: str = "gains",
             chunks: int | None = None) -> Robustness:
    """The gains on every robot x scenario, through ``engine`` (this process if ``None``).

    Parameters
    ----------
    robot : Robot
        The controller's (nominal) robot.
    study : Study
        Scenarios, law and limits.
    gains : LawGains
        Gains of ``study.law``.
    robots : sequence of Robot
        The population (plants).
    engine : Engine, optional
        Where the chunks run.
    limits : Limits, optional
        Default: :meth:`Limits.from_study`.
    label : str
        Name of the gains in reports.
    chunks : int, optional
        Chunks of robots (default :func:`~fjr_symbolic.tune.cluster.chunk_count`).
    """
    cls = study.law.gains_class
    if cls is None or not isinstance(gains, cls):
        raise FJRInputError("<api>", "gains", f"must be the gains of {study.law.name}, got {type(gains).__name__}")
    robots = tuple(robots)
    if not robots:
        raise FJRInputError("<api>", "robots", "the population is empty")
    for r in robots:
        if r.n != robot.n:
            raise FJRInputError(r.source, "joint", f"has {r.n} joints, the controller's robot {robot.n}")
    gains.check_joints(robot.n)
    limits = limits or Limits.from_study(study)
    threads = engine.threads if engine is not None else 2
    G = gain_vector(study.law, gains, robot.n)[None, :]
    runs = len(study.scenarios)
    ticks = study.scenarios[0].ticks
    k = chunks or chunk_count(len(robots), runs, ticks, engine.slots if engine is not None else 1)
    per_call = max(1, BATCH_RUNS // runs)          # robots per simulator call; chunks are whole calls
    blocks = [np.arange(lo, min(lo + per_call, len(robots))) for lo in range(0, len(robots), per_call)]
    edges = np.linspace(0, len(blocks), min(k, len(blocks)) + 1).round().astype(int)
    parts = [np.concatenate(blocks[a:b]) for a, b in zip(edges[:-1], edges[1:]) if b > a]
    problems = [TuneProblem(robot, study, gains, tuple(robots[i] for i in p), threads=threads) for p in parts]
    if engine is None or engine.executor is None or engine.kind is EngineKind.IN_PROCESS:
        outs = [_chunk(p, G) for p in problems]
    else:
        futures = [engine.executor.submit(_chunk, p, G) for p in problems]
        outs = [f.result() for f in futures]  # submission order
    ind = {key: np.concatenate([o[0][key] for o in outs], axis=1) for key in outs[0][0]}
    rates = np.concatenate([o[1] for o in outs], axis=1)
    ev = score(study, ind, rates)
    return Robustness(study, label, tuple(r.name for r in robots), ev, limits, failures(study, ev, limits))


def summary_table(results: Sequence[Robustness]) -> str:
    """Markdown: per index, scenario and joint, the quantiles and worst case of each gain set side by side."""
    first = results[0]
    head = ["index", "scenario", "joint"]
    for res in results:
        head += [f"{res.label} p{p}" for p in ("50", "90", "99")] + [f"{res.label} worst"]
        if first.limits.thresholds:
            head.append(f"{res.label} meets")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    stats = [res.stats() for res in results]
    for i, row in enumerate(stats[0]):
        cells = [f"{row['index']} [{row['unit']}]", str(row["scenario"]), str(row["joint"])]
        for st in stats:
            r = st[i]
            quantiles = r["quantiles"]
            assert isinstance(quantiles, dict)
            cells += [_fmt(v) for v in quantiles.values()] + [_fmt(r["worst"])]
            frac = r["fraction_meeting"]
            if first.limits.thresholds:
                cells.append("" if frac is None else f"{100 * float(frac):.1f} %")  # type: ignore[arg-type]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _fmt(v: object) -> str:
    x = float(v)  # type: ignore[arg-type]
    return "never" if x == math.inf else f"{x:.4g}"


def limits_lines(results: Sequence[Robustness]) -> list[str]:
    """One line per gain set: the fractions meeting the saturation, decay and all limits."""
    out = []
    for res in results:
        f, lim = res.limit_fractions(), res.limits
        bound = f">= {lim.min_decay_rate:g} 1/s" if lim.min_decay_rate > 0 else "> 0 (stable)"
        out.append(f"{res.label}: {100 * f['all']:.1f} % of {len(res.robots)} robots meet every limit "
                   f"(saturation <= {100 * lim.saturation_fraction:g} % of a run: {100 * f['saturation']:.1f} %; "
                   f"decay rate {bound}: {100 * f['decay']:.1f} %"
                   + (f"; thresholds {', '.join(k for k, _ in lim.thresholds)}" if lim.thresholds else "") + ")")
    return out


def failing_lines(res: Robustness, limit: int = 10) -> list[str]:
    """The first ``limit`` failing robots with their reasons."""
    lines = [f"  robot {i + 1} ({res.robots[i]}): {why}" for i, why in res.failures[:limit]]
    if len(res.failures) > limit:
        lines.append(f"  ... and {len(res.failures) - limit} more (all of them in --json)")
    return lines


def write_robustness_json(results: Sequence[Robustness], path: str | Path) -> Path:
    """The summaries of every gain set, atomically."""
    text = json.dumps({"results": [r.to_json() for r in results]}, indent=2, allow_nan=False)
    return atomic_write(path, text + "\n", "--json")


def plot_robustness(results: Sequence[Robustness], path: str | Path) -> Path:
    """Histogram (bars) and empirical CDF (line) of every per-joint index, all scenarios pooled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = results[0]
    n = first.values("amp").shape[2]
    fig, axes = plt.subplots(len(PER_JOINT), n, figsize=(4.2 * n, 2.4 * len(PER_JOINT)), squeeze=False)
    thr = dict(first.limits.thresholds)
    for row, k in enumerate(PER_JOINT):
        for j in range(n):
            ax = axes[row][j]
            cdf = ax.twinx()
            pooled = np.concatenate([res.values(k)[:, :, j].ravel() for res in results])
            finite_all = pooled[np.isfinite(pooled)]
            bins = np.histogram_bin_edges(finite_all, bins=30) if finite_all.size else 30
            for c, res in enumerate(results):
                v = res.values(k)[:, :, j].ravel()
                finite = v[np.isfinite(v)]
                colour = f"C{c}"
                if finite.size:
                    ax.hist(finite, bins=bins, color=colour, alpha=0.35, label=res.label)
                if finite.size < v.size:
                    ax.text(0.02, 0.92 - 0.1 * c, f"{res.label}: {100 * (1 - finite.size / v.size):.0f} % never",
                            transform=ax.transAxes, fontsize=7, color=colour)
                xs = np.sort(v)
                ys = np.arange(1, xs.size + 1) / xs.size
                cdf.step(np.where(np.isfinite(xs), xs, np.nan), ys, where="post", color=colour, lw=1.2)
            if k in thr:
                ax.axvline(thr[k][j], color="k", ls="--", lw=0.8)
            cdf.set_ylim(0, 1.02)
            ax.set_title(f"{k} joint {j + 1} [{UNITS[k]}]", fontsize=9)
            ax.tick_params(labelsize=7)
            cdf.tick_params(labelsize=7)
            if row == 0 and j == 0:
                ax.legend(fontsize=7)
    fig.suptitle(f"{first.study.name}: {len(first.robots)} robots x {len(first.study.scenarios)} scenarios "
                 "(bars: histogram, line: CDF)", fontsize=10)
    fig.tight_layout()
    target = Path(path)
    tmp = target.with_name(target.stem + ".tmp" + target.suffix)
    try:
        fig.savefig(tmp, dpi=90)
        tmp.replace(target)
    except OSError as exc:
        raise FJRInputError(str(target), "--plot", f"cannot be written: {exc.strerror}") from None
    finally:
        plt.close(fig)
    return target
