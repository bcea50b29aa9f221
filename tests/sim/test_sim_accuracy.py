"""Integrator error of the fixed-step RK4 between ticks: max |q - q_ref| <= 1e-6 rad over the run.

q_ref: the same closed loop with 64 RK4 substeps per tick (its own error is below 1e-10:
the 16- and 64-substep runs differ by less than that).  Exact state, so that a flipped
encoder count cannot mask or fake an integration error.
"""

from __future__ import annotations

import numpy as np
import pytest

from fjr_symbolic.gains import GainSet, LawName, default_gains
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim.scenario import Case, Scenario
from fjr_symbolic.sim.simulator import Simulator

REFERENCE_SUBSTEPS = 64
TOLERANCE = 1e-6


pytestmark = pytest.mark.usefixtures("fresh_cache")


@pytest.fixture(scope="module")
def reference(robot2: RobotDescription) -> dict[str, Simulator]:
    """64-substep closed loops (interpreted: no 64x unrolled C to compile)."""
    sc = Scenario(qd=(0.6, 0.5), ideal_sensors=True, substeps=REFERENCE_SUBSTEPS)
    return {law.value: Simulator(robot2, law, sc, backend="interpreted") for law in LawName}


@pytest.mark.parametrize("case", [Case.NOMINAL, Case.DISTURBANCE])
@pytest.mark.parametrize("law", [law.value for law in LawName])
def test_default_substeps_meet_the_error_bound(robot2: RobotDescription, reference: dict,
                                               law: str, case: Case) -> None:
    gains2 = default_gains(2)  # the paper's gains; the practitioners' laws' starting gains
    sc = Scenario(qd=(0.6, 0.5), ideal_sensors=True, case=case)
    dist = sc.disturbance_input()
    fast = Simulator(robot2, law, sc).run(gains2)
    ref = reference[law].run(gains2, disturbance=dist)
    err = np.max(np.abs(fast.q - ref.q))
    assert err <= TOLERANCE, f"{law} {case.value}: {sc.substeps_for(law)} substeps give {err:.2e} rad"


def test_one_substep_is_not_enough_for_egc(robot2: RobotDescription, gains2: GainSet, reference: dict) -> None:
    """The bound is a real constraint: one RK4 step per tick misses it."""
    sc = Scenario(qd=(0.6, 0.5), ideal_sensors=True, substeps=1)
    err = np.max(np.abs(Simulator(robot2, "egc", sc).run(gains2).q - reference["egc"].run(gains2).q))
    assert err > TOLERANCE
