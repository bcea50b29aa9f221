"""The readers through the ``fjr`` command: a refused file is exit status 2, one line on stderr naming
the file, no traceback, and nothing written.

For each kind of input file, a broken file (:mod:`reader_strategies`) that its reader refuses is given
to a command that reads it (drawn from the commands that take that file); the command's output paths
point into the same folder, one of them at an existing file, and the folder must come out unchanged
(no file created, none overwritten). The accepted files are left to the reader-level properties
(``test_toml_readers.py``, ``test_file_readers.py``): a valid file would make the command do its work.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

from hypothesis import assume, given
from hypothesis import strategies as st
from reader_strategies import CLI_SETTINGS, assert_cli_refuses, broken_csv, broken_toml, mutated_urdf, refused
from readers.test_file_readers import LOG_HEADER, LOG_ROWS, REFERENCE_HEADER, REFERENCE_ROWS, ROBOT_TOML, URDF
from readers.test_toml_readers import GAINS, ROBOT, STUDY

from fjr_symbolic.gains import load_gains
from fjr_symbolic.identify import read_log
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.sim import read_reference
from fjr_symbolic.tune import load_study

SENTINEL = b"an earlier result that a refused input must not overwrite\n"
Command = Callable[[str, Path], list[str]]
"""(the broken file, the output folder) -> the argument list of ``fjr``."""

ROBOT_COMMANDS: list[Command] = [
    lambda f, o: ["model", "--robot", f],
    lambda f, o: ["verify", "--robot", f, "--json", str(o / "existing.json")],
    lambda f, o: ["simulate", "--robot", f, "--json", str(o / "existing.json"), "--csv", str(o / "run.csv")],
    lambda f, o: ["compare", "--robot", f, "--json", str(o / "existing.json")],
    lambda f, o: ["codegen", "--robot", f, "--out", str(o / "code")],
    lambda f, o: ["tune", "--robot", f, "--budget", "2", "--out", str(o / "existing.toml")],
    lambda f, o: ["robustness", "--robot", f, "--count", "2", "--json", str(o / "existing.json")],
    lambda f, o: ["report", "--robot", f, "--out", str(o / "report")],
]
GAINS_COMMANDS: list[Command] = [
    lambda f, o: ["verify", "--gains", f, "--json", str(o / "existing.json")],
    lambda f, o: ["simulate", "--gains", f, "--json", str(o / "existing.json"), "--plot", str(o / "run.png")],
    lambda f, o: ["codegen", "--gains", f, "--out", str(o / "code")],
    lambda f, o: ["tune", "--gains", f, "--budget", "2", "--out", str(o / "existing.toml")],
    lambda f, o: ["robustness", "--gains", f, "--count", "2", "--json", str(o / "existing.json")],
]
STUDY_COMMANDS: list[Command] = [
    lambda f, o: ["tune", "--study", f, "--out", str(o / "existing.toml")],
    lambda f, o: ["robustness", "--study", f, "--count", "2", "--json", str(o / "existing.json")],
]
URDF_COMMANDS: list[Command] = [
    lambda f, o: ["model", "--robot", f],
    lambda f, o: ["simulate", "--robot", f, "--json", str(o / "existing.json")],
    lambda f, o: ["codegen", "--robot", f, "--out", str(o / "code")],
]
PRIOR = str(builtin_robot_path())


def _check(data: bytes, name: str, reader: Callable[[Path], object], command: Command,
           extra: dict[str, str | bytes] | None = None) -> None:
    """Write ``data`` as ``name`` in a fresh folder (with ``extra`` files and the existing outputs); if
    ``reader`` refuses it, ``fjr`` must refuse it too, writing nothing."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bad = folder / name
        bad.write_bytes(data)
        for fname, content in (extra or {}).items():
            (folder / fname).write_bytes(content if isinstance(content, bytes) else content.encode())
        assume(refused(lambda: reader(bad), bad) is not None)
        for existing in ("existing.json", "existing.toml"):
            (folder / existing).write_bytes(SENTINEL)
        assert_cli_refuses(command(str(bad), folder), folder, bad)


@CLI_SETTINGS
@given(broken_toml(ROBOT), st.sampled_from(ROBOT_COMMANDS))
def test_fjr_refuses_a_broken_robot_file(case: tuple[str, bytes], command: Command) -> None:
    _check(case[1], "robot.toml", load_robot, command)


@CLI_SETTINGS
@given(broken_toml(GAINS), st.sampled_from(GAINS_COMMANDS))
def test_fjr_refuses_a_broken_gains_file(case: tuple[str, bytes], command: Command) -> None:
    _check(case[1], "gains.toml", load_gains, command)


@CLI_SETTINGS
@given(broken_toml(STUDY), st.sampled_from(STUDY_COMMANDS))
def test_fjr_refuses_a_broken_study_file(case: tuple[str, bytes], command: Command) -> None:
    _check(case[1], "study.toml", load_study, command)


@CLI_SETTINGS
@given(mutated_urdf(URDF), st.sampled_from(URDF_COMMANDS))
def test_fjr_refuses_a_broken_urdf(case: tuple[str, bytes], command: Command) -> None:
    """The URDF is broken, the robot file that names it is not: the line names the robot file."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        robot = folder / "robot.toml"
        robot.write_text(ROBOT_TOML)
        (folder / "planar.urdf").write_bytes(case[1])
        assume(refused(lambda: build_model(load_robot(robot)), robot) is not None)
        (folder / "existing.json").write_bytes(SENTINEL)
        assert_cli_refuses(command(str(robot), folder), folder, robot)


@CLI_SETTINGS
@given(broken_csv(LOG_HEADER, LOG_ROWS), st.booleans())
def test_fjr_identify_refuses_a_broken_log(case: tuple[str, bytes], as_validation: bool) -> None:
    def command(f: str, o: Path) -> list[str]:
        logs = ["--log", str(o / "good.csv"), "--validate", f] if as_validation else ["--log", f]
        return ["identify", "--robot", PRIOR, *logs, "--out", str(o / "existing.toml"),
                "--json", str(o / "existing.json")]

    good = ",".join(LOG_HEADER) + "\n" + "\n".join(",".join(repr(x) for x in r) for r in LOG_ROWS) + "\n"
    _check(case[1], "log.csv", lambda p: read_log(p, 2), command, {"good.csv": good})


@CLI_SETTINGS
@given(broken_csv(REFERENCE_HEADER, REFERENCE_ROWS))
def test_fjr_simulate_refuses_a_broken_reference(case: tuple[str, bytes]) -> None:
    def command(f: str, o: Path) -> list[str]:
        return ["simulate", "--robot", PRIOR, "--reference", f, "--csv", str(o / "rehearsal.csv")]

    _check(case[1], "ref.csv", lambda p: read_reference(str(p), 2), command)
