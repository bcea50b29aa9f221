"""Hypothesis strategies of malformed input files, and the checks every reader must pass on them.

The readers' property tests (``tests/readers/``) start from a valid file (a robot TOML, a
gains file, a study, a URDF, a log or reference CSV), break it in one of the ways a user's
file is broken -- a key dropped or misspelt, a value of the wrong type, NaN or inf, a list of
the wrong length, bad UTF-8, a truncated file, a ragged CSV row -- and check that the reader
either accepts it or raises the one-line :class:`~fjr_symbolic.errors.FJRInputError` that
names the file, and nothing else; and, through the ``fjr`` command, exit status 2, one line
on stderr, no traceback, nothing written.

Every property test uses :data:`READER_SETTINGS` (or fewer examples): derandomised, no
example database on disk, a deadline per example, so the whole set stays within about a
minute and gives the same examples on every run.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError

READER_SETTINGS = settings(max_examples=100, deadline=2000, derandomize=True, database=None,
                           suppress_health_check=[HealthCheck.too_slow])
"""Reader-level properties: 100 examples, 2 s per example at most, the same examples every run."""
CLI_SETTINGS = settings(READER_SETTINGS, max_examples=20, deadline=10_000)
"""Through ``fjr``: fewer examples (each is a command run in this process)."""

NAN, INF = math.nan, math.inf
BAD_SCALARS = st.one_of(
    st.sampled_from([NAN, INF, -INF, 0.0, -1.0, -1e-300, 1e300, -1e300, 0, -1, 2 ** 63 - 1, -(2 ** 63), True, False,
                     "", "1.0", "nan", "abc"]),
    st.text(max_size=6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2 ** 63), max_value=2 ** 63 - 1),
)
"""Values that replace a field: wrong types, non-finite, zero, negative, huge."""
BAD_VALUES = st.one_of(
    BAD_SCALARS,
    st.lists(BAD_SCALARS, max_size=4),
    st.lists(st.floats(min_value=-10, max_value=10), min_size=0, max_size=5),
    st.dictionaries(st.sampled_from(["a", "lower", "upper", "value"]), BAD_SCALARS, max_size=2),
)
"""A field's replacement: a bad scalar, a list (wrong length or content), a table."""
INVALID_UTF8 = (b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\x80", b"\xe2\x82")
"""Byte sequences no UTF-8 text contains (stray continuation, surrogate, beyond U+10FFFF, truncated)."""


# --------------------------------------------------------------------------- TOML writing
_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    out = []
    for ch in s:
        code = ord(ch)
        if ch in '"\\':
            out.append("\\" + ch)
        elif code < 0x20 or code == 0x7F or 0xD800 <= code <= 0xDFFF:
            out.append(f"\\u{code:04x}" if code < 0xD800 or code > 0xDFFF else "\\ufffd")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _inline(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_inline(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _table(doc: dict[str, Any], path: list[str], out: list[str]) -> None:
    for k, v in doc.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            out.append(f"{_key(k)} = {_inline(v)}")
    for k, v in doc.items():
        sub = [*path, _key(k)]
        if isinstance(v, dict):
            out.append(f"[{'.'.join(sub)}]")
            _table(v, sub, out)
        elif _is_table_array(v):
            for item in v:
                out.append(f"[[{'.'.join(sub)}]]")
                _table(item, sub, out)


def toml_dumps(doc: dict[str, Any]) -> str:
    """A TOML document whose ``tomllib.loads`` is ``doc`` (tables as sections, arrays of tables as ``[[..]]``)."""
    out: list[str] = []
    _table(doc, [], out)
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- document mutations
def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (keys and list indices) into a parsed document, the root excluded."""
    out: list[tuple[Any, ...]] = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        out.append((*prefix, k))
        out += _paths(v, (*prefix, k))
    return out


def _tables(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Paths of every table (the root ``()`` included)."""
    out = [prefix] if isinstance(node, dict) else []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        out += _tables(v, (*prefix, k))
    return out


def _copy(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: _copy(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_copy(v) for v in node]
    return node


def _parent(doc: Any, path: tuple[Any, ...]) -> Any:
    for k in path[:-1]:
        doc = doc[k]
    return doc


@st.composite
def mutated_document(draw: st.DrawFn, base: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """``base`` with one defect: a key or list entry dropped, an unknown key added, or a value replaced
    by one of :data:`BAD_VALUES`; returns (what was done, the document)."""
    doc = _copy(base)
    kind = draw(st.sampled_from(["drop", "unknown", "replace", "replace"]))
    if kind == "unknown":
        path = draw(st.sampled_from(_tables(doc)))
        node = doc
        for k in path:
            node = node[k]
        name = draw(st.sampled_from(["bogus", "Kp ", "link_mas", "joint", "1", "scenario"]))
        node[name if name not in node else name + "_x"] = draw(BAD_VALUES)
        return f"unknown key {name!r} at {path}", doc
    path = draw(st.sampled_from(_paths(doc)))
    parent = _parent(doc, path)
    if kind == "drop":
        del parent[path[-1]]
        return f"dropped {path}", doc
    value = draw(BAD_VALUES)
    parent[path[-1]] = value
    return f"{path} = {value!r}", doc


def _leaves(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Paths of the numbers (not booleans) of a parsed document."""
    if isinstance(node, bool):
        return []
    if isinstance(node, (int, float)):
        return [prefix]
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    return [p for k, v in items for p in _leaves(v, (*prefix, k))]


@st.composite
def invalid_document(draw: st.DrawFn, base: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """``base`` with one defect every reader of a closed schema must refuse: an unknown key in any table,
    or a number replaced by NaN, a string, a boolean, a table or a nested list."""
    doc = _copy(base)
    if draw(st.booleans()):
        path = draw(st.sampled_from(_tables(doc)))
        node = doc
        for k in path:
            node = node[k]
        name = draw(st.sampled_from(["bogus", "Kp ", "link_mas", "1", "Lower"]))
        node[name] = draw(BAD_VALUES)
        return f"unknown key {name!r} at {path}", doc
    path = draw(st.sampled_from(_leaves(doc)))
    value = draw(st.sampled_from([NAN, "1.0", "", True, False, {}, {"value": 1.0}, [[1.0]]]))
    _parent(doc, path)[path[-1]] = value
    return f"{path} = {value!r}", doc


@st.composite
def corrupted_bytes(draw: st.DrawFn, text: str) -> tuple[str, bytes]:
    """``text`` as UTF-8 with one byte-level defect: truncated, invalid UTF-8 inserted, a byte replaced,
    a line dropped or repeated, or emptied; returns (what was done, the bytes)."""
    data = text.encode("utf-8")
    kind = draw(st.sampled_from(["truncate", "utf8", "byte", "drop_line", "repeat_line", "empty"]))
    if kind == "empty":
        return "empty", draw(st.sampled_from([b"", b"\n", b"\xef\xbb\xbf", b"\x00"]))
    if kind in ("drop_line", "repeat_line"):
        lines = data.split(b"\n")
        k = draw(st.integers(0, len(lines) - 1))
        lines = lines[:k] + lines[k + 1:] if kind == "drop_line" else lines[:k + 1] + lines[k:]
        return f"{kind} {k}", b"\n".join(lines)
    k = draw(st.integers(0, len(data)))
    if kind == "truncate":
        return f"truncated at {k}", data[:k]
    if kind == "utf8":
        bad = draw(st.sampled_from(INVALID_UTF8))
        return f"{bad!r} at {k}", data[:k] + bad + data[k:]
    b = draw(st.integers(0, 255))
    return f"byte {b} at {k}", data[:k] + bytes([b]) + data[k + 1:]


def broken_toml(base: dict[str, Any]) -> st.SearchStrategy[tuple[str, bytes]]:
    """A TOML file from ``base`` broken at the document level or at the byte level."""
    return st.one_of(mutated_document(base).map(lambda d: (d[0], toml_dumps(d[1]).encode("utf-8"))),
                     corrupted_bytes(toml_dumps(base)))


# --------------------------------------------------------------------------- XML mutations
@st.composite
def mutated_urdf(draw: st.DrawFn, text: str) -> tuple[str, bytes]:
    """A URDF with one defect: an element dropped or duplicated, an attribute dropped or set to junk
    (non-numbers, NaN, inf, negative, wrong counts), a joint type changed, a link reference changed
    (unknown link, a cycle), or a byte-level defect of :func:`corrupted_bytes`."""
    if draw(st.integers(0, 3)) == 0:
        return draw(corrupted_bytes(text))
    root = ET.fromstring(text)
    elements = list(root.iter())[1:]
    el = draw(st.sampled_from(elements))
    parent = next(p for p in root.iter() if el in list(p))
    kind = draw(st.sampled_from(["drop", "duplicate", "attr_drop", "attr", "attr", "type", "link"]))
    what = f"{kind} <{el.tag} {dict(el.attrib)}>"
    if kind == "drop":
        parent.remove(el)
    elif kind == "duplicate":
        parent.append(ET.fromstring(ET.tostring(el)))
    elif kind in ("attr_drop", "attr") and el.attrib:
        key = draw(st.sampled_from(sorted(el.attrib)))
        if kind == "attr_drop":
            del el.attrib[key]
        else:
            el.set(key, draw(st.sampled_from(["", "abc", "nan", "inf", "-1", "-1e9", "1 2", "1 2 3 4", "0 0 0",
                                              "1e400", "0 nan 1", "link1", "base"])))
        what += f" {key}"
    elif kind == "type":
        joints = root.findall("joint")
        j = draw(st.sampled_from(joints))
        j.set("type", draw(st.sampled_from(["prismatic", "floating", "planar", "fixed", "continuous", "bogus", ""])))
        what = f"joint {j.get('name')} type {j.get('type')}"
    elif kind == "link":
        joints = root.findall("joint")
        j = draw(st.sampled_from(joints))
        links = [str(x.get("name")) for x in root.findall("link")] + ["nowhere"]
        tag = draw(st.sampled_from(["parent", "child"]))
        target = j.find(tag)
        if target is not None:
            target.set("link", draw(st.sampled_from(links)))
        what = f"joint {j.get('name')} {tag} -> {target.get('link') if target is not None else None}"
    return what, ET.tostring(root)


# --------------------------------------------------------------------------- CSV mutations
@st.composite
def broken_csv(draw: st.DrawFn, header: list[str], rows: list[list[float]], surely: bool = False) -> tuple[str, bytes]:
    """A CSV (``header`` then ``rows``) with one defect: a header column dropped, renamed or repeated; a
    cell made junk (empty, text, NaN, inf); a row with a cell too few or too many; time out of order or
    unevenly spaced; or a byte-level defect of :func:`corrupted_bytes`. With ``surely``, only defects
    every reader must refuse (no byte-level defect, no time shift within the readers' tolerance)."""
    names = list(header)
    cells = [[repr(x) for x in row] for row in rows]
    kinds = ["header_drop", "header_rename", "header_repeat", "cell", "cell", "ragged", "time"]
    kind = draw(st.sampled_from(kinds if surely else [*kinds, "bytes"]))
    col = draw(st.integers(0, len(names) - 1))
    r = draw(st.integers(0, len(cells) - 1))
    what = kind
    if kind == "header_drop":
        names.pop(col)
        for row in cells:
            row.pop(col)
    elif kind == "header_rename":
        names[col] = draw(st.sampled_from(["", "x", "q_0", "q_9", "theta", "tau_1 2", "T", "t ", "theta_ref_0",
                                           "theta_ref_9", "dq_1", "q_-1", "Q_1", "\ufefft"]))
        what += f" {col} -> {names[col]!r}"
    elif kind == "header_repeat":
        names.append(names[col])
        for row in cells:
            row.append(row[col])
    elif kind == "cell":
        cells[r][col] = draw(st.sampled_from(["", " ", "abc", "nan", "inf", "-inf", "1e400", "0x10", "1,2", "--1",
                                              "None"]))
        what += f" row {r} col {col} = {cells[r][col]!r}"
    elif kind == "ragged":
        if draw(st.booleans()):
            cells[r].pop(col)
        else:
            cells[r].append("0.0")
        what += f" row {r}"
    elif kind == "time":
        t = names.index("t") if "t" in names else 0
        shifts = [-1.0, -1e-3, 3e-4, 0.5] if surely else [-1.0, -1e-3, 3e-4, 0.5, 1e-9]
        cells[r][t] = repr(float(rows[r][0]) + draw(st.sampled_from(shifts)))
        what += f" row {r}"
    text = ",".join(names) + "\n" + "\n".join(",".join(row) for row in cells) + "\n"
    if kind == "bytes":
        return draw(corrupted_bytes(text))
    return what, text.encode("utf-8")


# --------------------------------------------------------------------------- the checks
def refused(read: Callable[[], object], path: Path) -> FJRInputError | None:
    """Run ``read``: ``None`` if it accepts the file, its :class:`FJRInputError` if it refuses it.

    Any other exception propagates (a reader bug); a refusal must be one line naming the file.
    """
    try:
        read()
    except FJRInputError as exc:
        message = str(exc)
        assert "\n" not in message and "\r" not in message, f"more than one line: {message!r}"
        assert exc.source == str(path) or message.startswith(str(path)), f"does not name {path}: {message!r}"
        return exc
    return None


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def run_fjr(argv: list[str]) -> tuple[int, str, str]:
    """``fjr ARGV`` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def assert_cli_refuses(argv: list[str], folder: Path, bad: Path) -> None:
    """``fjr ARGV`` on a refused file: exit 2, one line on stderr naming ``bad``, no traceback, and no file
    below ``folder`` created, changed or removed."""
    before = snapshot(folder)
    status, _, err = run_fjr(argv)
    lines = err.strip().splitlines()
    assert status == 2, f"exit status {status}, stderr {err!r}"
    assert len(lines) == 1 and "Traceback" not in err, f"stderr is not one line: {err!r}"
    assert str(bad) in lines[0], f"the line does not name {bad}: {lines[0]!r}"
    assert snapshot(folder) == before, "a refused input left files written"
