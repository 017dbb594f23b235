"""A small document model rendered to Markdown, self-contained HTML and terminal text.

Numbers are formatted once, by :func:`fmt`, so the Markdown, the HTML and the
terminal show the same digits, and a test can compare them with the JSON.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence, Union

import numpy as np

from .._json import dumps, jsonable

__all__ = ["fmt", "Column", "Table", "Heading", "Para", "Bullets", "Code", "TableBlock", "FigureBlock",
           "Block", "to_markdown", "to_html", "jsonable"]


def fmt(v: Any) -> str:
    """Display form of a value: 4 significant digits, '—' for None/NaN, yes/no for bools."""
    if v is None:
        return "—"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "—"
        if math.isinf(x):
            return "∞" if x > 0 else "−∞"
        return f"{x:.4g}"
    return str(v)


@dataclass(frozen=True)
class Column:
    """A table column: row key and header text."""

    key: str
    header: str


@dataclass(frozen=True)
class Table:
    """A table: key (file name), title, columns, rows (mappings), notes."""

    key: str
    title: str
    columns: tuple[Column, ...]
    rows: tuple[Mapping[str, Any], ...]
    notes: tuple[str, ...] = ()

    def cells(self) -> list[list[str]]:
        """Formatted cells, row by row."""
        return [[fmt(r.get(c.key)) for c in self.columns] for r in self.rows]

    def to_markdown(self) -> str:
        """Pipe table."""
        def esc(s: str) -> str:
            return s.replace("|", "\\|").replace("\n", " ")
        head = "| " + " | ".join(esc(c.header) for c in self.columns) + " |"
        rule = "|" + "|".join("---" if i == 0 else "---:" for i in range(len(self.columns))) + "|"
        body = ["| " + " | ".join(esc(x) for x in row) + " |" for row in self.cells()]
        return "\n".join([head, rule, *body])

    def to_text(self) -> str:
        """Aligned plain text (terminal)."""
        head = [c.header for c in self.columns]
        body = self.cells()
        w = [max(len(x[j]) for x in [head] + body) for j in range(len(head))]

        def line(cells: Sequence[str]) -> str:
            return "  ".join(c.ljust(w[0]) if j == 0 else c.rjust(w[j]) for j, c in enumerate(cells)).rstrip()

        return "\n".join([line(head), "  ".join("-" * x for x in w), *(line(b) for b in body)])

    def to_html(self) -> str:
        """HTML table."""
        h = ["<table>", "<thead><tr>" + "".join(f"<th>{html.escape(c.header)}</th>" for c in self.columns) + "</tr></thead>",
             "<tbody>"]
        for row in self.cells():
            tds = []
            for j, x in enumerate(row):
                cls = ' class="num"' if j > 0 and _numlike(x) else ""
                tds.append(f"<td{cls}>{_inline_html(x)}</td>")
            h.append("<tr>" + "".join(tds) + "</tr>")
        h.append("</tbody></table>")
        return "\n".join(h)

    def to_csv(self) -> str:
        """CSV with full-precision numbers (repr), empty for None/NaN."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([c.key for c in self.columns])
        for r in self.rows:
            out = []
            for c in self.columns:
                v = r.get(c.key)
                if v is None or (isinstance(v, (float, np.floating)) and not math.isfinite(float(v))):
                    out.append("")
                elif isinstance(v, (float, np.floating)):
                    out.append(repr(float(v)))
                else:
                    out.append(str(v))
            w.writerow(out)
        return buf.getvalue()

    def to_json(self) -> dict[str, Any]:
        """JSON object: key, title, columns, rows (raw values), notes."""
        return {"key": self.key, "title": self.title,
                "columns": [{"key": c.key, "header": c.header} for c in self.columns],
                "rows": [jsonable({c.key: r.get(c.key) for c in self.columns}) for r in self.rows],
                "notes": list(self.notes)}


def _numlike(s: str) -> bool:
    return bool(re.fullmatch(r"[−\-+]?[\d.]+(e[+\-]?\d+)?|—|∞", s))


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Code:
    text: str


@dataclass(frozen=True)
class TableBlock:
    table: Table


@dataclass(frozen=True)
class FigureBlock:
    """A figure: PNG bytes (embedded in HTML), its relative path (Markdown) and the SVG path."""

    png_path: str
    svg_path: str
    png: bytes = field(repr=False)
    caption: str


Block = Union[Heading, Para, Bullets, Code, TableBlock, FigureBlock]


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def to_markdown(blocks: Sequence[Block]) -> str:
    """Markdown text of the document."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text)
        elif isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {x}" for x in b.items))
        elif isinstance(b, Code):
            if _is_pipe_table(b.text):  # a Markdown table: shown as a table, not as code
                out.append(_pipe_table_markdown(b.text))
            else:
                out.append("```\n" + b.text.rstrip("\n") + "\n```")
        elif isinstance(b, TableBlock):
            t = b.table
            parts = [f"**{t.title}**", "", t.to_markdown()]
            if t.notes:
                parts += [""] + [f"*{n}*" for n in t.notes]
            out.append("\n".join(parts))
        elif isinstance(b, FigureBlock):
            svg = f" ([SVG]({b.svg_path}))" if b.svg_path else ""
            out.append(f"![{b.caption}]({b.png_path})" + (f"\n\n*{b.caption}*{svg}" if b.caption or svg else ""))
    return "\n\n".join(out).rstrip() + "\n"


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.7em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}h3{margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;vertical-align:top}th{background:#f2f2f2}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
code,pre{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:.9em}
pre{background:#f6f6f6;padding:.6em;overflow-x:auto}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #eee}figcaption{font-size:.9em;color:#444}
.note{font-size:.88em;color:#555;font-style:italic}
"""


def _inline_html(text: str) -> str:
    s = html.escape(text)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", s)
    s = re.sub(r"(?<![*\w])\*([^*\s][^*]*)\*(?![*\w])", r"<em>\1</em>", s)
    s = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", r'<a href="\2">\1</a>', s)
    return s


def _is_pipe_table(text: str) -> bool:
    """A Markdown pipe table: a header row, a |---| rule, rows; every line starts with '|'."""
    lines = [ln for ln in text.strip().splitlines()]
    return len(lines) >= 2 and all(ln.lstrip().startswith("|") for ln in lines) and \
        bool(re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", lines[1].strip()))


def _pipe_cells(line: str) -> list[str]:
    """Cells of a pipe-table row written as ``| a | b |`` (a '|' inside a cell, as in ``|e|``, is kept:
    cells are separated by a '|' with a space on both sides)."""
    inner = line.strip()
    inner = inner[1:] if inner.startswith("|") else inner
    inner = inner[:-1] if inner.endswith("|") else inner
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<=\s)\|(?=\s)", f" {inner} ")]


def _pipe_table_markdown(text: str) -> str:
    """A pipe table with every '|' inside a cell escaped (so that Markdown renders it as one table)."""
    lines = text.strip().splitlines()
    rows = [_pipe_cells(ln) for ln in lines]
    def row(cs: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cs) + " |"
    return "\n".join([row(rows[0]), lines[1].strip()] + [row(r) for r in rows[2:]])


def _pipe_table_html(text: str) -> str:
    """The HTML table of a Markdown pipe table (cells escaped; numeric cells right-aligned)."""
    cells = _pipe_cells
    lines = text.strip().splitlines()
    head = "".join(f"<th>{_inline_html(c)}</th>" for c in cells(lines[0]))
    body = []
    for ln in lines[2:]:
        tds = "".join(f'<td class="num">{_inline_html(c)}</td>' if _numlike(c.split(" / ")[0]) else
                      f"<td>{_inline_html(c)}</td>" for c in cells(ln))
        body.append(f"<tr>{tds}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def to_html(blocks: Sequence[Block], title: str) -> str:
    """Self-contained HTML (figures embedded as base64 PNG; no external resources)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style></head><body>"]
    for b in blocks:
        if isinstance(b, Heading):
            lv = min(max(b.level, 1), 6)
            out.append(f'<h{lv} id="{_slug(b.text)}">{_inline_html(b.text)}</h{lv}>')
        elif isinstance(b, Para):
            for para in b.text.split("\n\n"):
                out.append(f"<p>{_inline_html(para)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline_html(x)}</li>" for x in b.items) + "</ul>")
        elif isinstance(b, Code):
            if _is_pipe_table(b.text):
                out.append(_pipe_table_html(b.text))
            else:
                out.append(f"<pre><code>{html.escape(b.text)}</code></pre>")
        elif isinstance(b, TableBlock):
            t = b.table
            tab = t.to_html().replace("<table>", f"<table><caption>{html.escape(t.title)}</caption>", 1)
            out.append(tab)
            for n in t.notes:
                out.append(f'<p class="note">{_inline_html(n)}</p>')
        elif isinstance(b, FigureBlock):
            data = base64.b64encode(b.png).decode("ascii")
            svg = f" (SVG: <code>{html.escape(b.svg_path)}</code>)" if b.svg_path else ""
            cap = f"<figcaption>{_inline_html(b.caption)}{svg}</figcaption>" if b.caption or svg else ""
            out.append(f'<figure><img alt="{html.escape(b.caption or b.png_path)}" '
                       f'src="data:image/png;base64,{data}">{cap}</figure>')
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def dumps_json(obj: Any) -> str:
    """Strict, stable JSON text of a report file (:func:`aiactl._json.dumps`, NaN/inf as null)."""
    return dumps(obj)
