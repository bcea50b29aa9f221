"""Property tests of the TOML readers: robot files (planar and URDF-backed), gains files, study files.

Each starts from a valid shipped file, breaks it once (:mod:`reader_strategies`: a key dropped or
unknown, a value of the wrong type, NaN, inf, a list of the wrong length, bad UTF-8, a truncated
file, ...) and asks the reader: accepted, or refused with the one-line ``FJRInputError`` naming the
file -- never another exception.
"""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st
from reader_strategies import READER_SETTINGS, broken_toml, invalid_document, refused, toml_dumps
from repo_paths import TUNING
from urdf_helpers import write_planar_urdf_robot

from fjr_symbolic.gains import load_gains
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.tune import load_study

ROBOT = tomllib.loads(builtin_robot_path().read_text())
ROBOT3 = tomllib.loads(builtin_robot_path("planar_3dof").read_text())
STRIBECK = {**ROBOT, "friction_model": "stribeck", "breakaway_ratio": 1.5, "stribeck_velocity": 0.05}
GAINS = tomllib.loads(Path(str(builtin_robot_path().parent.parent / "gains" / "paper.toml")).read_text())
STUDY = tomllib.loads((TUNING / "paper_2dof.toml").read_text())
PUSH_STUDY = {**STUDY, "scenario": [STUDY["scenario"][0],
                                    {"name": "push", "kind": "disturbance", "qd": [0.6, 0.5], "force": [5.0, 0.0],
                                     "point": 1.0, "start": 0.3, "length": 0.1}]}


def _read(reader, data: bytes, name: str = "file.toml") -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(data)
        refused(lambda: reader(path), path)


def test_toml_writer_round_trips_the_base_files() -> None:
    for doc in (ROBOT, ROBOT3, STRIBECK, GAINS, STUDY, PUSH_STUDY):
        assert tomllib.loads(toml_dumps(doc)) == doc


@READER_SETTINGS
@given(broken_toml(ROBOT))
def test_planar_robot_file(case: tuple[str, bytes]) -> None:
    _read(load_robot, case[1])


@READER_SETTINGS
@given(broken_toml(STRIBECK))
def test_planar_robot_file_stribeck(case: tuple[str, bytes]) -> None:
    _read(load_robot, case[1])


@READER_SETTINGS
@given(broken_toml(ROBOT3))
def test_planar_robot_file_3dof(case: tuple[str, bytes]) -> None:
    _read(load_robot, case[1])


def _urdf_robot_doc() -> tuple[dict, str]:
    with tempfile.TemporaryDirectory() as folder:
        path = write_planar_urdf_robot(load_robot(None), Path(folder))
        return tomllib.loads(path.read_text()), (Path(folder) / "planar.urdf").read_text()


URDF_ROBOT, PLANAR_URDF = _urdf_robot_doc()


@READER_SETTINGS
@given(broken_toml(URDF_ROBOT))
def test_urdf_robot_file(case: tuple[str, bytes]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "planar.urdf").write_text(PLANAR_URDF)
        path = Path(folder) / "robot.toml"
        path.write_bytes(case[1])
        refused(lambda: load_robot(path), path)


@READER_SETTINGS
@given(broken_toml(GAINS))
def test_gains_file(case: tuple[str, bytes]) -> None:
    _read(load_gains, case[1])


@READER_SETTINGS
@given(broken_toml(STUDY))
def test_study_file(case: tuple[str, bytes]) -> None:
    _read(load_study, case[1])


@READER_SETTINGS
@given(broken_toml(PUSH_STUDY))
def test_study_file_push_scenario(case: tuple[str, bytes]) -> None:
    _read(load_study, case[1])


def _refuses(reader, doc: dict, name: str = "file.toml", folder_files: dict[str, str] | None = None) -> None:
    with tempfile.TemporaryDirectory() as folder:
        for fname, text in (folder_files or {}).items():
            (Path(folder) / fname).write_text(text)
        path = Path(folder) / name
        path.write_text(toml_dumps(doc))
        assert refused(lambda: reader(path), path) is not None, "accepted"


@READER_SETTINGS
@given(st.sampled_from([ROBOT, ROBOT3, STRIBECK]).flatmap(invalid_document))
def test_planar_robot_file_refuses_what_it_must(case: tuple[str, dict]) -> None:
    """An unknown key, or a number turned NaN, text, a boolean or a table, is always refused."""
    _refuses(load_robot, case[1])


@READER_SETTINGS
@given(invalid_document(URDF_ROBOT))
def test_urdf_robot_file_refuses_what_it_must(case: tuple[str, dict]) -> None:
    _refuses(load_robot, case[1], folder_files={"planar.urdf": PLANAR_URDF})


@READER_SETTINGS
@given(invalid_document(GAINS))
def test_gains_file_refuses_what_it_must(case: tuple[str, dict]) -> None:
    _refuses(load_gains, case[1])


@READER_SETTINGS
@given(st.sampled_from([STUDY, PUSH_STUDY]).flatmap(invalid_document))
def test_study_file_refuses_what_it_must(case: tuple[str, dict]) -> None:
    _refuses(load_study, case[1])
