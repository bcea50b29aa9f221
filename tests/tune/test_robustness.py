"""``fjr robustness``: the Monte-Carlo against a plain sequential loop, its limits, its population and its CLI."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from repo_paths import TUNING

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawGains, paper_gains, save_gains
from fjr_symbolic.model import PLANAR_PARAM_FIELDS as PARAM_FIELDS
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim import Simulator
from fjr_symbolic.tune import (
    Limits,
    Study,
    draw_population,
    evaluate_robustness,
    load_study,
    open_engine,
    parse_limit,
    robot_sets,
)
from fjr_symbolic.tune.objective import PER_JOINT, Evaluation
from fjr_symbolic.tune.robustness import QUANTILES, failures
from fjr_symbolic.tune.run import HELD_OUT_CERTIFIED, outcome_summary, tune

TINY = TUNING / "tiny_2dof.toml"


@pytest.fixture(scope="module")
def tiny() -> Study:
    return load_study(TINY)


@pytest.fixture(scope="module")
def robots(robot2: RobotDescription, tiny: Study) -> tuple[RobotDescription, ...]:
    return draw_population(robot2, tiny, 7)


@pytest.fixture(scope="module")
def start(tiny: Study) -> LawGains:
    return paper_gains(2).for_law(tiny.law)


def sequential(robot: RobotDescription, study: Study, gains: LawGains,
               robots: tuple[RobotDescription, ...]) -> dict[str, np.ndarray]:
    """The indexes by a plain loop: one Simulator per scenario (its own structure), one run per robot."""
    out: dict[str, list] = {k: [] for k in ("amp", "e_ss", "t_s", "overshoot", "chatter", "sat")}
    for r in robots:
        rows: dict[str, list] = {k: [] for k in out}
        for sc in study.scenarios:
            res = Simulator(robot, study.law, sc).run(gains, plant=r)
            m = res.metrics()
            rows["amp"].append([j.amp for j in m.joints])
            rows["e_ss"].append([j.e_ss for j in m.joints])
            rows["t_s"].append([j.t_s for j in m.joints])
            rows["overshoot"].append([j.overshoot_pct for j in m.joints])
            rows["chatter"].append(np.abs(np.diff(res.tau[:, :-1], axis=1)).sum(axis=1) / study.duration)
            rows["sat"].append(m.saturated_fraction)
        for k in out:
            out[k].append(rows[k])
    return {k: np.array(v, dtype=float) for k, v in out.items()}


@pytest.mark.needs_cc
def test_quantiles_agree_with_a_sequential_loop(robot2: RobotDescription, tiny: Study, start: LawGains,
                                                robots: tuple[RobotDescription, ...]) -> None:
    res = evaluate_robustness(robot2, tiny, start, robots, chunks=3)
    loop = sequential(robot2, tiny, start, robots)
    for row in res.stats():
        col = loop[row["index"]][:, [sc.name for sc in tiny.scenarios].index(row["scenario"]), row["joint"] - 1]
        want = [float(np.quantile(col, q, method="inverted_cdf")) for q in QUANTILES]
        np.testing.assert_allclose(list(row["quantiles"].values()), want, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(row["worst"], col.max(), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.values("saturated_fraction"), loop["sat"], rtol=0, atol=1e-12)


@pytest.mark.needs_cc
def test_other_gains_break_the_agreement(robot2: RobotDescription, tiny: Study, start: LawGains,
                                         robots: tuple[RobotDescription, ...]) -> None:
    """Negative: the loop with Kp 30 % larger gives other quantiles (the comparison can fail)."""
    res = evaluate_robustness(robot2, tiny, start, robots[:3])
    other = dataclasses.replace(start, Kp=tuple(1.3 * k for k in start.Kp))
    loop = sequential(robot2, tiny, other, robots[:3])
    med = [r["quantiles"]["50"] for r in res.stats() if r["index"] == "e_ss"]
    want = [float(np.quantile(loop["e_ss"][:, s, j], 0.5, method="inverted_cdf")) for s in range(2) for j in range(2)]
    assert not np.allclose(med, want, rtol=1e-6)


@pytest.mark.needs_cc
def test_thresholds_fail_exactly_the_robots_above_them(robot2: RobotDescription, tiny: Study, start: LawGains,
                                                       robots: tuple[RobotDescription, ...]) -> None:
    loop = sequential(robot2, tiny, start, robots)
    worst_amp1 = loop["amp"][:, :, 0].max(axis=1)          # per robot, over scenarios
    bound = float(np.median(worst_amp1))
    limits = Limits.from_study(tiny, [("amp", (bound, 1.0))])
    res = evaluate_robustness(robot2, tiny, start, robots, limits=limits)
    want = np.flatnonzero(worst_amp1 > bound)
    assert 0 < want.size < len(robots)
    assert [i for i, _ in res.failures] == want.tolist()
    assert all("amp joint 1" in why for _, why in res.failures)
    assert res.pass_fraction == pytest.approx(1 - want.size / len(robots), abs=1e-12)
    frac = [r["fraction_meeting"] for r in res.stats() if r["index"] == "amp" and r["joint"] == 1]
    np.testing.assert_allclose(frac, np.mean(loop["amp"][:, :, 0] <= bound, axis=0), atol=1e-12)


@pytest.mark.needs_cc
def test_the_study_saturation_limit_is_applied(robot2: RobotDescription, tiny: Study, start: LawGains,
                                               robots: tuple[RobotDescription, ...]) -> None:
    """Negative of the limits: the same runs against a saturation limit of 0 fail every robot that ever saturates."""
    res = evaluate_robustness(robot2, tiny, start, robots)
    sat = res.values("saturated_fraction").max(axis=1)
    strict = evaluate_robustness(robot2, tiny, start, robots, limits=Limits(0.0, tiny.objective.min_decay_rate))
    assert [i for i, _ in strict.failures] == np.flatnonzero(sat > 0).tolist()
    assert np.all(sat <= tiny.objective.saturation_fraction) == (res.limit_fractions()["saturation"] == 1.0)


@pytest.mark.needs_cc
def test_the_decay_rate_limit_is_applied(robot2: RobotDescription, tiny: Study, start: LawGains,
                                         robots: tuple[RobotDescription, ...]) -> None:
    """A decay-rate limit between the robots' slowest and fastest rates fails exactly the slower robots.

    The tiny study's bound is 0 (stable is enough), where a verdict that ignored the bound
    would still pass; a bound at the median rate tells the two apart.
    """
    rates = evaluate_robustness(robot2, tiny, start, robots).evaluation.decay_rate[0]
    assert np.all(rates > 0)
    bound = float(np.median(rates))
    res = evaluate_robustness(robot2, tiny, start, robots, limits=Limits(1.0, bound))
    slow = np.flatnonzero(rates < bound)
    assert 0 < slow.size < len(robots)
    assert [i for i, _ in res.failures] == slow.tolist()
    assert all(f"< {bound:g} 1/s" in why for _, why in res.failures)
    assert res.limit_fractions()["decay"] == pytest.approx(1 - slow.size / len(robots), abs=1e-12)
    assert res.to_json()["fraction_meeting"]["all"] == pytest.approx(1 - slow.size / len(robots), abs=1e-12)


def _evaluation(rates: list[float], sat: list[float]) -> Evaluation:
    """An Evaluation of one candidate on len(rates) robots x 2 scenarios, 2 joints, made up (no simulation)."""
    R = len(rates)
    ind = {k: np.zeros((1, R, 2, 2)) for k in PER_JOINT}
    ind["saturated_fraction"] = np.repeat(np.array(sat, dtype=float)[None, :, None], 2, axis=2)
    z = np.zeros(1)
    return Evaluation(ind, np.array([rates], dtype=float), np.zeros((1, R, 2)), z, z, z)


@pytest.mark.parametrize(("bound", "failing"), [(0.0, [0, 1]), (0.5, [0, 1, 2]), (2.0, [0, 1, 2, 3])])
def test_failures_apply_the_decay_bound_as_written(tiny: Study, bound: float, failing: list[int]) -> None:
    """The verdict on made-up decay rates: bound 0 means rate > 0; a bound > 0 means rate >= bound."""
    ev = _evaluation([-0.1, 0.0, 0.4, 1.0, 2.0], [0.0] * 5)
    out = failures(tiny, ev, Limits(0.2, bound))
    assert [i for i, _ in out] == failing
    word = "not stable" if bound == 0 else f"< {bound:g} 1/s"
    assert all(word in why for _, why in out)


def test_failures_apply_the_saturation_bound_as_written(tiny: Study) -> None:
    """Saturated fraction above the bound fails (in each scenario it happens), at the bound passes."""
    ev = _evaluation([1.0] * 3, [0.1, 0.2, 0.3])
    out = failures(tiny, ev, Limits(0.2, 0.0))
    assert out == ((2, "saturated 30 % of 'nominal' > 20 %; saturated 30 % of 'disturbance' > 20 %"),)


@pytest.mark.needs_cc
def test_chunks_and_a_process_pool_give_the_same_bits(robot2: RobotDescription, tiny: Study, start: LawGains,
                                                      robots: tuple[RobotDescription, ...]) -> None:
    one = evaluate_robustness(robot2, tiny, start, robots, chunks=1)
    with open_engine(workers=2) as engine:
        pooled = evaluate_robustness(robot2, tiny, start, robots, engine, chunks=4)
    for k, v in one.evaluation.indexes.items():
        assert np.array_equal(v, pooled.evaluation.indexes[k]), k
    assert np.array_equal(one.evaluation.decay_rate, pooled.evaluation.decay_rate)


def test_population_is_the_held_out_stream(robot2: RobotDescription, tiny: Study) -> None:
    held = robot_sets(robot2, tiny).held_out
    pop = draw_population(robot2, tiny, 5)
    assert pop[:len(held)] == held and len(pop) == 5 and len(set(pop)) == 5
    with pytest.raises(FJRInputError, match="--count"):
        draw_population(robot2, tiny, 0)


@pytest.mark.parametrize(("text", "message"), [("amp", "INDEX=VALUE"), ("speed=1", "INDEX=VALUE"),
                                               ("amp=x", "INDEX=VALUE"), ("amp=1,2,3", "2 bounds")])
def test_bad_limits_are_refused(tiny: Study, text: str, message: str) -> None:
    with pytest.raises(FJRInputError, match=message):
        Limits.from_study(tiny, [parse_limit(text, 2)])


@pytest.mark.needs_cc
def test_cli_json_plot_compare_and_robot_files(tmp_path: Path, robot2: RobotDescription,
                                               robots: tuple[RobotDescription, ...],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    g2 = tmp_path / "g2.toml"
    gs = paper_gains(2)
    save_gains(dataclasses.replace(gs, pbc_lse=dataclasses.replace(gs.pbc_lse, Kp=(60.0, 20.0))), g2)
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    assert main(["robustness", "--study", str(TINY), "--count", "6", "--compare", str(g2), "--limit", "amp=1e-3",
                 "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "6 robots drawn" in text and "meet every limit" in text and "| amp [rad] | nominal | 1 |" in text
    data = json.loads(out.read_text())
    assert [r["gains"] for r in data["results"]] == ["paper gains", "g2.toml"]
    assert data["results"][0]["robots"] == 6 and png.stat().st_size > 10_000
    files = []
    for i, r in enumerate(robots[:2]):
        p = tmp_path / f"r{i}.toml"
        p.write_text(_robot_toml(r))
        files.append(str(p))
    assert main(["robustness", "--study", str(TINY), "--robots", *files]) == 0
    assert "2 robot files" in capsys.readouterr().out


@pytest.mark.parametrize(("args", "message"), [(["--limit", "amp"], "--limit"), (["--count", "0"], "--count"),
                                               (["--workers", "0"], "--workers"), (["--scheduler", "udp://x"],
                                                                                   "--scheduler"),
                                               (["--json", "/nonexistent/x.json"], "--json")])
def test_cli_bad_arguments_exit_2(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robustness", "--study", str(TINY), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def _robot_toml(r: RobotDescription) -> str:
    """A robot file for a perturbed robot (the schema of the README)."""
    lines = [f'name = "{r.name}"', f"gravity = {r.gravity!r}"]
    for j in range(r.n):
        lines.append("[[joint]]")
        lines += [f"{k} = {float(r.vector(k)[j])!r}" for k in (*PARAM_FIELDS, "torque_limit")]
    if r.sensors is not None:
        lines += ["[sensors]", f"motor_counts_per_rev = {list(r.sensors.motor_counts_per_rev)}",
                  f"link_counts_per_rev = {list(r.sensors.link_counts_per_rev)}"]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
@pytest.mark.needs_cc
def test_tune_held_out_is_the_monte_carlo(robot2: RobotDescription, tiny: Study, start: LawGains) -> None:
    """40 held-out robots: the held-out evaluation of tune() is evaluate_robustness on them (same bits),
    its summary gives the fraction meeting the limits, and the LMI is over the first 16 only."""
    study = dataclasses.replace(tiny, uncertainty=dataclasses.replace(tiny.uncertainty, held_out_robots=40))
    out = tune(robot2, study, start, progress=False)
    rob = out.robustness["tuned"]
    assert len(rob.robots) == 40 and rob.robots == tuple(r.name for r in out.sets.held_out)
    direct = evaluate_robustness(robot2, study, out.tuned, out.sets.held_out, chunks=5)
    assert np.array_equal(direct.evaluation.objective, out.evaluations["tuned/held-out"].objective)
    assert out.linear["tuned/held-out"].spectral_rates.shape == (HELD_OUT_CERTIFIED,)
    text = "\n".join(outcome_summary(out))
    assert "held-out tuned: " in text and "of 40 robots meet every limit" in text and "first 16 of the 40" in text
