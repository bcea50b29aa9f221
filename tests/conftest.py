"""Shared fixtures: the built-in robot, a 3-joint robot, their models and the paper's gains."""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.gains import GainSet, paper_gains
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import RobotDescription, builtin_robot_path, load_robot


@pytest.fixture(scope="session")
def robot2() -> RobotDescription:
    """The built-in paper platform (2 joints)."""
    return load_robot(None)


@pytest.fixture(scope="session")
def robot3() -> RobotDescription:
    """The shipped 3-joint example robot."""
    return load_robot(builtin_robot_path("planar_3dof"))


@pytest.fixture(scope="session", params=["robot2", "robot3"])
def any_robot(request: pytest.FixtureRequest) -> RobotDescription:
    """Each shipped robot in turn (2 and 3 joints)."""
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="session")
def model2(robot2: RobotDescription) -> FJRModel:
    """Numeric model of the built-in robot."""
    return build_model(robot2)


@pytest.fixture(scope="session")
def model3(robot3: RobotDescription) -> FJRModel:
    """Numeric model of the 3-joint robot."""
    return build_model(robot3)


@pytest.fixture(scope="session")
def gains2() -> GainSet:
    """The paper's gains."""
    return paper_gains(2)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator (fresh per test)."""
    return np.random.default_rng(20191007)
