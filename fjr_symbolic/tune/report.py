"""What a tuning run reports: the certificate of the result, the before/after table, the plots.

* :func:`linear_analysis` linearises the closed loop of given gains on a set of robots
  (:func:`fjr_symbolic.linear.linearise`), certifies a common quadratic Lyapunov function over
  them (:func:`fjr_symbolic.tune.certificate.certify`) and lists the nominal robot's modes.
* :func:`select_certified` walks the evaluated candidates from the best objective down
  and returns the first whose certified decay rate on the tuning set meets the study's
  bound (the search itself penalised the cheaper eigenvalue rate, an upper bound).
* :func:`compare_table` renders paper vs tuned gains on the tuning and the held-out set,
  per index, joint and scenario (worst case over the robots, and the nominal robot).
* :func:`plot_steps` draws the step responses before and after (matplotlib, Agg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fjr_symbolic.linear import linearise, robot_loop
from fjr_symbolic.sim import Mode, modes, spectral_decay_rate
from fjr_symbolic.tune.certificate import Certificate, certify
from fjr_symbolic.tune.objective import PER_JOINT, Evaluation, TuneProblem, sim_scenario
from fjr_symbolic.tune.perturb import param_matrix
from fjr_symbolic.tune.robustness import UNITS
from fjr_symbolic.tune.space import set_points
from fjr_symbolic.tune.study import Study


@dataclass(frozen=True)
class LinearReport:
    """Linear analysis of one gain set on a set of robots."""

    certificate: Certificate
    """Common quadratic Lyapunov function over the robots (tuning or held-out set)."""
    modes: tuple[Mode, ...]
    """Modes of the nominal robot (the first of the set), slowest first."""
    spectral_rates: np.ndarray
    """Slowest eigenvalue decay rate of each robot's loop [1/s]."""
    ok: bool
    """Every robot's equilibrium was found and does not saturate."""


def linear_analysis(problem: TuneProblem, x: np.ndarray) -> LinearReport:
    """Linearise the loops of physical candidate ``x`` on ``problem.robots`` and certify them.

    One matrix per robot and distinct set point (:func:`~fjr_symbolic.tune.space.set_points`);
    the certificate is common to all of them; the modes are those of the first robot at the
    first set point.
    """
    study = problem.study
    G = problem.gain_vectors(np.asarray(x, dtype=float)[None])
    R, qd = len(problem.robots), set_points(study)
    ri, qi = (a.ravel() for a in np.meshgrid(np.arange(R), np.arange(len(qd)), indexing="ij"))
    lin = linearise(robot_loop(problem.robot, study.law, sim_scenario(study).scheme), qd[qi],
                    np.repeat(G, ri.size, axis=0), param_matrix(problem.robots)[ri], study.dt,
                    problem.robot.vector("torque_limit"))
    spectral = np.array([spectral_decay_rate(a, study.dt) if np.all(np.isfinite(a)) else -math.inf for a in lin.A])
    spectral = spectral.reshape(R, len(qd)).min(axis=1)
    ok = bool(np.all(lin.ok))
    cert = certify(list(lin.A), study.dt) if ok else Certificate(False, 1.0, 0.0, float(spectral.min()), None,
                                                                 study.dt, 0)
    md = modes(lin.A[0], study.dt, lin.groups) if np.all(np.isfinite(lin.A[0])) else ()
    return LinearReport(cert, md, spectral, ok)


def select_certified(problem: TuneProblem, X: np.ndarray, F: np.ndarray, best: np.ndarray, best_f: float,
                     tries: int = 10) -> tuple[np.ndarray, float, LinearReport, int]:
    """The best candidate whose certified decay rate meets ``study.objective.min_decay_rate``.

    Tries ``best`` first, then the evaluated candidates ``X`` in order of their objective
    ``F`` (distinct ones, at most ``tries``).  If none qualifies, returns the best
    certified-stable one tried (or ``best`` itself) and the caller reports the shortfall.

    Returns
    -------
    x, f, report, rank : the chosen candidate, its objective, its linear report, its rank (0 = best).
    """
    bound = problem.study.objective.min_decay_rate
    order = np.argsort(F, kind="stable")
    cands = [(np.asarray(best, dtype=float), float(best_f))]
    seen = {tuple(np.round(cands[0][0], 12))}
    for i in order:
        key = tuple(np.round(X[i], 12))
        if key not in seen:
            seen.add(key)
            cands.append((X[i], float(F[i])))
        if len(cands) >= tries:
            break
    fallback = None
    for rank, (x, f) in enumerate(cands):
        rep = linear_analysis(problem, x)
        if rep.certificate.certified and rep.certificate.decay_rate >= bound:
            return x, f, rep, rank
        if fallback is None or rep.certificate.decay_rate > fallback[2].certificate.decay_rate:
            fallback = (x, f, rep, rank)
    assert fallback is not None
    return fallback


def _agg(values: np.ndarray, how: str) -> float:
    v = np.where(np.isfinite(values), values, np.inf)
    return float(np.max(v) if how == "worst" else np.mean(v))


def _fmt(v: float, unit: str) -> str:
    if not math.isfinite(v):
        return "inf"
    if unit == "%":
        return f"{v:.3f}"
    return f"{v:.4g}"


_UNITS = UNITS
"""One unit per index, the same as ``fjr robustness`` prints and the study's limits use (rad, not mrad)."""


def compare_table(study: Study, columns: dict[str, Evaluation], certs: dict[str, LinearReport]) -> str:
    """Markdown table: rows index x joint x scenario; columns ``columns`` (e.g. "paper/tuning").

    Each cell is the worst case over the column's robots (the mean when the study's
    aggregate is ``mean``); columns named ``*tuning`` add the nominal robot's value (their
    first robot) in brackets.
    """
    how = study.objective.aggregate
    names = list(columns)
    head = "| index | joint | scenario | " + " | ".join(names) + " |"
    lines = [head, "|" + "---|" * (3 + len(names))]
    lines.append("| **objective** | | all | " + " | ".join(f"**{float(columns[c].objective[0]):.4g}**"
                                                          for c in names) + " |")
    for k in PER_JOINT:
        for j in range(study.n):
            for s, sc in enumerate(study.scenarios):
                cells = []
                for c in names:
                    v = columns[c].indexes[k][0, :, s, j]
                    cell = _fmt(_agg(v, how), _UNITS[k])
                    if c.endswith("tuning"):
                        cell += f" ({_fmt(float(v[0]), _UNITS[k])})"
                    cells.append(cell)
                lines.append(f"| {k} [{_UNITS[k]}] | {j + 1} | {sc.name} | " + " | ".join(cells) + " |")
    for key, label in (("effort", "effort [Nm^2 s]"), ("saturated_fraction", "saturated fraction [-]")):
        for s, sc in enumerate(study.scenarios):
            cells = [f"{_agg(columns[c].indexes[key][0, :, s], how):.4g}" for c in names]
            lines.append(f"| {label} | | {sc.name} | " + " | ".join(cells) + " |")
    cells = [f"{float(np.min(columns[c].decay_rate[0])):.4g}" for c in names]
    lines.append("| slowest eigenvalue decay [1/s] | | | " + " | ".join(cells) + " |")
    cells = []
    for c in names:
        rep = certs.get(c)
        cells.append("-" if rep is None else (f"{rep.certificate.decay_rate:.4g}" if rep.certificate.certified
                                              else "not certified"))
    lines.append("| certified decay (common P) [1/s] | | | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_steps(problem: TuneProblem, gains: dict[str, np.ndarray], path: Path) -> Path:
    """Step responses on the nominal robot, every scenario, link positions and torques; PNG.

    Parameters
    ----------
    problem : TuneProblem
        Its first robot is plotted.
    gains : dict name -> physical candidate vector (e.g. ``{"paper": x_p, "tuned": x_t}``).
    path : Path
        PNG file to write.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    study = problem.study
    nominal = TuneProblem(problem.robot, study, problem.base, problem.robots[:1], problem.threads)
    S, n = len(study.scenarios), study.n
    fig, axes = plt.subplots(n + 1, S, figsize=(5.5 * S, 2.6 * (n + 1)), squeeze=False, sharex=True)
    for name, x in gains.items():
        _, batches = nominal.simulate_batches(nominal.gain_vectors(np.asarray(x)[None]))
        b = batches[0]
        for s in range(S):
            for j in range(n):
                axes[j, s].plot(b.t, b.q[s, j], label=name)
            for j in range(n):
                axes[n, s].plot(b.t, b.tau[s, j], label=f"{name} tau_{j + 1}", lw=0.8)
    for s, sc in enumerate(study.scenarios):
        axes[0, s].set_title(f"{study.law.name}: {sc.name} ({problem.robot.name})")
        for j in range(n):
            axes[j, s].axhline(sc.qd[j], color="k", lw=0.5, ls="--")
            axes[j, s].set_ylabel(f"q_{j + 1} [rad]")
            axes[j, s].legend(loc="lower right", fontsize=8)
        axes[n, s].set_ylabel("tau_m [Nm]")
        axes[n, s].set_xlabel("t [s]")
        axes[n, s].legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (C, k) that no other row dominates (all <= and one <), as a bool mask."""
    v = np.asarray(values, dtype=float)
    v = np.where(np.isfinite(v), v, np.inf)
    le = np.all(v[:, None, :] <= v[None, :, :], axis=2)
    lt = np.any(v[:, None, :] < v[None, :, :], axis=2)
    dominated = np.any(le & lt, axis=0)
    return ~dominated


def tradeoffs(problem: TuneProblem, X: np.ndarray, joint: int = 0) -> dict[str, np.ndarray]:
    """Worst-case joint indexes of candidates ``X`` over the problem's robots and scenarios.

    Returns ``amp`` [rad], ``t_s`` [s], ``overshoot`` [%] of ``joint`` and the run's ``effort``
    [N^2 m^2 s], each shape (C,), plus ``objective`` (C,) and the Pareto mask over
    (amp, t_s, effort).
    """
    ev = problem.evaluate(np.asarray(X, dtype=float))
    worst = lambda a: np.max(a.reshape(a.shape[0], -1), axis=1)  # noqa: E731
    out = {k: worst(ev.indexes[k][..., joint]) for k in ("amp", "t_s", "overshoot")}
    out["effort"] = worst(ev.indexes["effort"])
    out["objective"] = ev.objective
    out["pareto"] = pareto_mask(np.column_stack([out["amp"], out["t_s"], out["effort"]]))
    return out
