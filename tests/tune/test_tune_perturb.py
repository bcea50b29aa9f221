"""Perturbed robots: seeded, valid (A1 included), in the simulator's parameter layout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from repo_paths import TUNING

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.model import build_model
from fjr_symbolic.model import parameter_vector as param_vector
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.tune.perturb import param_matrix, perturb_robot, robot_sets
from fjr_symbolic.tune.study import Uncertainty
from fjr_symbolic.tune.study_file import load_study


def test_param_vector_matches_symbolic_model_layout(any_robot: RobotDescription) -> None:
    model = build_model(any_robot, symbolic=True)
    np.testing.assert_array_equal(param_vector(any_robot), model.param_values)
    assert len(model.param_names) == param_vector(any_robot).size


def test_param_vector_detects_a_changed_parameter(robot2: RobotDescription) -> None:
    joints = list(robot2.joints)
    joints[1] = dataclasses.replace(joints[1], link_mass=0.5)
    other = dataclasses.replace(robot2, joints=tuple(joints))
    diff = np.flatnonzero(param_vector(other) != build_model(robot2, symbolic=True).param_values)
    assert build_model(robot2, symbolic=True).param_names[int(diff[0])] == "link_mass_2" and diff.size == 1


def test_sets_are_seeded_and_nominal_first(robot2: RobotDescription) -> None:
    study = load_study(TUNING / "paper_2dof.toml")
    a, b = robot_sets(robot2, study), robot_sets(robot2, study)
    assert a.tuning[0] == robot2
    assert len(a.tuning) == study.uncertainty.tuning_robots and len(a.held_out) == study.uncertainty.held_out_robots
    np.testing.assert_array_equal(param_matrix(a.tuning), param_matrix(b.tuning))
    np.testing.assert_array_equal(param_matrix(a.held_out), param_matrix(b.held_out))
    c = robot_sets(robot2, study.with_overrides(seed=study.seed + 1))
    assert not np.array_equal(param_matrix(a.held_out), param_matrix(c.held_out))
    # held-out robots are distinct from each other and from the tuning robots
    rows = np.vstack([param_matrix(a.tuning), param_matrix(a.held_out)])
    assert len(np.unique(rows, axis=0)) == len(rows)


def test_held_out_set_does_not_depend_on_tuning_set_size(robot2: RobotDescription) -> None:
    study = load_study(TUNING / "paper_2dof.toml")
    bigger = dataclasses.replace(study, uncertainty=dataclasses.replace(study.uncertainty, tuning_robots=6))
    np.testing.assert_array_equal(param_matrix(robot_sets(robot2, study).held_out),
                                  param_matrix(robot_sets(robot2, bigger).held_out))


@pytest.mark.parametrize("field", ["link_mass", "link_inertia", "motor_inertia", "stiffness"])
def test_spreads_are_respected(robot2: RobotDescription, field: str) -> None:
    s = 0.2
    unc = Uncertainty(**{field: s})
    rng = np.random.default_rng(0)
    nominal = robot2.vector(field)
    ratios = np.array([perturb_robot(robot2, unc, rng).vector(field) / nominal for _ in range(50)])
    assert np.all(np.abs(ratios - 1) <= s + 1e-12)
    assert np.ptp(ratios) > s  # the spread is used, not ignored
    others = [k for k in ("link_mass", "link_inertia", "motor_inertia", "stiffness", "link_length") if k != field]
    for k in others:  # nothing else moves
        np.testing.assert_array_equal(perturb_robot(robot2, unc, rng).vector(k), robot2.vector(k))


def test_friction_scales_all_four_coefficients_together(robot2: RobotDescription) -> None:
    r = perturb_robot(robot2, Uncertainty(friction=0.3), np.random.default_rng(1))
    ratios = [r.vector(k) / robot2.vector(k) for k in ("motor_viscous", "motor_coulomb", "link_viscous",
                                                      "link_coulomb")]
    np.testing.assert_allclose(ratios[0], ratios[3], rtol=1e-12)
    assert not np.allclose(ratios[0], 1.0)


def test_sensor_resolution_spread(robot2: RobotDescription) -> None:
    r = perturb_robot(robot2, Uncertainty(sensor_resolution=0.3), np.random.default_rng(2))
    counts = np.array(r.sensors.motor_counts_per_rev) / np.array(robot2.sensors.motor_counts_per_rev)
    assert np.all((counts > 1 / 1.31) & (counts < 1 / 0.69)) and not np.allclose(counts, 1)
    assert all(isinstance(c, int) for c in r.sensors.motor_counts_per_rev)


def test_every_perturbed_robot_passes_a1_even_with_wide_spreads(robot2: RobotDescription) -> None:
    unc = Uncertainty(stiffness=0.9, link_mass=0.9)
    rng = np.random.default_rng(3)
    robots = [perturb_robot(robot2, unc, rng) for _ in range(40)]
    assert min(r.a1_margin() for r in robots) > 0
    assert min(r.vector("stiffness").min() for r in robots) < 0.5 * robot2.vector("stiffness").min()


def test_spread_that_breaks_a1_is_refused(robot2: RobotDescription) -> None:
    unc = Uncertainty(stiffness=0.9, link_mass=0.9)
    # find a seed whose first draw breaks A1, then allow only that one draw
    for seed in range(200):
        try:
            perturb_robot(robot2, unc, np.random.default_rng(seed), max_draws=1)
        except FJRInputError as exc:
            assert exc.field == "uncertainty" and "A1" in str(exc)
            return
    pytest.fail("no draw broke A1: the test cannot exercise the refusal")


def test_joint_count_mismatch(robot3: RobotDescription) -> None:
    with pytest.raises(FJRInputError, match="joints"):
        robot_sets(robot3, load_study(TUNING / "tiny_2dof.toml"))


@pytest.mark.parametrize(("kw", "field"), [({"stiffness": -0.1}, "uncertainty.stiffness"),
                                           ({"friction": 1.5}, "uncertainty.friction"),
                                           ({"tuning_robots": 0}, "uncertainty.tuning_robots")])
def test_uncertainty_is_validated_from_the_api(kw: dict, field: str) -> None:
    with pytest.raises(FJRInputError) as info:
        Uncertainty(**kw)
    assert info.value.field == field
