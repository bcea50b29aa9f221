"""The failing examples the readers' property tests found, kept as regular regression tests.

Each was a reader bug: a hang, or an exception other than the one-line ``FJRInputError``.
"""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from urdf_helpers import write_planar_urdf_robot

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.robot import load_robot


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
