"""A small document model for the report, rendered to Markdown and self-contained HTML.

A report is a list of :class:`Section`; a section holds blocks (paragraphs, tables, code,
figures).  Both renderers read the same blocks, so ``report.md`` and ``index.html`` say the
same thing.  Figures are PNG bytes: written beside ``report.md`` and embedded in the HTML as
``data:`` URIs, so ``index.html`` is one self-contained file.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from matplotlib.figure import Figure

from fjr_symbolic.fileio import atomic_write


@dataclass(frozen=True)
class Paragraph:
    """Plain text (may contain inline `code` in backticks)."""

    text: str
    """The paragraph."""


@dataclass(frozen=True)
class Table:
    """A table of strings with a header row."""

    header: tuple[str, ...]
    """Column titles."""
    rows: tuple[tuple[str, ...], ...]
    """Body rows, each as long as ``header``."""
    caption: str = ""
    """Optional caption above the table."""


@dataclass(frozen=True)
class Code:
    """Preformatted text (command output, C signatures)."""

    text: str
    """The text, shown verbatim."""


@dataclass(frozen=True)
class Image:
    """A PNG figure."""

    name: str
    """File name stem (``fig_name.png`` beside report.md)."""
    png: bytes
    """PNG data."""
    caption: str = ""
    """Caption under the figure."""


Block = Paragraph | Table | Code | Image


@dataclass(frozen=True)
class Section:
    """A titled section of the report."""

    title: str
    """Heading."""
    blocks: tuple[Block, ...]
    """Content, in order."""
    seconds: float = 0.0
    """Wall time the stage that made it took [s]."""


@dataclass(frozen=True)
class Report:
    """The whole report."""

    title: str
    """Document title."""
    sections: tuple[Section, ...] = field(default_factory=tuple)
    """Sections in order."""


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """PNG bytes of a matplotlib figure."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def table(header: Sequence[str], rows: Sequence[Sequence[object]], caption: str = "") -> Table:
    """A :class:`Table` from any printable cells."""
    return Table(tuple(str(h) for h in header), tuple(tuple(str(c) for c in r) for r in rows), caption)


def markdown_blocks(text: str) -> list[Block]:
    """Blocks from the Markdown the library's text reports emit: ``|`` tables, headings, paragraphs.

    Consecutive lines starting with ``|`` become a :class:`Table` (the ``|---|`` row is
    dropped); every other non-empty line (a ``#`` heading or a statement) becomes a paragraph.
    """
    blocks: list[Block] = []
    rows: list[list[str]] = []
    para: list[str] = []

    def flush() -> None:
        if rows:
            blocks.append(table(rows[0], rows[1:]))
            rows.clear()
        if para:
            blocks.append(Paragraph(" ".join(para)))
            para.clear()

    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("|"):
            if para:
                flush()
            cells = [c.strip() for c in stripped.strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                rows.append(cells)
        elif not stripped:
            flush()
        else:
            flush()
            para.append(stripped.lstrip("#").strip())
    flush()
    return blocks


def to_markdown(report: Report) -> str:
    """The report as GitHub-flavoured Markdown (images referenced as ``fig_<name>.png``)."""
    out = [f"# {report.title}", ""]
    for sec in report.sections:
        out += [f"## {sec.title}", ""]
        for b in sec.blocks:
            if isinstance(b, Paragraph):
                out += [b.text, ""]
            elif isinstance(b, Table):
                if b.caption:
                    out += [f"*{b.caption}*", ""]
                out.append("| " + " | ".join(b.header) + " |")
                out.append("|" + "---|" * len(b.header))
                out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in b.rows]
                out.append("")
            elif isinstance(b, Code):
                out += ["```", b.text.rstrip("\n"), "```", ""]
            elif isinstance(b, Image):
                out += [f"![{b.caption}](fig_{b.name}.png)", ""]
                if b.caption:
                    out += [f"*{b.caption}*", ""]
    return "\n".join(out)


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}
th{background:#eee}td:first-child,th:first-child{text-align:left}pre{background:#f6f6f6;padding:.8em;overflow:auto}
img{max-width:100%}figcaption{font-style:italic;color:#555}.secs{color:#888;font-size:.8em;font-weight:normal}
"""


def _inline(text: str) -> str:
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def to_html(report: Report) -> str:
    """The report as one self-contained HTML page (figures embedded as data URIs)."""
    out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
           f"<title>{html.escape(report.title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{html.escape(report.title)}</h1>"]
    for sec in report.sections:
        secs = f" <span class='secs'>({sec.seconds:.1f} s)</span>" if sec.seconds else ""
        out.append(f"<h2>{html.escape(sec.title)}{secs}</h2>")
        for b in sec.blocks:
            if isinstance(b, Paragraph):
                out.append(f"<p>{_inline(b.text)}</p>")
            elif isinstance(b, Table):
                cap = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
                head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
                body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in b.rows)
                out.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
            elif isinstance(b, Code):
                out.append(f"<pre>{html.escape(b.text)}</pre>")
            elif isinstance(b, Image):
                data = base64.b64encode(b.png).decode("ascii")
                out.append(f"<figure><img alt='{html.escape(b.caption or b.name)}' "
                           f"src='data:image/png;base64,{data}'><figcaption>{_inline(b.caption)}"
                           "</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out)


def write_report(report: Report, out_dir: Path) -> tuple[Path, Path]:
    """Write ``index.html``, ``report.md`` and the figures into ``out_dir``; returns both paths.

    Each file is written to a temporary name and renamed, so an interrupted run never
    leaves a half-written report over a previous one.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    for sec in report.sections:
        for b in sec.blocks:
            if isinstance(b, Image):
                atomic_write(out_dir / f"fig_{b.name}.png", b.png, "--out")
    md, page = out_dir / "report.md", out_dir / "index.html"
    atomic_write(md, to_markdown(report), "--out")
    atomic_write(page, to_html(report), "--out")
    return page, md
