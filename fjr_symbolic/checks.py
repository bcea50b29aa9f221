"""The one place where input files and fields are checked.

Every loader of the workbench (robot file, gains file, study file, scenario, codegen
options, command line) reads its file with :func:`read_toml` (a CSV of numbers -- a log, a
reference -- with :func:`read_csv`) and checks its fields with
the functions here, so that the same mistake always gives the same one-line message:
an :class:`~fjr_symbolic.errors.FJRInputError` naming the source (file or ``"<api>"``),
the field and the reason.  Nothing here knows about robots or laws.
"""

from __future__ import annotations

import gzip
import math
import tomllib
from collections.abc import Iterable, Mapping
from enum import Enum
from pathlib import Path
from typing import Any, TypeVar

from fjr_symbolic.errors import FJRInputError

API = "<api>"
"""Source name of values given through the Python API."""

E = TypeVar("E", bound=Enum)


def is_number(x: object) -> bool:
    """True for an int or float that is not a bool (NaN and inf included)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def is_finite(x: object) -> bool:
    """True for a finite int or float that is not a bool."""
    return is_number(x) and math.isfinite(x)  # type: ignore[arg-type]


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read and parse a TOML file.

    Raises
    ------
    FJRInputError
        Field ``<file>``: the file cannot be read, is not UTF-8 text, or is not valid TOML.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FJRInputError(str(path), "<file>", f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise FJRInputError(str(path), "<file>", "is not UTF-8 text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FJRInputError(str(path), "<file>", f"is not valid TOML: {exc}") from None


GZIP_MAGIC = b"\x1f\x8b"
"""The first two bytes of a gzip file."""


def read_csv(path: str | Path, expected: str) -> tuple[list[str], list[list[float]]]:
    """Read a CSV file of numbers: a header line of column names, then one row of numbers per line.

    Blank lines are skipped; values may be surrounded by blanks; a gzip-compressed file (recognised
    by its first bytes, whatever its name: ``log.csv.gz``) is decompressed as it is read.
    ``expected`` describes the header for the messages (e.g. ``"t, theta_ref_1..theta_ref_n"``).

    Returns
    -------
    (list of str, list of list of float)
        The column names and the rows (every row has one finite number per column).

    Raises
    ------
    FJRInputError
        Field ``<file>``: the file cannot be read or is not UTF-8 text; ``<header>``: it is
        empty; the column's name: a column appears twice, or a value is not a finite number
        (the line named); ``<data>``: a line has more or fewer values than the header.
    """
    src = str(path)
    try:
        raw = Path(path).read_bytes()
        text = (gzip.decompress(raw) if raw[:2] == GZIP_MAGIC else raw).decode("utf-8")
    except OSError as exc:
        raise FJRInputError(src, "<file>", f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise FJRInputError(src, "<file>", "is not UTF-8 text") from None
    except EOFError:
        raise FJRInputError(src, "<file>", "is a truncated gzip file") from None
    lines = text.splitlines()
    names = [c.strip() for c in lines[0].split(",")] if lines else []
    if not names or names == [""]:
        raise FJRInputError(src, "<header>", f"the file is empty (expected a header {expected})")
    for name in names:
        if names.count(name) > 1:
            raise FJRInputError(src, name or "<header>", "column appears twice")
    rows: list[list[float]] = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        where = f"data row {len(rows) + 1} (line {number})"
        cells = line.split(",")
        if len(cells) != len(names):
            raise FJRInputError(src, "<data>", f"{where} has {len(cells)} values, the header {len(names)} columns")
        row = []
        for name, cell in zip(names, cells):
            try:
                value = float(cell)
            except ValueError:
                raise FJRInputError(src, name or "<data>", f"not a number {cell.strip()!r} in {where}") from None
            if not math.isfinite(value):
                raise FJRInputError(src, name or "<data>", f"non-finite value (NaN or inf) in {where}")
            row.append(value)
        rows.append(row)
    return names, rows


def table(value: object, source: str, where: str) -> dict[str, Any]:
    """``value`` as a dict, or an error saying that ``where`` must be a table."""
    if not isinstance(value, dict):
        raise FJRInputError(source, where or "<file>", "must be a table")
    return value


def take(value: object, allowed: Iterable[str], required: Iterable[str], source: str, prefix: str,
         word: str = "key") -> dict[str, Any]:
    """Check a TOML table's keys: every key allowed, every required key present.

    Parameters
    ----------
    value : object
        The parsed table.
    allowed, required : iterable of str
        Keys that may / must appear.
    source : str
        File name (or ``"<api>"``) for the message.
    prefix : str
        Field prefix, e.g. ``"joint[2]."`` or ``""`` for the top level.
    word : str
        What a key is called in the message (``"key"`` or ``"field"``).

    Returns
    -------
    dict
        A shallow copy of the table.
    """
    tab = table(value, source, prefix.rstrip("."))
    allowed = tuple(allowed)
    unknown = sorted(set(tab) - set(allowed))
    if unknown:
        raise FJRInputError(source, prefix + unknown[0], f"unknown {word} (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in tab:
            raise FJRInputError(source, prefix + key, f"required {word} is missing")
    return dict(tab)


def number(x: object, source: str, where: str, lo: float | None = None, lo_open: bool = False,
           hi: float | None = None, unit: str = "") -> float:
    """A finite number within ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``), as float."""
    u = f" {unit}" if unit else ""
    if not is_finite(x):
        raise FJRInputError(source, where, f"must be a finite number{u}, got {x!r}")
    v = float(x)  # type: ignore[arg-type]
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise FJRInputError(source, where, f"must be {'>' if lo_open else '>='} {lo:g}{u}, got {x!r}")
    if hi is not None and v > hi:
        raise FJRInputError(source, where, f"must be <= {hi:g}{u}, got {x!r}")
    return v


def integer(x: object, source: str, where: str, lo: int, hi: int | None = None) -> int:
    """An int (not a bool) within ``[lo, hi]``."""
    if isinstance(x, bool) or not isinstance(x, int) or x < lo or (hi is not None and x > hi):
        span = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise FJRInputError(source, where, f"must be an integer {span}, got {x!r}")
    return x


def vector(x: object, source: str, where: str, length: int | None = None) -> tuple[float, ...]:
    """A non-empty sequence of finite numbers (of ``length`` entries if given), as a tuple of floats."""
    if isinstance(x, (str, bytes, Mapping)):
        raise FJRInputError(source, where, f"must be a list of numbers, got {x!r}")
    try:
        out = tuple(float(v) for v in x)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise FJRInputError(source, where, f"must be a list of numbers, got {x!r}") from None
    if len(out) == 0 or not all(math.isfinite(v) for v in out):
        raise FJRInputError(source, where, f"must be a non-empty list of finite numbers, got {x!r}")
    if length is not None and len(out) != length:
        raise FJRInputError(source, where, f"needs {length} entries (one per joint), got {len(out)}")
    return out


def numbers(x: object, source: str, where: str) -> tuple[float, ...]:
    """A number or a list of numbers (not checked for finiteness), as a tuple of floats."""
    seq: list[Any] = x if isinstance(x, list) else [x]
    for v in seq:
        if not is_number(v):
            raise FJRInputError(source, where, f"must be a number or a list of numbers, got {x!r}")
    return tuple(float(v) for v in seq)


def enum_value(cls: type[E], value: object, source: str, where: str) -> E:
    """``cls(value)``, or an error listing the allowed values."""
    try:
        return cls(value)
    except ValueError:
        allowed = ", ".join(str(m.value) for m in cls)
        raise FJRInputError(source, where, f"must be one of {allowed}, got {value!r}") from None


def boolean(x: object, source: str, where: str) -> bool:
    """A TOML boolean."""
    if not isinstance(x, bool):
        raise FJRInputError(source, where, f"must be true or false, got {x!r}")
    return x


def relabel(exc: FJRInputError, source: str, prefix: str = "") -> FJRInputError:
    """The same error re-attributed to ``source`` (a file) with ``prefix`` before its field."""
    return FJRInputError(source, prefix + exc.field, exc.reason)
