"""Linear analysis of each law (shown by `fjr compare`): the finding that the link mode of
PBC-LSE is damped by link friction alone near the equilibrium."""

from __future__ import annotations

import dataclasses

import pytest

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim.modes import law_modes

QD = (0.6, 0.5)


def _link_mode(modes):
    return max(modes, key=lambda m: dict(m.participation).get("link", 0.0))


def _frictionless_links(robot: RobotDescription) -> RobotDescription:
    joints = tuple(dataclasses.replace(j, drive=dataclasses.replace(j.drive, link_viscous=0.0, link_coulomb=0.0))
                   for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def test_all_modes_decay_with_the_paper_gains(robot2, gains2):
    for law in ("pbc_lse", "pbc", "egc", "pid"):
        modes = law_modes(robot2, law, gains2.for_law(law), QD)
        assert all(m.decay_rate > 0 for m in modes), law


def test_pbc_lse_link_mode_ignores_KH_and_rho_and_needs_link_friction(robot2, gains2):
    g = gains2.pbc_lse
    base = _link_mode(law_modes(robot2, "pbc_lse", g, QD))
    assert dict(base.participation)["link"] > 0.9 and base.frequency > 1.0
    other = _link_mode(law_modes(robot2, "pbc_lse", dataclasses.replace(g, KH=10 * g.KH, rho=(5.0, 5.0)), QD))
    assert other.decay_rate == pytest.approx(base.decay_rate, rel=1e-9)
    bare = _link_mode(law_modes(_frictionless_links(robot2), "pbc_lse", g, QD))
    # without link friction the sampled loop leaves it undamped (here marginally growing, -0.0025 1/s)
    assert abs(bare.decay_rate) < 0.15 * base.decay_rate


def test_modes_with_the_encoders(robot2, gains2):
    """sensors=True reads the velocities the firmware differences and filters: PBC's slowest mode moves and
    sensor states appear; EGC reads the exact state in the simulator and stays as it is."""
    ideal, enc = (law_modes(robot2, "pbc", gains2.pbc, QD, sensors=s) for s in (False, True))
    assert len(enc) > len(ideal) and any(dict(m.participation).get("sensor", 0) > 0.5 for m in enc)
    assert enc[0].decay_rate < ideal[0].decay_rate - 0.02
    e0, e1 = (law_modes(robot2, "egc", gains2.egc, QD, sensors=s) for s in (False, True))
    assert [m.decay_rate for m in e0] == [m.decay_rate for m in e1]


def test_no_unsaturated_equilibrium_is_refused(robot2, gains2):
    weak = dataclasses.replace(robot2, joints=tuple(
        dataclasses.replace(j, drive=dataclasses.replace(j.drive, torque_limit=0.5)) for j in robot2.joints))
    with pytest.raises(FJRInputError, match="unsaturated equilibrium"):
        law_modes(weak, "pbc", gains2.pbc, QD)


def test_compare_prints_the_modes(capsys):
    assert main(["compare", "--case", "nominal", "--duration", "1"]) == 0
    out = capsys.readouterr().out
    assert "Slowest modes" in out and "| pbc_lse | 1 |" in out
