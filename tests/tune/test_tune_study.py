"""The study file: shipped studies load, every bad input is refused naming its field."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest
from repo_paths import TUNING

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.sim import Case, Scenario
from fjr_symbolic.tune import (
    gains_from_vector,
    load_study,
    parse_study,
    search_bounds,
    study_for_law,
    vector_from_gains,
)


@pytest.fixture(scope="module")
def tiny_data() -> dict:
    return tomllib.loads((TUNING / "tiny_2dof.toml").read_text())


@pytest.mark.parametrize("name", ["paper_2dof.toml", "tiny_2dof.toml", "all_laws_2dof.toml"])
def test_shipped_studies_load(name: str) -> None:
    study = load_study(TUNING / name)
    assert study.law.name == LawName.PBC_LSE.value
    study = study_for_law(study, study.law)      # a multi-law study's own study of its first law
    assert study.n == 2
    lo, hi, log = search_bounds(study)
    assert lo.shape == hi.shape == log.shape == (study.dimension,)
    assert np.all(lo < hi)
    assert isinstance(study.scenarios[0], Scenario) and study.scenarios[0].case is Case.NOMINAL


def test_paper_study_tunes_all_13_gains_and_contains_the_paper_gains() -> None:
    study = load_study(None)
    assert study.dimension == 13
    x = vector_from_gains(study, paper_gains(2).pbc_lse)
    lo, hi, _ = search_bounds(study)
    assert np.all((lo <= x) & (x <= hi))


def test_gains_round_trip(tiny_data: dict) -> None:
    study = parse_study(tiny_data)
    base = paper_gains(2).pbc_lse
    x = np.array([100.0, 30.0, 2.0, 1.0])
    g = gains_from_vector(study, base, x)
    assert g.Kp == (100.0, 30.0) and g.Km == (2.0, 1.0)
    assert g.Kd == base.Kd and g.KH == base.KH  # untuned, unfixed: from the base gains
    np.testing.assert_allclose(vector_from_gains(study, g), x, rtol=0, atol=0)
    with pytest.raises(FJRInputError, match="x"):
        gains_from_vector(study, base, x[:3])


def test_fixed_gains_override_base(tiny_data: dict) -> None:
    data = {**tiny_data, "fixed": {"KH": 7.0, "Kd": [1.0, 2.0]}}
    g = gains_from_vector(parse_study(data), paper_gains(2).pbc_lse, np.array([100.0, 30.0, 2.0, 1.0]))
    assert g.KH == 7.0 and g.Kd == (1.0, 2.0)


def test_overrides_and_fingerprint(tiny_data: dict) -> None:
    study = parse_study(tiny_data)
    other = study.with_overrides(budget=64, seed=3)
    assert (other.budget, other.seed) == (64, 3)
    assert other.fingerprint() != study.fingerprint()
    assert parse_study(tiny_data).fingerprint() == study.fingerprint()
    with pytest.raises(FJRInputError, match="budget"):
        study.with_overrides(budget=0)


def _set(data: dict, path: str, value: object) -> dict:
    """A deep copy of ``data`` with ``path`` (dots; ``scenario[1]`` for the second) set or deleted."""
    import copy
    out = copy.deepcopy(data)
    node = out
    keys = path.split(".")
    for k in keys[:-1]:
        if "[" in k:
            name, idx = k[:-1].split("[")
            node = node[name][int(idx)]
        else:
            node = node.setdefault(k, {})
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return out


_DELETE = object()


@pytest.mark.parametrize(("path", "value", "field"), [
    ("colour", "red", "colour"),                                   # unknown top-level key
    ("budget", 0, "budget"),                                       # budget 0
    ("budget", 5, "budget"),                                       # less than two generations
    ("budget", 2.5, "budget"),
    ("seed", -1, "seed"),
    ("law", "lqrr", "law"),
    ("tune.Kp.lower", [300.0, 5.0], "tune.Kp"),                    # inverted bounds
    ("tune.Kp.lower", [20.0], "tune.Kp.lower"),                    # wrong length
    ("tune.Kp.lower", [0.0, 5.0], "tune.Kp.lower"),                # non-positive
    ("tune.Kp.step", 1.0, "tune.Kp.step"),                         # unknown key in a gain table
    ("tune.Kp.log", "yes", "tune.Kp.log"),
    ("tune.Ki", {"lower": [1.0, 1.0], "upper": [2.0, 2.0]}, "tune.Ki"),  # not a gain of the law
    ("fixed.Kp", [1.0, 1.0], "fixed.Kp"),                          # tuned and fixed
    ("fixed.Foo", 1.0, "fixed.Foo"),
    ("scenario", [], "scenario"),
    ("scenario[0].qd", [0.6], "scenario[1].qd"),
    ("scenario[0].kind", "storm", "scenario[1].kind"),
    ("scenario[0].torque", 1.0, "scenario[1].torque"),             # nominal takes no disturbance
    ("scenario[1].joint", 3, "scenario[2].joint"),
    ("scenario[1].length", 5.0, "scenario[2].length"),             # pulse beyond the run
    ("scenario[1].torque", 0.0, "scenario[2].torque"),
    ("scenario[1].name", "nominal", "scenario[2].name"),           # duplicate name
    ("uncertainty.stiffness", -0.1, "uncertainty.stiffness"),
    ("uncertainty.stiffness", 0.95, "uncertainty.stiffness"),
    ("uncertainty.tuning_robots", 0, "uncertainty.tuning_robots"),
    ("uncertainty.colour", 0.1, "uncertainty.colour"),
    ("objective.aggregate", "median", "objective.aggregate"),
    ("objective.weights.speed", 1.0, "objective.weights.speed"),
    ("objective.weights", {"amp": 0.0}, "objective.weights"),
    ("objective.scales.amp", 0.0, "objective.scales.amp"),
    ("objective.saturation_fraction", 1.5, "objective.saturation_fraction"),
    ("objective.min_decay_rate", -1.0, "objective.min_decay_rate"),
    ("optimiser.popsize", 1, "optimiser.popsize"),
    ("optimiser.strategy", "best3bin", "optimiser.strategy"),
    ("optimiser.mutation", [1.0, 0.5], "optimiser.mutation"),
    ("optimiser.polish", "bfgs", "optimiser.polish"),
    ("optimiser.speed", 1, "optimiser.speed"),
    ("simulation.dt", 0.0, "simulation.dt"),
    ("simulation.duration", 0.005, "simulation.duration"),
    ("simulation.steps", 3, "simulation.steps"),
])
def test_bad_study_is_refused_naming_the_field(tiny_data: dict, path: str, value: object, field: str) -> None:
    with pytest.raises(FJRInputError) as info:
        parse_study(_set(tiny_data, path, value), "study.toml")
    assert info.value.field == field, str(info.value)
    assert str(info.value).startswith("study.toml: ")


@pytest.mark.parametrize("key", ["name", "law", "budget", "seed", "tune", "scenario"])
def test_missing_required_key(tiny_data: dict, key: str) -> None:
    with pytest.raises(FJRInputError) as info:
        parse_study(_set(tiny_data, key, _DELETE))
    assert info.value.field == key


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(FJRInputError, match="cannot be read"):
        load_study(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(FJRInputError, match="not valid TOML"):
        load_study(bad)


def test_study_for_another_law_keeps_the_shared_bounds() -> None:
    from fjr_symbolic.tune.run import study_for_law
    paper = load_study(TUNING / "paper_2dof.toml")
    pbc = study_for_law(paper, "pbc")
    assert pbc.law.name == LawName.PBC.value and {b.name for b in pbc.tune} == {"Kp", "Kd", "S", "Gamma", "Km"}
    assert {b.name: b for b in pbc.tune} == {b.name: b for b in paper.tune if b.name not in ("rho", "KH")}
    assert (pbc.scenarios, pbc.uncertainty, pbc.budget, pbc.seed) == (paper.scenarios, paper.uncertainty,
                                                                        paper.budget, paper.seed)
    assert study_for_law(paper, "pbc_lse") is paper
    only_rho = parse_study({**tomllib.loads((TUNING / "tiny_2dof.toml").read_text()),
                            "tune": {"rho": {"lower": [0.1, 0.1], "upper": [1.0, 1.0]}}})
    with pytest.raises(FJRInputError, match="none of the tuned gains"):
        study_for_law(only_rho, "pbc")


def test_shipped_tuned_gains_load_and_lie_in_the_study_box() -> None:
    from fjr_symbolic.gains import load_gains
    from fjr_symbolic.tune.run import study_for_law
    gains = load_gains(TUNING / "paper_2dof_tuned_gains.toml")
    study = load_study(TUNING / "paper_2dof.toml")
    for law in (LawName.PBC_LSE, LawName.PBC):
        st = study_for_law(study, law)
        lo, hi, _ = search_bounds(st)
        x = vector_from_gains(st, gains.for_law(law, 2))
        assert np.all((lo <= x) & (x <= hi)) and not np.allclose(x, vector_from_gains(st, paper_gains(2).for_law(law)))
    assert gains.egc == paper_gains(2).egc and gains.pid == paper_gains(2).pid


def test_push_disturbance_scenario(tiny_data: dict) -> None:
    """A disturbance scenario with ``force = [Fx, Fy]`` (and ``point``) is a push on the last link."""
    data = copy.deepcopy(tiny_data)
    dist = next(sc for sc in data["scenario"] if sc["kind"] == "disturbance")
    for key in ("joint", "torque"):
        dist.pop(key)
    dist.update(force=[3.0, -1.0], point=0.5)
    study = parse_study(data)
    sc = next(s for s in study.scenarios if s.case is Case.DISTURBANCE)
    assert sc.disturbance.value == "force" and sc.disturbance_force == (3.0, -1.0) and sc.disturbance_point == 0.5
    assert sc.disturbance_input()[:2].tolist() == [0.0, 0.0]
    assert study.fingerprint() != parse_study(tiny_data).fingerprint()
    dist["torque"] = 1.0
    with pytest.raises(FJRInputError) as info:
        parse_study(data)
    assert info.value.field.endswith(".torque")
    dist.pop("torque")
    dist["force"] = [0.0, 0.0]
    with pytest.raises(FJRInputError, match="non-zero"):
        parse_study(data)
