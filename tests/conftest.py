"""Shared test plumbing: the robots, models and gains, a fresh compile cache per module, and
skips by marker (a test marked ``needs_cc``, ``needs_clang``, ``needs_arm``, ``needs_chromium``,
``needs_qemu`` or ``needs_cmake`` is skipped, with the reason, where that tool is absent; ``.ci/run`` installs them all)."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from fjr_symbolic.gains import GainSet, paper_gains
from fjr_symbolic.model import FJRModel, build_model
from fjr_symbolic.robot import RobotDescription, builtin_robot_path, load_robot

TOOLS: dict[str, tuple[tuple[str, ...], str]] = {
    "needs_cc": (("gcc",), "gcc is not installed"),
    "needs_clang": (("clang",), "clang is not installed (apt-get install clang)"),
    "needs_arm": (("arm-none-eabi-gcc", "arm-none-eabi-nm"),
                  "arm-none-eabi-gcc is not installed (gcc-arm-none-eabi, libnewlib-arm-none-eabi)"),
    "needs_chromium": (("chromium",), "needs Debian's chromium (.ci/run installs it)"),
    "needs_qemu": (("qemu-system-arm", "arm-none-eabi-gcc", "arm-none-eabi-objdump"),
                   "needs qemu-system-arm and the arm-none-eabi toolchain (apt-get install qemu-system-arm "
                   "gcc-arm-none-eabi libnewlib-arm-none-eabi)"),
    "needs_cmake": (("cmake",), "cmake is not installed (apt-get install cmake)"),
}
"""Marker -> (executables it needs on the PATH, skip reason)."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Skip the tests whose ``needs_*`` marker names a tool this machine lacks."""
    missing = {m: reason for m, (tools, reason) in TOOLS.items() if any(shutil.which(t) is None for t in tools)}
    for item in items:
        for marker, reason in missing.items():
            if item.get_closest_marker(marker) is not None:
                item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture(scope="module")
def fresh_cache(tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest) -> Iterator[Path]:
    """A fresh disk cache of compiled simulators (``$FJR_CACHE_DIR``) for one test module."""
    path = tmp_path_factory.mktemp(f"fjr_cache_{request.module.__name__.rsplit('.', 1)[-1]}")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FJR_CACHE_DIR", str(path))
        yield path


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


SIMULATOR_SOURCES = ("fjr_symbolic.sim.", "fjr_symbolic.laws.", "fjr_symbolic.model.", "fjr_symbolic.robot.",
                     "fjr_symbolic.energy.", "fjr_symbolic.functions.", "fjr_symbolic.gains.")
"""Modules whose text is in :func:`fjr_symbolic.sim.compiled.source_fingerprint` (the compiled simulator's key)."""


@pytest.fixture(scope="session", autouse=True)
def _mutant_compile_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Under ``make mutate``, a fresh simulator cache for a mutant in a module the compiled simulator is built from.

    mutmut plants all mutants of a file in one text (a trampoline picks the one named by
    ``$MUTANT_UNDER_TEST``), so the cache key, a hash of the source text, is the same for every
    mutant of the file: a shared cache would hand one mutant the simulator another built.
    Outside mutmut, and for mutants elsewhere, nothing changes.
    """
    mutant = os.environ.get("MUTANT_UNDER_TEST", "")
    if "__mutmut_" not in mutant or not mutant.startswith(SIMULATOR_SOURCES):
        yield
        return
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FJR_CACHE_DIR", str(tmp_path_factory.mktemp("fjr_cache_mutant")))
        yield
