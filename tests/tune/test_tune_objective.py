"""The tuning objective: the weighted score, its penalties, and its runs' bookkeeping."""

from __future__ import annotations

import dataclasses
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from repo_paths import TUNING

from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim import Simulator
from fjr_symbolic.sim.closed_loop import resolution_vector
from fjr_symbolic.tune.objective import TuneProblem, score, sim_scenario
from fjr_symbolic.tune.perturb import robot_sets
from fjr_symbolic.tune.space import vector_from_gains
from fjr_symbolic.tune.study import Study
from fjr_symbolic.tune.study_file import load_study


@pytest.fixture(scope="module")
def tiny() -> Study:
    return load_study(TUNING / "tiny_2dof.toml")


@pytest.fixture(scope="module")
def problem(robot2: RobotDescription, tiny: Study) -> TuneProblem:
    return TuneProblem(robot2, tiny, paper_gains(2).pbc_lse, robot_sets(robot2, tiny).tuning)


def _indexes(C: int = 2, R: int = 2, S: int = 2, n: int = 2) -> dict[str, np.ndarray]:
    shape = (C, R, S, n)
    return {"amp": np.full(shape, 1e-3), "e_ss": np.full(shape, 2e-3), "t_s": np.full(shape, 0.5),
            "overshoot": np.full(shape, 3.0), "chatter": np.full(shape, 500.0), "effort": np.full((C, R, S), 10.0),
            "saturated_fraction": np.zeros((C, R, S)), "peak_torque": np.ones(shape)}


def _study(tiny: Study, **objective: object) -> Study:
    return dataclasses.replace(tiny, objective=dataclasses.replace(tiny.objective, **objective))


def test_score_is_the_weighted_sum(tiny: Study) -> None:
    st = _study(tiny, weights=(("amp", 1.0), ("e_ss", 2.0), ("t_s", 3.0), ("overshoot", 4.0), ("effort", 0.5),
                               ("chatter", 6.0)),
                scales=(("amp", 1e-3), ("e_ss", 1e-3), ("t_s", 1.0), ("overshoot", 1.0), ("effort", 10.0)))
    ev = score(st, _indexes(), np.full((2, 2), 5.0))
    per_run = 2 * (1 * 1 + 2 * 2 + 3 * 0.5 + 4 * 3 + 6 * 0.5) + 0.5 * 1  # chatter: default scale 1000 Nm/s
    np.testing.assert_allclose(ev.run_cost, per_run, rtol=1e-12)
    np.testing.assert_allclose(ev.objective, per_run, rtol=1e-12)
    assert np.all(ev.sat_penalty == 0) and np.all(ev.decay_penalty == 0)


def test_worst_and_mean_aggregates(tiny: Study) -> None:
    ind = _indexes()
    ind["amp"][0, 1, 0, 0] = 11e-3  # one bad run of candidate 0 (+10 mrad, weight 1 per mrad)
    base = dict(weights=(("amp", 1.0),), scales=())
    worst = score(_study(tiny, aggregate="worst", **base), ind, np.full((2, 2), 5.0)).objective
    mean = score(_study(tiny, aggregate="mean", **base), ind, np.full((2, 2), 5.0)).objective
    np.testing.assert_allclose(worst, [12.0, 2.0], rtol=1e-12)
    np.testing.assert_allclose(mean, [2.0 + 10.0 / 4, 2.0], rtol=1e-12)


def test_never_settled_counts_twice_the_duration(tiny: Study) -> None:
    ind = _indexes()
    ind["t_s"][1, 0, 0, 1] = np.inf
    ev = score(_study(tiny, weights=(("t_s", 1.0),), aggregate="worst"), ind, np.full((2, 2), 5.0))
    np.testing.assert_allclose(ev.objective, [1.0, 0.5 + 2 * tiny.duration], rtol=1e-12)


def test_saturation_penalty(tiny: Study) -> None:
    ind = _indexes()
    ind["saturated_fraction"][0, 1, 1] = tiny.objective.saturation_fraction + 0.1
    ind["saturated_fraction"][1, 0, 0] = tiny.objective.saturation_fraction  # at the limit: allowed
    ev = score(tiny, ind, np.full((2, 2), 5.0))
    np.testing.assert_allclose(ev.sat_penalty, [0.1 * tiny.objective.penalty, 0.0], rtol=1e-9)
    assert ev.objective[0] - ev.objective[1] == pytest.approx(0.1 * tiny.objective.penalty, rel=1e-9)


@pytest.mark.parametrize(("bound", "rates", "expected"), [
    (2.0, [[5.0, 1.0], [2.0, 3.0]], [0.5, 0.0]),      # relative shortfall of the slowest robot
    (2.0, [[-np.inf, 3.0], [-1.0, 3.0]], [2.0, 1.5]),  # no equilibrium counts as -bound
    (0.0, [[0.0, 3.0], [1e-3, 3.0]], [1.0, 0.0]),       # bound 0: only a non-decaying loop pays
])
def test_decay_rate_penalty(tiny: Study, bound: float, rates: list, expected: list) -> None:
    ev = score(_study(tiny, min_decay_rate=bound), _indexes(), np.array(rates))
    np.testing.assert_allclose(ev.decay_penalty, np.array(expected) * tiny.objective.penalty, rtol=1e-12)


def test_runs_are_the_simulator_runs(problem: TuneProblem, tiny: Study) -> None:
    """Column bookkeeping: each (candidate, robot, scenario) equals a direct simulator run."""
    base = vector_from_gains(tiny, paper_gains(2).pbc_lse)
    X = np.stack([base, base * np.array([1.5, 0.8, 1.2, 0.9])])
    ind = problem.simulate(problem.gain_vectors(X))
    sim = Simulator(problem.robot, tiny.law, sim_scenario(tiny))
    for c in range(2):
        gains = problem.gain_vectors(X[c:c + 1])[0]
        for r, robot in enumerate(problem.robots):
            for s, sc in enumerate(tiny.scenarios):
                dist = np.zeros(7)                      # built by hand, not by Scenario.disturbance_input
                dist[6] = 1.0                           # push point (unused: no push in the study)
                if sc.case.value == "disturbance":
                    assert sc.disturbance.value == "joint"
                    dist[sc.disturbance_joint - 1] = sc.disturbance_torque
                    dist[2:4] = (sc.disturbance_start, sc.disturbance_duration)
                m = sim.run(gains, robot, qd=np.array(sc.qd), disturbance=dist,
                            resolution=resolution_vector(robot)).metrics()
                np.testing.assert_allclose(ind["amp"][c, r, s], [j.amp for j in m.joints], rtol=1e-12, atol=1e-15)
                np.testing.assert_allclose(ind["overshoot"][c, r, s], [j.overshoot_pct for j in m.joints],
                                           rtol=1e-12, atol=1e-15)
                assert ind["effort"][c, r, s] == pytest.approx(m.effort, rel=1e-12)
                run = sim.run(gains, robot, qd=np.array(sc.qd), disturbance=dist, resolution=resolution_vector(robot))
                tv = np.abs(np.diff(run.tau[:, :-1], axis=1)).sum(axis=1) / tiny.duration
                np.testing.assert_allclose(ind["chatter"][c, r, s], tv, rtol=1e-12)
    # the disturbance scenario really differs from the nominal one, and the robots from each other
    assert not np.allclose(ind["e_ss"][:, :, 0], ind["e_ss"][:, :, 1])
    assert not np.allclose(ind["amp"][:, 0], ind["amp"][:, 1])


def test_objective_is_deterministic_and_pickles_through_a_process_pool(problem: TuneProblem, tiny: Study) -> None:
    base = vector_from_gains(tiny, paper_gains(2).pbc_lse)
    X = np.stack([base, base * 1.3])
    here = problem(X)
    assert np.all(np.isfinite(here)) and np.all(here > 0) and here[0] != here[1]
    np.testing.assert_array_equal(problem(X), here)
    with ProcessPoolExecutor(2) as ex:
        there = np.concatenate([ex.submit(dataclasses.replace(problem, threads=1), X[i:i + 1]).result()
                                for i in range(2)])
    np.testing.assert_allclose(there, here, rtol=1e-12)


def test_decay_bound_penalises_the_paper_gains(problem: TuneProblem, tiny: Study, robot2: RobotDescription) -> None:
    base = vector_from_gains(tiny, paper_gains(2).pbc_lse)[None]
    G = problem.gain_vectors(base)
    rates = problem.decay_rates(G)
    assert rates.shape == (1, len(problem.robots)) and np.all(rates > 0)
    strict = dataclasses.replace(problem, study=_study(tiny, min_decay_rate=10 * float(rates.max())))
    assert strict.evaluate(base).decay_penalty[0] > 0
    assert problem.evaluate(base).decay_penalty[0] == 0


def test_torque_chatter_is_the_total_variation_per_second() -> None:
    from fjr_symbolic.tune.objective import torque_chatter
    flip = np.tile([0.0, 2.0], 6)[None, :]      # 11 periods + the last sample: 10 flips of 2 Nm
    steady = np.full((1, 12), 4.0)
    ramp = np.linspace(0.0, 11.0, 12)[None, :]
    np.testing.assert_allclose(torque_chatter(np.vstack([flip, steady, ramp]), 2.0), [10.0, 0.0, 5.0], rtol=1e-12)


def test_decay_rate_is_the_slowest_over_the_set_points(problem: TuneProblem, tiny: Study) -> None:
    from fjr_symbolic.tune.space import set_points
    G = problem.gain_vectors(vector_from_gains(tiny, paper_gains(2).pbc_lse)[None])
    one = problem.decay_rates(G)
    far = dataclasses.replace(tiny.scenarios[0], name="far", qd=(1.4, -0.8))
    two = dataclasses.replace(tiny, scenarios=(*tiny.scenarios, far))
    assert set_points(two).shape == (2, 2) and set_points(tiny).shape == (1, 2)
    p2 = dataclasses.replace(problem, study=two)
    rates = p2.decay_rates(G)
    singles = [dataclasses.replace(problem, study=dataclasses.replace(tiny, scenarios=(far,))).decay_rates(G), one]
    np.testing.assert_allclose(rates, np.minimum(*singles), rtol=1e-12)
    assert not np.allclose(singles[0], singles[1])  # the set point matters
