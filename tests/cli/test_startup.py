"""``fjr`` imports only what the chosen subcommand needs: ``fjr --help`` lists every subcommand
from the table without importing one of their modules, ``fjr CMD --help`` imports that command's
module alone, and ``fjr model`` runs without the heavy libraries of the other commands.
The exit statuses: 2 for bad input (one line), 130 on Ctrl-C.  (Times: ``benchmarks/bench_cli.py``.)"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from fjr_symbolic.cli import SUBCOMMANDS, main, model_cmd
from fjr_symbolic.cli.commands import COMMANDS
from fjr_symbolic.version import __version__

HEAVY = ("cvxpy", "scipy", "scipy.optimize", "matplotlib", "distributed", "dask", "ipywidgets", "adam", "sympy")
"""Libraries ``fjr model`` (built-in robot) and ``fjr --help`` must not import."""


def _probe(code: str) -> dict:
    """Run ``code`` (which ends by printing one JSON line) in a fresh interpreter; return that JSON."""
    prelude = ("import contextlib, io, json, sys\n"
               "from fjr_symbolic.cli import main\n"
               "def run(argv):\n"
               "    out = io.StringIO()\n"
               "    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):\n"
               "        try:\n"
               "            return main(argv)\n"
               "        except SystemExit as exc:\n"
               "            return exc.code\n")
    done = subprocess.run([sys.executable, "-c", prelude + code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_table_names_every_subcommand_once_in_help_order() -> None:
    assert SUBCOMMANDS == ("model", "verify", "simulate", "compare", "study", "tune", "robustness", "codegen",
                           "excitation", "identify", "report")
    assert [c.module for c in COMMANDS] == [f"fjr_symbolic.cli.{name}_cmd" for name in SUBCOMMANDS]


def test_help_lists_every_subcommand_with_its_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for c in COMMANDS:
        assert f" {c.name} {' '.join(c.help.split())}" in text, c.name
    positions = [text.index(f" {name} ") for name in SUBCOMMANDS]
    assert positions == sorted(positions)


def test_help_and_model_import_no_subcommand_module_and_no_heavy_library() -> None:
    found = _probe(f"heavy = {HEAVY!r}\n"
                   f"modules = {[c.module for c in COMMANDS]!r}\n"
                   "def loaded():\n"
                   "    return {'cmd': sorted(m for m in modules if m in sys.modules),\n"
                   "            'heavy': sorted(m for m in heavy if m in sys.modules)}\n"
                   "after_help = (run(['--help']), loaded())\n"
                   "after_model = (run(['model']), loaded())\n"
                   "print(json.dumps({'help': after_help, 'model': after_model}))\n")
    assert found["help"] == [0, {"cmd": [], "heavy": []}]
    assert found["model"] == [0, {"cmd": ["fjr_symbolic.cli.model_cmd"], "heavy": []}]


def test_each_subcommand_help_imports_that_subcommand_module_alone() -> None:
    modules = [c.module for c in COMMANDS]
    found = _probe(f"modules = {modules!r}\n"
                   "seen = []\n"
                   f"for name in {list(SUBCOMMANDS)!r}:\n"
                   "    status = run([name, '--help'])\n"
                   "    seen.append([name, status, sorted(m for m in modules if m in sys.modules)])\n"
                   "print(json.dumps(seen))\n")
    for i, (name, status, loaded) in enumerate(found):
        assert status == 0, name
        assert loaded == sorted(modules[:i + 1]), name


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_each_subcommand_help_is_its_full_parser(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: fjr {name} ")
    assert "--robot" in text      # every subcommand takes a robot: the stub of the table has no options


@pytest.mark.parametrize("argv", [[], ["bogus"], ["--bogus"], ["model", "--bogus"]])
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error:" in capsys.readouterr().err


def test_bad_input_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model", "--qd", "0.6"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == ["fjr model: error: <command line>: --qd: must be 2 comma-separated finite numbers, "
                                "got '0.6'"]


def test_ctrl_c_exits_130(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def interrupted(args: object) -> int:
        raise KeyboardInterrupt
    monkeypatch.setattr(model_cmd, "run", interrupted)
    assert main(["model"]) == 130
    assert capsys.readouterr().err.splitlines() == ["fjr model: interrupted"]


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"fjr-workbench {__version__}"
