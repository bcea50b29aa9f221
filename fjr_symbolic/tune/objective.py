"""The tuning objective: every candidate on every robot x scenario, scored by the paper's indexes.

For a population of C candidate gain vectors, R robots and S scenarios, one batched call
of the compiled simulator (:class:`fjr_symbolic.sim.Simulator.run_batch`, the C x R x S
runs as columns; the perturbed plants, set points, disturbances and encoder resolutions
are inputs, so one compiled horizon serves them all) gives the step responses, and
:mod:`fjr_symbolic.metrics` their indexes.  The cost of one run is

.. math::

    c = \\sum_k w_k \\sum_{j} I_{k,j} / s_k

over the indexes ``k`` in amp, e_ss, t_s, overshoot, chatter (per joint ``j``) and effort
(per run), weights ``w`` and scales ``s`` from the study (``t_s = inf``, never settled, counts
as twice the run's duration, so that a response that creeps and never arrives -- whose
residual amplitude is 0 -- does not look good).  The candidate's objective is the worst case or the mean of
``c`` over the R x S runs, plus two penalties (weight ``penalty`` of the study):

* saturation: ``penalty * max(0, f_sat - f_max)`` with ``f_sat`` the largest fraction of
  a run during which some joint sat at its torque limit;
* stability margin: ``penalty * max(0, (r_min - r) / r_min)`` with ``r`` the slowest
  decay rate of the linearised closed loops of the robots (their eigenvalues,
  :func:`fjr_symbolic.linear.linearise`) and ``r_min`` the study's ``min_decay_rate``; a loop
  whose equilibrium cannot be found, or saturates there, counts as ``r = -r_min``.  The
  eigenvalue rate is an upper bound of the LMI-certified rate (a common Lyapunov function
  cannot decay faster than the slowest mode), cheap enough for every candidate; the LMI
  itself certifies the result (:func:`fjr_symbolic.tune.report.select_certified`).

What the optimiser minimises (calling the problem) is that objective only for candidates that
meet ``fjr verify``'s gain-dependent discrete obligations (:mod:`fjr_symbolic.tune.constraints`:
the explicit proxy bound, the Newton certificate, the sampled-data stability at the study's dt);
the others are not simulated and get ``INFEASIBLE`` plus their violations.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import numpy as np

from fjr_symbolic.gains import LawGains
from fjr_symbolic.laws import LawSpec
from fjr_symbolic.linear import linearise, robot_loop
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim import (
    BatchResult,
    Scenario,
    Simulator,
    gain_vector,
    resolution_vector,
    spectral_decay_rate,
)
from fjr_symbolic.tune.constraints import search_values, violations
from fjr_symbolic.tune.perturb import param_matrix
from fjr_symbolic.tune.space import gains_from_vector, set_points
from fjr_symbolic.tune.study import Study

PER_JOINT = ("amp", "e_ss", "t_s", "overshoot", "chatter")
"""Indexes reported per joint (``overshoot`` is the metrics module's ``overshoot_pct``;
``chatter`` = ``sum_k |tau_{k+1} - tau_k| / duration`` over the control periods [Nm/s])."""


def sim_scenario(study: Study) -> Scenario:
    """The simulator's structural scenario of a study: its first scenario (the numeric fields -- set
    point, disturbance -- are inputs, set per run from each scenario)."""
    return study.scenarios[0]


@functools.lru_cache(maxsize=16)
def _simulator(robot: Robot, law: LawSpec, scenario: Scenario, threads: int, thread_id: int) -> Simulator:
    """One simulator per process and thread (a Simulator's buffers are not shared between threads,
    e.g. in a Dask worker with several threads); compiled horizon from the disk cache after the first build."""
    return Simulator(robot, law, scenario, threads=threads)


@dataclass(frozen=True)
class Evaluation:
    """Indexes of C candidates on R robots x S scenarios."""

    indexes: dict[str, np.ndarray]
    """amp, e_ss, t_s, overshoot: (C, R, S, n); effort, saturated_fraction, peak_torque: (C, R, S[, n])."""
    decay_rate: np.ndarray
    """Slowest eigenvalue decay rate of each linearised loop, (C, R) [1/s] (-inf if not found)."""
    run_cost: np.ndarray
    """Weighted cost of each run, (C, R, S)."""
    objective: np.ndarray
    """Objective with penalties, (C,)."""
    sat_penalty: np.ndarray
    """Saturation penalty, (C,)."""
    decay_penalty: np.ndarray
    """Stability-margin penalty, (C,)."""


@dataclass(frozen=True)
class TuneProblem:
    """The study's objective on a set of robots; picklable, so it runs in any Executor's worker.

    Calling it with physical candidates ``X`` of shape (C, d) returns what the search minimises (C,):
    the objective of the candidates that meet the constraints, ``INFEASIBLE`` plus the violations of
    the others (not simulated).
    """

    robot: Robot
    """The nominal robot (the controller's model, the simulator's compiled structure)."""
    study: Study
    """The study."""
    base: LawGains
    """Start gains of ``study.law`` (gains neither tuned nor fixed come from here)."""
    robots: tuple[Robot, ...]
    """The plants every candidate runs on (the tuning set, or the held-out set for reports)."""
    threads: int = 2
    """Threads of each batched simulator call (1 inside a process pool of 2 on 2 cores)."""
    max_batch: int = 512
    """Largest number of runs in one simulator call (memory bound)."""

    def __call__(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        G = self.gain_vectors(X)
        rates = self.decay_rates(G)
        viol = violations(self, X, G, rates)
        values = search_values(np.zeros(len(X)), viol)
        feasible = values == 0
        if feasible.any():
            values[feasible] = score(self.study, self.simulate(G[feasible]), rates[feasible]).objective
        return values

    def constraint_violations(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Per constraint of :mod:`fjr_symbolic.tune.constraints` the violation of each candidate, (C,)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        G = self.gain_vectors(X)
        return violations(self, X, G, self.decay_rates(G))

    def gain_vectors(self, X: np.ndarray) -> np.ndarray:
        """The simulator's gain vectors of the candidates, (C, G)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        law, n = self.study.law, self.robot.n
        return np.stack([gain_vector(law, gains_from_vector(self.study, self.base, x), n) for x in X])

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Simulate and score candidates ``X`` (C, d); see the module docstring."""
        G = self.gain_vectors(X)
        ind = self.simulate(G)
        rates = self.decay_rates(G)
        return score(self.study, ind, rates)

    def simulate(self, G: np.ndarray) -> dict[str, np.ndarray]:
        """Indexes of gain vectors ``G`` (C, G) on every robot x scenario, arrays (C, R, S, ...)."""
        return self.simulate_batches(G, keep=False)[0]

    def simulate_batches(self, G: np.ndarray, keep: bool = True) -> tuple[dict[str, np.ndarray], list[BatchResult]]:
        """The indexes of :meth:`simulate` and, with ``keep``, the simulator's batches (in column order)."""
        study = self.study
        sim = _simulator(self.robot, study.law, sim_scenario(study), self.threads, threading.get_ident())
        C, R, S = G.shape[0], len(self.robots), len(study.scenarios)
        plants = param_matrix(self.robots)                                   # (R, P)
        res = np.stack([resolution_vector(r) for r in self.robots])         # (R, 2n)
        qd = np.array([sc.qd for sc in study.scenarios])                    # (S, n)
        dist = np.stack([sc.disturbance_input() for sc in study.scenarios])  # (S, n + 2)
        # column order: candidate-major, then robot, then scenario
        ci, ri, si = (a.ravel() for a in np.meshgrid(np.arange(C), np.arange(R), np.arange(S), indexing="ij"))
        out: dict[str, list[np.ndarray]] = {}
        batches = []
        for lo in range(0, ci.size, self.max_batch):
            sl = slice(lo, lo + self.max_batch)
            b = sim.run_batch(list(G[ci[sl]]), list(plants[ri[sl]]), qd=qd[si[sl]].T, disturbance=dist[si[sl]].T,
                              resolution=res[ri[sl]].T)
            for k, v in b.indexes().items():
                out.setdefault(k, []).append(v)
            out.setdefault("chatter", []).append(torque_chatter(b.tau, study.duration))
            if keep:
                batches.append(b)
        ind = {k: np.concatenate(v).reshape(C, R, S, *v[0].shape[1:]) for k, v in out.items()}
        ind["overshoot"] = ind.pop("overshoot_pct")
        return ind, batches

    def decay_rates(self, G: np.ndarray) -> np.ndarray:
        """Slowest decay rate of the linearised loop of each candidate x robot, (C, R) [1/s].

        The loop is linearised at the equilibrium of every distinct set point of the
        scenarios; the slowest over the set points is returned.
        """
        study = self.study
        C, R = G.shape[0], len(self.robots)
        plants = param_matrix(self.robots)
        qd = set_points(study)
        ci, ri, qi = (a.ravel() for a in np.meshgrid(np.arange(C), np.arange(R), np.arange(len(qd)), indexing="ij"))
        lin = linearise(robot_loop(self.robot, study.law, sim_scenario(study).scheme), qd[qi], G[ci], plants[ri],
                        study.dt, self.robot.vector("torque_limit"))
        rates = np.array([spectral_decay_rate(a, study.dt) if ok else -np.inf for a, ok in zip(lin.A, lin.ok)])
        return rates.reshape(C, R, len(qd)).min(axis=2)


def torque_chatter(tau: np.ndarray, duration: float) -> np.ndarray:
    """Total variation of the applied torque per second, ``sum_k |tau_{k+1} - tau_k| / duration`` [Nm/s].

    ``tau`` has shape (..., n, T); the last sample acts after the record and is left out,
    as in :func:`fjr_symbolic.metrics.control_effort`.
    """
    tau = np.asarray(tau, dtype=float)[..., :-1]
    return np.sum(np.abs(np.diff(tau, axis=-1)), axis=-1) / duration


def score(study: Study, ind: dict[str, np.ndarray], rates: np.ndarray) -> Evaluation:
    """Weighted cost, aggregate and penalties (module docstring) from the indexes and decay rates."""
    w, s = study.weights(), study.scales()
    C = rates.shape[0]
    run = np.zeros(ind["amp"].shape[:3])
    for k in PER_JOINT:
        v = ind[k]
        if k == "t_s":
            v = np.where(np.isfinite(v), v, 2.0 * study.duration)
        run = run + w[k] * np.sum(v, axis=-1) / s[k]
    run = run + w["effort"] * ind["effort"] / s["effort"]
    run = np.where(np.isfinite(run), run, 1e6)
    flat = run.reshape(C, -1)
    agg = flat.max(axis=1) if study.objective.aggregate == "worst" else flat.mean(axis=1)
    o = study.objective
    sat = ind["saturated_fraction"].reshape(C, -1).max(axis=1)
    sat_pen = o.penalty * np.maximum(0.0, sat - o.saturation_fraction)
    worst_rate = rates.min(axis=1)
    if o.min_decay_rate > 0:
        r = np.where(np.isfinite(worst_rate), worst_rate, -o.min_decay_rate)
        decay_pen = o.penalty * np.maximum(0.0, (o.min_decay_rate - r) / o.min_decay_rate)
    else:
        decay_pen = o.penalty * (~(worst_rate > 0)).astype(float)
    return Evaluation(indexes=ind, decay_rate=rates, run_cost=run, objective=agg + sat_pen + decay_pen,
                      sat_penalty=sat_pen, decay_penalty=decay_pen)
