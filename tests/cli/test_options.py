"""Each shared option is defined once (``fjr_symbolic/cli/options.py``): it reads the same -- spelling,
metavar, help, default, type -- in every subcommand that takes it, and its check refuses a bad value
while parsing, with one line naming the option, before the command does any work."""

from __future__ import annotations

import argparse
import importlib
import re

import pytest

from fjr_symbolic.cli import SUBCOMMANDS, main, subcommand_parser
from fjr_symbolic.cli.commands import command
from fjr_symbolic.cli.common import default_setpoint
from fjr_symbolic.errors import FJRInputError

SHARED = {
    "--robot": set(SUBCOMMANDS) - {"excitation", "identify"},
    "--gains": {"verify", "simulate", "compare", "tune", "robustness", "codegen", "report"},
    "--study": {"tune", "robustness", "report"},
    "--budget": {"tune", "report"},
    "--workers": {"tune", "robustness"},
    "--scheduler": {"tune", "robustness"},
    "--timeout": {"tune", "robustness"},
    "--qd": {"model", "verify", "simulate", "compare", "codegen", "report"},
    "--scheme": {"verify", "simulate", "compare"},
    "--ideal": {"simulate", "compare", "codegen", "verify"},
    "--precision": {"verify", "codegen"},
    "--allow-unverified": {"simulate", "compare", "codegen", "report"},
    "--clamp-tolerance": {"simulate", "compare", "codegen"},
    "--validate": {"identify", "report"},
}
"""Option -> the subcommands where it must read exactly the same (``--robot``: the optional one;
identification's ``--robot PRIOR`` is required and is compared among its own commands below)."""


def _actions(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The parser's actions and those of its own subcommands (``fjr study init``)."""
    out = list(parser._actions)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out += _actions(sub)
    return out


def _options() -> dict[str, dict[str, argparse.Action]]:
    """Subcommand -> option string -> its argparse action (a subcommand's own subcommands included)."""
    return {name: {s: a for a in _actions(subcommand_parser(name)) for s in a.option_strings} for name in SUBCOMMANDS}


def _reading(action: argparse.Action) -> str:
    """What the user sees and gets of an option."""
    return repr((action.help, action.metavar, action.default, action.type, action.choices, action.required,
                 action.nargs, type(action).__name__))


@pytest.fixture(scope="module")
def parsers() -> dict[str, dict[str, argparse.Action]]:
    return _options()


@pytest.mark.parametrize("flag", sorted(SHARED))
def test_a_shared_option_reads_the_same_in_every_subcommand(flag: str,
                                                            parsers: dict[str, dict[str, argparse.Action]]) -> None:
    having = {name for name, opts in parsers.items() if flag in opts and not opts[flag].required}
    assert having == SHARED[flag]
    readings = {name: _reading(parsers[name][flag]) for name in sorted(having)}
    assert len(set(readings.values())) == 1, readings


def test_the_prior_robot_reads_the_same_in_identification(parsers: dict[str, dict[str, argparse.Action]]) -> None:
    prior = {name: _reading(opts["--robot"]) for name, opts in parsers.items() if opts["--robot"].required}
    assert sorted(prior) == ["excitation", "identify"]
    assert len(set(prior.values())) == 1
    assert parsers["identify"]["--robot"].metavar == "PRIOR"


def test_the_qd_help_says_the_default_depends_on_the_joints(parsers: dict[str, dict[str, argparse.Action]]) -> None:
    text = str(parsers["model"]["--qd"].help)
    assert "(0.6, 0.5) rad for 2 joints" in text and "-0.1 rad per joint" in text
    example = re.search(r"\(([-0-9., ]+) for 3 joints", text)
    assert example is not None
    assert tuple(float(v) for v in example.group(1).split(",")) == pytest.approx(default_setpoint(3), abs=1e-12)


def test_the_scheduler_timeout_is_10_s_by_default() -> None:
    """Issue 21: ``--timeout`` for cluster connections, default 10 s."""
    for name in ("tune", "robustness"):
        assert subcommand_parser(name).parse_args([]).timeout == 10.0
    assert subcommand_parser("tune").parse_args(["--timeout", "0.5"]).timeout == 0.5


@pytest.mark.parametrize(("name", "argv", "flag"), [
    ("tune", ["--budget", "0"], "--budget"),
    ("report", ["--budget", "-5"], "--budget"),
    ("tune", ["--seed", "-1"], "--seed"),
    ("verify", ["--seed", "-1"], "--seed"),
    ("tune", ["--workers", "0"], "--workers"),
    ("robustness", ["--workers", "0"], "--workers"),
    ("tune", ["--timeout", "0"], "--timeout"),
    ("robustness", ["--timeout", "-1"], "--timeout"),
    ("tune", ["--timeout", "inf"], "--timeout"),
    ("tune", ["--timeout", "nan"], "--timeout"),
    ("tune", ["--chunks", "0"], "--chunks"),
    ("robustness", ["--count", "0"], "--count"),
    ("simulate", ["--dt", "0"], "--dt"),
    ("codegen", ["--dt", "nan"], "--dt"),
    ("simulate", ["--duration", "-1"], "--duration"),
    ("simulate", ["--velocity-filter", "-0.1"], "--velocity-filter"),
    ("verify", ["--samples", "0"], "--samples"),
    ("verify", ["--dtheta-max", "0"], "--dtheta-max"),
    ("excitation", ["--robot", "p.toml", "--out", "r.csv", "--harmonics", "1"], "--harmonics"),
    ("excitation", ["--robot", "p.toml", "--out", "r.csv", "--max-iter", "-1"], "--max-iter"),
    ("identify", ["--robot", "p.toml", "--log", "a.csv", "--out", "a.toml", "--cutoff", "0"], "--cutoff"),
    ("identify", ["--robot", "p.toml", "--log", "a.csv", "--out", "a.toml", "--max-condition", "1"],
     "--max-condition"),
])
def test_a_bad_value_is_refused_while_parsing(name: str, argv: list[str], flag: str) -> None:
    with pytest.raises(FJRInputError) as exc:
        subcommand_parser(name).parse_args(argv)
    assert exc.value.source == "<command line>" and exc.value.field == flag


@pytest.mark.parametrize(("name", "argv", "dest", "value"), [
    ("tune", ["--budget", "1"], "budget", 1),
    ("tune", ["--seed", "0"], "seed", 0),
    ("tune", ["--workers", "1"], "workers", 1),
    ("tune", ["--timeout", "1e-3"], "timeout", 1e-3),
    ("simulate", ["--velocity-filter", "0"], "velocity_filter", 0.0),
    ("excitation", ["--robot", "p.toml", "--out", "r.csv", "--harmonics", "2", "--max-iter", "0"], "harmonics", 2),
    ("identify", ["--robot", "p.toml", "--log", "a.csv", "--out", "a.toml", "--max-condition", "1.5"],
     "max_condition", 1.5),
])
def test_the_boundary_value_is_accepted(name: str, argv: list[str], dest: str, value: object) -> None:
    assert getattr(subcommand_parser(name).parse_args(argv), dest) == value


@pytest.mark.parametrize(("argv", "needle"), [
    (["simulate", "--plot", "{tmp}/run.xyz"], "unsupported plot format '.xyz'"),
    (["robustness", "--plot", "{tmp}"], "is a directory"),
    (["identify", "--robot", "p.toml", "--log", "a.csv", "--out", "{tmp}/no/dir/a.toml"], "does not exist"),
    (["verify", "--json", "{tmp}/no/dir/v.json"], "does not exist"),
    (["report", "--out", "{tmp}/file"], "is not a directory"),
    (["codegen", "--out", "{tmp}/file"], "is not a directory"),
    (["compare", "--plots", "{tmp}/file"], "is not a directory"),
])
def test_an_unwritable_output_exits_2_before_any_work(argv: list[str], needle: str, tmp_path, monkeypatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("x")
    module = importlib.import_module(command(argv[0]).module)
    monkeypatch.setattr(module, "run", lambda args: pytest.fail("the command ran"))
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"fjr {argv[0]}: error: <command line>: ") and needle in err[0]

