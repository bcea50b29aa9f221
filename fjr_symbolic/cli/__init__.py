"""The ``fjr`` command: parses arguments, calls the library, prints.

Layout of this package (imports flow down; nothing here imports this face)::

    commands.py       the table: name -> one-line help -> module (``fjr --help`` needs nothing else)
    options.py        every option shared by two or more subcommands, defined once (spelling, help,
                      default, check)
    common.py         loaders: robot + gains, vectors, output paths
    scenario.py       simulate/compare: the scenario options, the backend line
    outputs.py        printing and writing one run's indexes (text table, JSON, CSV, plot)
    pil.py            ``--pil``: the loop with the controller on an emulated board
    rehearse.py       ``simulate --reference``: rehearse an identification experiment
    *_cmd.py          one module per subcommand: ``register(subparsers)`` and ``run(args)``

Only the chosen subcommand's module is imported (:func:`build_parser`): ``fjr --help`` and
``fjr model`` start in about the time of importing casadi and numpy (``benchmarks/bench_cli.py``).
Bad input raises :class:`~fjr_symbolic.errors.FJRInputError` -- from an option's check while
parsing or from the library -- printed as one line ``fjr CMD: error: ...``, exit status 2, no
traceback; Ctrl-C exits 130.  The library's progress lines (:mod:`fjr_symbolic.progress`: compiling
a simulator, the excitation's iterations, the identification's steps, the obligations, ...) are
printed on stderr as ``fjr CMD: ...`` while the command runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from fjr_symbolic.cli.commands import COMMANDS, Command, command
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.progress import listen
from fjr_symbolic.version import __version__

SUBCOMMANDS: tuple[str, ...] = tuple(c.name for c in COMMANDS)
"""The subcommands, in ``--help`` order."""


def chosen_command(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv``: its first word that is not an option (``fjr`` itself takes
    only ``--help`` and ``--version``, neither with a value); ``None`` if there is none."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(name: str | None = None) -> argparse.ArgumentParser:
    """The argument parser: every subcommand listed with its one-line help, and the full parser of
    subcommand ``name`` (its module imported) if ``name`` is one of :data:`SUBCOMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="fjr", description="Flexible-joint robot workbench: PBC-LSE (Sun et al. 2019) and its rivals.")
    parser.add_argument("--version", action="version", version=f"fjr-workbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for c in COMMANDS:
        if c.name == name:
            importlib.import_module(c.module).register(sub)
        else:
            sub.add_parser(c.name, help=c.help)
    return parser


def subcommand_parser(name: str) -> argparse.ArgumentParser:
    """The full parser of subcommand ``name`` (``fjr NAME``); ``KeyError`` for an unknown name."""
    c: Command = command(name)
    parser = build_parser(c.name)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[c.name]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fjr`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    name = chosen_command(argv)
    try:
        args = build_parser(name).parse_args(argv)
        with listen(sys.stderr, f"fjr {name}"):
            status = args.func(args)
    except FJRInputError as exc:
        print(f"fjr {name}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fjr {name}: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


__all__ = ["SUBCOMMANDS", "build_parser", "chosen_command", "main", "subcommand_parser"]

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
