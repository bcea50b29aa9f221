"""Figures the docs pages state that no benchmark measures: read from the page, re-measured here.

Each test reads a figure from its page (:mod:`docs_figures`) and compares it with a fresh
measurement at twice the precision it is printed with, so a page whose figure goes stale
fails; each is cheap (a linearisation, a formula, a constant). The figures of the comparison
page are re-measured from a run of ``fjr compare`` in ``tests/cli/test_compare_ablation.py``
and ``tests/sim/test_disturbance.py``; the benchmarks' figures come from their results files
(``tests/test_docs.py`` checks that no page types one).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from docs_figures import page, printed_tolerance, quoted
from repo_paths import DATA, REPO

from fjr_symbolic.codegen.tolerance import reachable_newton_tol
from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.laws import gain_vector
from fjr_symbolic.linear import continuous_matrix, linearise, robot_loop, spectral_radius
from fjr_symbolic.model import build_model, parameter_vector
from fjr_symbolic.robot import RobotDescription, builtin_robot_path, load_robot
from fjr_symbolic.sim import largest_stable_period, law_modes
from fjr_symbolic.target.measure import CLOCK_HZ, CPI

QD = (0.6, 0.5)
QD4 = (0.6, 0.5, 0.4, 0.3)


def _close(measured: float, printed: str, scale: float = 1.0) -> None:
    """``measured`` (in the page's unit after ``scale``) equals the printed figure to twice its rounding."""
    assert measured * scale == pytest.approx(float(printed), abs=printed_tolerance(printed)), printed


def _continuous_rate(robot: RobotDescription, law: LawName, qd: tuple[float, ...]) -> tuple[float, float]:
    """(slowest decay rate of the continuous-time loop [1/s], spectral radius of the sampled loop at 1 ms)."""
    gains = paper_gains(robot.n).for_law(law)
    lin = linearise(robot_loop(robot, law), np.atleast_2d(qd), gain_vector(law, gains, robot.n)[None],
                    parameter_vector(robot)[None], 1e-3, robot.vector("torque_limit"))
    return float(-np.linalg.eigvals(continuous_matrix(lin)[0]).real.max()), float(spectral_radius(lin.A[0]))


def test_verify_findings_on_the_linear_loop(robot2: RobotDescription) -> None:
    """verify.md's findings: PBC-LSE's and PBC's slowest continuous-time modes, their sampled-data limits,
    and the 4-joint robot's spectral radius at 1 ms and its limit."""
    text = page("guide/verify.md")
    lse, pbc = (_continuous_rate(robot2, law, QD)[0] for law in (LawName.PBC_LSE, LawName.PBC))
    _close(lse, quoted(text, r"of the built-in robot decays at (\d\.\d+) 1/s"))
    _close(pbc, quoted(text, r"\(PBC: (\d\.\d+) 1/s\)"))
    lims = {law: largest_stable_period(robot2, law, paper_gains(2).for_law(law), QD)
            for law in (LawName.PBC_LSE, LawName.PBC)}
    _close(lims[LawName.PBC_LSE], quoted(text, r"largest Schur-stable dt is\s+(\d+\.?\d*) ms"), 1e3)
    _close(lims[LawName.PBC], quoted(text, r"ms \(PBC (\d+\.?\d*) ms\)"), 1e3)
    robot4 = load_robot(DATA / "planar_4dof.toml")
    _, radius = _continuous_rate(robot4, LawName.PBC_LSE, QD4)
    _close(radius, quoted(text, r"spectral radius (1\.\d+) \(largest"))
    assert radius > 1
    lim4 = largest_stable_period(robot4, LawName.PBC_LSE, paper_gains(4).pbc_lse, QD4)
    _close(lim4, quoted(text, r"largest stable dt\s+(\d\.\d+) ms\)"), 1e3)


def test_pbc_modes_with_the_encoders(robot2: RobotDescription) -> None:
    """limitations.md: PBC's slowest mode with ideal sensors and with the firmware's differences and filter."""
    ideal, real = re.search(r"moves from (\d\.\d+) to (\d\.\d+) 1/s", page("limitations.md")).groups()
    gains = paper_gains(2).pbc
    _close(law_modes(robot2, LawName.PBC, gains, QD)[0].decay_rate, ideal)
    _close(law_modes(robot2, LawName.PBC, gains, QD, sensors=True)[0].decay_rate, real)


def test_target_constants_on_the_firmware_page() -> None:
    """firmware.md's CPI ranges and clocks are the ones ``fjr_symbolic.target.measure`` computes with."""
    text = page("guide/firmware.md")
    m4_lo, m4_hi, m3_lo, m3_hi = re.search(r"CPI range \((\d\.\d)-(\d\.\d) on\s+the M4F, (\d\.\d)-(\d\.\d) on the M3",
                                           text).groups()
    boards = {b.value: b for b in CPI}
    assert (float(m4_lo), float(m4_hi)) == CPI[boards["cortex-m4"]]
    assert (float(m3_lo), float(m3_hi)) == CPI[boards["cortex-m3"]]
    m4_mhz, m3_mhz = re.search(r"share of a 1 kHz tick \((\d+) MHz M4F,\s+(\d+) MHz M3\)", text).groups()
    assert float(m4_mhz) * 1e6 == CLOCK_HZ[boards["cortex-m4"]]
    assert float(m3_mhz) * 1e6 == CLOCK_HZ[boards["cortex-m3"]]


@pytest.mark.parametrize("name, n", [("nankai_2dof", 2), ("planar_3dof", 3)])
def test_reachable_newton_tolerances_on_the_firmware_page(name: str, n: int) -> None:
    text = page("guide/firmware.md")
    single = re.search(r"(\d\.\d)e-6 rad for the built-in robot, (\d\.\d)e-6 for\s+3 joints in float; "
                       r"(\d\.\d)e-15 and (\d\.\d)e-14 in double", text).groups()
    robot = load_robot(builtin_robot_path(name))
    s, d = (single[0], single[2]) if n == 2 else (single[1], single[3])
    assert reachable_newton_tol(robot, "single") == pytest.approx(float(s) * 1e-6, abs=1e-7)
    assert reachable_newton_tol(robot, "double") == pytest.approx(float(d) * (1e-15 if n == 2 else 1e-14),
                                                                  abs=1e-16 if n == 2 else 1e-15)


def test_a1_margin_of_the_builtin_robot(robot2: RobotDescription) -> None:
    """robot-file.md: A1 holds with margin min K - zeta_2 (the exact vertex certificate)."""
    text = page("guide/robot-file.md")
    k, zeta, margin = re.search(r"min K - zeta_2 = (\d+\.\d+) - (\d\.\d+) = (\d+\.\d+)` Nm/rad", text).groups()
    bound = robot2.gravity_hessian_bound()
    _close(min(robot2.vector("stiffness")), k)
    _close(bound, zeta)
    _close(min(robot2.vector("stiffness")) - bound, margin)
    assert build_model(robot2).jg_bound == pytest.approx(bound, rel=1e-12)


def test_interpreter_claim_against_the_committed_benchmark() -> None:
    """The simulator says the interpreted backend is 'about Nx slower'; the committed bench_sim run measured
    the compiled and the interpreted run side by side: the claim is within a factor of 2 of their ratio."""
    source = (REPO / "fjr_symbolic" / "sim" / "compiled.py").read_text()
    claimed = float(re.search(r"INTERPRETED, about (\d+)x slower", source).group(1))
    run = json.loads((REPO / "benchmarks" / "results" / "sim.json").read_text())["results"]["single_run"]
    ratio = run["interpreted_encoders_s"] / run["compiled_encoders_s"]
    assert claimed / 2 <= ratio <= 2 * claimed, f"claimed {claimed}x, measured {ratio:.1f}x"
