"""Property tests of the URDF reader and the CSV readers (experiment logs, excitation references).

URDF: the planar built-in arm written as a URDF (``tests/urdf_helpers.py``), broken once
(:func:`reader_strategies.mutated_urdf`: an element or attribute dropped or set to junk, a joint
type changed, a link reference changed, bad bytes); the reader is ``load_robot`` then
``build_model`` (the dynamics library reads the reduced URDF). CSV: a small valid log and
reference, broken once (:func:`reader_strategies.broken_csv`). Either the file is accepted or
the reader raises the one-line ``FJRInputError`` naming the file, never another exception.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from reader_strategies import READER_SETTINGS, broken_csv, mutated_urdf, refused
from urdf_helpers import write_planar_urdf_robot

from fjr_symbolic.identify import read_log
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot
from fjr_symbolic.sim import read_reference


def _planar_urdf() -> tuple[str, str]:
    with tempfile.TemporaryDirectory() as folder:
        toml = write_planar_urdf_robot(load_robot(None), Path(folder))
        return toml.read_text(), (Path(folder) / "planar.urdf").read_text()


ROBOT_TOML, URDF = _planar_urdf()
LOG_HEADER = ["t", "q_1", "q_2", "theta_1", "theta_2", "tau_1", "tau_2"]
LOG_ROWS = [[k * 0.001, *(round(float(x), 6) for x in np.sin([k / 7, k / 9, k / 7 + 0.01, k / 9 + 0.02, k / 5, k / 6]))]
            for k in range(12)]
REFERENCE_HEADER = ["t", "theta_ref_1", "theta_ref_2"]
REFERENCE_ROWS = [[k * 0.001, float(np.sin(k / 7)), float(np.cos(k / 9))] for k in range(12)]


@READER_SETTINGS
@given(mutated_urdf(URDF))
def test_urdf_file(case: tuple[str, bytes]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.toml"
        path.write_text(ROBOT_TOML)
        (Path(folder) / "planar.urdf").write_bytes(case[1])
        refused(lambda: build_model(load_robot(path)), path)


@READER_SETTINGS
@given(broken_csv(LOG_HEADER, LOG_ROWS))
def test_log_csv(case: tuple[str, bytes]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "log.csv"
        path.write_bytes(case[1])
        refused(lambda: read_log(path, 2), path)


@READER_SETTINGS
@given(broken_csv(REFERENCE_HEADER, REFERENCE_ROWS))
def test_reference_csv(case: tuple[str, bytes]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "ref.csv"
        path.write_bytes(case[1])
        refused(lambda: read_reference(str(path), 2), path)


def test_the_base_files_are_accepted(tmp_path: Path) -> None:
    """The unbroken files the strategies start from are valid (else every example is trivially refused)."""
    for name, header, rows, reader in (("log.csv", LOG_HEADER, LOG_ROWS, lambda p: read_log(p, 2)),
                                       ("ref.csv", REFERENCE_HEADER, REFERENCE_ROWS, lambda p: read_reference(str(p), 2))):
        path = tmp_path / name
        path.write_text(",".join(header) + "\n" + "\n".join(",".join(repr(x) for x in r) for r in rows) + "\n")
        assert refused(lambda p=path, r=reader: r(p), path) is None
    (tmp_path / "planar.urdf").write_text(URDF)
    (tmp_path / "robot.toml").write_text(ROBOT_TOML)
    build_model(load_robot(tmp_path / "robot.toml"))


@READER_SETTINGS
@given(broken_csv(LOG_HEADER, LOG_ROWS, surely=True))
def test_log_csv_refuses_what_it_must(case: tuple[str, bytes]) -> None:
    """A missing, renamed or repeated column, a junk or non-finite cell, a ragged row, time out of order."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "log.csv"
        path.write_bytes(case[1])
        assert refused(lambda: read_log(path, 2), path) is not None, "accepted"


@READER_SETTINGS
@given(broken_csv(REFERENCE_HEADER, REFERENCE_ROWS, surely=True))
def test_reference_csv_refuses_what_it_must(case: tuple[str, bytes]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "ref.csv"
        path.write_bytes(case[1])
        assert refused(lambda: read_reference(str(path), 2), path) is not None, "accepted"
