"""The ``fjr`` command: parses arguments, calls the library, prints.

Each subcommand lives in its own module of this package with ``register(subparsers)``
(adds its parser, sets ``func``); :data:`SUBCOMMANDS` lists them in ``--help`` order.
Bad input raises :class:`~fjr_symbolic.errors.FJRInputError`: printed as one line,
exit status 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.version import __version__

SUBCOMMANDS: tuple[str, ...] = ("model", "verify", "simulate", "compare", "tune", "robustness", "codegen", "excitation",
                                "identify", "report")
"""Modules of this package that register a subcommand, in ``--help`` order."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="fjr", description="Flexible-joint robot workbench: PBC-LSE (Sun et al. 2019) and its rivals.")
    parser.add_argument("--version", action="version", version=f"fjr-workbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"fjr_symbolic.cli.{name}_cmd").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fjr`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except FJRInputError as exc:
        print(f"fjr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fjr {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
