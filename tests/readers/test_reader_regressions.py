"""The failing examples the readers' property tests found, kept as regular regression tests.

Each was a reader bug: a hang, or an exception other than the one-line ``FJRInputError``.
"""

from __future__ import annotations

import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from reader_strategies import assert_cli_refuses
from repo_paths import TUNING
from urdf_helpers import write_planar_urdf_robot

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.identify import read_log
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import read_reference
from fjr_symbolic.tune import load_study


def _within(seconds: float, call):
    """``call()`` on a daemon thread: its result or exception, or a failure if it has not returned in time."""
    box: dict[str, object] = {}

    def run() -> None:
        try:
            box["value"] = call()
        except BaseException as exc:  # noqa: BLE001 -- handed back to the test
            box["error"] = exc

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    assert not worker.is_alive(), f"did not return within {seconds} s"
    if "error" in box:
        raise box["error"]  # type: ignore[misc]
    return box.get("value")


@pytest.fixture
def planar_urdf(tmp_path: Path) -> tuple[Path, Path]:
    """The built-in arm as a URDF robot file: (robot TOML, URDF)."""
    toml = write_planar_urdf_robot(load_robot(None), tmp_path)
    return toml, tmp_path / "planar.urdf"


def _edit(urdf: Path, old: str, new: str) -> None:
    text = urdf.read_text()
    assert old in text
    urdf.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("old, new", [
    ('<joint name="j1" type="revolute"><parent link="base"/>', '<joint name="j1" type="revolute"><parent link="link2"/>'),
    ('<joint name="j2" type="revolute"><parent link="link1"/>', '<joint name="j2" type="revolute"><parent link="link2"/>'),
])
def test_urdf_with_a_cycle_is_refused_not_a_hang(planar_urdf: tuple[Path, Path], old: str, new: str) -> None:
    """A joint whose parent is below it made the chain walk loop for ever (hypothesis: link -> link2)."""
    toml, urdf = planar_urdf
    _edit(urdf, old, new)
    with pytest.raises(FJRInputError, match="cycle"):
        _within(10.0, lambda: load_robot(toml))


def test_urdf_link_with_two_parent_joints_is_refused(planar_urdf: tuple[Path, Path]) -> None:
    toml, urdf = planar_urdf
    _edit(urdf, '<child link="tip"/>', '<child link="link2"/>')
    with pytest.raises(FJRInputError, match="child of two joints"):
        _within(10.0, lambda: load_robot(toml))


def test_urdf_mass_without_value_is_refused(planar_urdf: tuple[Path, Path]) -> None:
    """``<mass/>`` read as NaN, passed ``mass >= 0`` and made adam raise a TypeError."""
    toml, urdf = planar_urdf
    _edit(urdf, '<mass value="2.4"/>', "<mass/>")
    with pytest.raises(FJRInputError, match=r"link 'link1' inertial mass: needs a value"):
        load_robot(toml)


def _mass_and_gravity(toml: Path) -> np.ndarray:
    """M(q) and g(q) of a robot file at one q, side by side."""
    model = build_model(load_robot(toml))
    f = named_function("Mg", {"q": model.q}, {"Mg": ca.horzcat(model.M, model.g)})
    return np.array(f(np.array([0.3, -0.7])))


@pytest.mark.parametrize("old, new, same_as", [
    # an absent inertia entry is 0 (URDF specification): adam raised AttributeError
    ('ixy="0" ixz="0" iyy="0.03"', 'ixz="0" iyy="0.03"', None),
    # an absent joint origin is the identity: adam raised AttributeError
    ('<origin xyz="0 0 0.0" rpy="0 0 0"/><axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/>', None),
    # an absent axis, or an axis without xyz, is (1, 0, 0): adam raised TypeError / AttributeError
    ('<axis xyz="0 1 0"/><limit effort="100" lower="-3.2" upper="3.2" velocity="10"/></joint>\n<link name="link2">',
     '<axis/><limit effort="100" lower="-3.2" upper="3.2" velocity="10"/></joint>\n<link name="link2">', "1 0 0"),
    ('<axis xyz="0 1 0"/><limit effort="100" lower="-3.2" upper="3.2" velocity="10"/></joint>\n<link name="link2">',
     '<limit effort="100" lower="-3.2" upper="3.2" velocity="10"/></joint>\n<link name="link2">', "1 0 0"),
])
def test_urdf_defaults_reach_the_dynamics_library(planar_urdf: tuple[Path, Path], tmp_path: Path, old: str, new: str,
                                                  same_as: str | None) -> None:
    """A URDF relying on the specification's defaults builds the model the explicit URDF builds."""
    toml, urdf = planar_urdf
    explicit = tmp_path / "explicit"
    explicit.mkdir()
    write_planar_urdf_robot(load_robot(None), explicit)
    if same_as is not None:
        _edit(explicit / "planar.urdf", old, old.replace('xyz="0 1 0"', f'xyz="{same_as}"'))
    _edit(urdf, old, new)
    np.testing.assert_allclose(_mass_and_gravity(toml), _mass_and_gravity(explicit / "planar_urdf.toml"), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("reader, header", [
    (lambda p: read_log(p, 1), "t,q_1,theta_1,tau_1"),
    (lambda p: read_reference(str(p), 1), "t,theta_ref_1"),
])
def test_csv_ragged_row_is_named_not_called_a_non_number(tmp_path: Path, reader, header: str) -> None:
    """A row with a value too few was refused as 'not a number: setting an array element with a sequence...'."""
    width = len(header.split(","))
    rows = [",".join(["0.0"] * width)] * 2 + [",".join(["0.0"] * (width - 1))] + [",".join(["0.0"] * width)]
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(FJRInputError, match=rf"bad\.csv: <data>: data row 3 \(line 4\) has {width - 1} values, "
                                            rf"the header {width} columns$"):
        reader(path)


def test_reference_with_a_repeated_column_is_refused(tmp_path: Path) -> None:
    """``t,theta_ref_1,theta_ref_1,theta_ref_2`` was read, the second theta_ref_1 ignored."""
    path = tmp_path / "ref.csv"
    path.write_text("t,theta_ref_1,theta_ref_1,theta_ref_2\n" + "".join(f"{k * 0.001},1,2,3\n" for k in range(4)))
    with pytest.raises(FJRInputError, match=r"ref\.csv: theta_ref_1: column appears twice"):
        read_reference(str(path), 2)


@pytest.mark.parametrize("times", [(1.0, 1.001, 1.002), (0.0, 0.001, 0.0015), (0.0, 0.002, 0.001)])
def test_reference_time_axis_is_checked_by_the_reader(tmp_path: Path, times: tuple[float, ...]) -> None:
    """The reader's docstring promised the check of the time axis; only the rehearsal made it."""
    path = tmp_path / "ref.csv"
    path.write_text("t,theta_ref_1\n" + "".join(f"{t!r},0.5\n" for t in times))
    with pytest.raises(FJRInputError, match=r"ref\.csv: t: "):
        read_reference(str(path), 1)


@pytest.mark.parametrize("line, field", [("newton_tol = nan", "fixed.newton_tol"),
                                         ("newton_tol = -0.001", "fixed.newton_tol"),
                                         ("newton_max_iter = 0.5", "fixed.newton_max_iter")])
def test_study_fixed_gain_is_checked_by_the_reader(tmp_path: Path, line: str, field: str) -> None:
    """``[fixed] newton_tol = nan`` was accepted; ``fjr tune`` then lost its process pool (BrokenProcessPool)."""
    text = (TUNING / "paper_2dof.toml").read_text()
    key = line.split(" =")[0]
    old = next(x for x in text.splitlines() if x.startswith(key + " ="))
    path = tmp_path / "study.toml"
    path.write_text(text.replace(old, line, 1))
    with pytest.raises(FJRInputError, match=rf"study\.toml: {field}: "):
        load_study(path)
    (tmp_path / "existing.toml").write_text("kept\n")
    assert_cli_refuses(["tune", "--study", str(path), "--out", str(tmp_path / "existing.toml")], tmp_path, path)
