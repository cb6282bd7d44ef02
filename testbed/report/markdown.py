"""The markdown the testbed writes (``report.md`` of a reproduction, ``table.md`` of a
comparison) as HTML: headings, paragraphs, lists and tables, the tables through the one table
of every page (``testbed.report.html.table``), every text escaped. Only that subset: the files
are the testbed's own."""

from __future__ import annotations

import re
from html import escape

from testbed.figures.quantities import Number
from testbed.report.html import table

__all__ = ["markdown_html"]

_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_NUMBER = re.compile(r"^\*{0,2}-?\d[\d.e+-]*%?( ± [\d.e+-]+%?| / -?\d[\d.e+-]*%?)?"
                     r"( \(\d+ of \d+\))?\*{0,2}( !)?( \^)?$")
"""A cell that is a number (with its interval, its count, or a pair: mean / p95; compare's marks
``!`` and ``^``): right-aligned."""


def _inline(text: str) -> str:
    """``code`` and **bold** of escaped ``text``."""
    return _BOLD.sub(r"<strong>\1</strong>", _CODE.sub(r"<code>\1</code>", escape(text)))


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _table(lines: list[str]) -> str:
    header, *rows = [_cells(line) for line in lines if not re.fullmatch(r"[|\s:-]+", line)]
    shown = [[Number(_inline(c)) if _NUMBER.match(c) else _inline(c) for c in row]
             for row in rows]
    # every cell is HTML already (escaped by _inline); headings are plain text
    return table([re.sub(r"[*`]", "", h) for h in header], shown,
                 html_columns=range(len(header)))


def markdown_html(text: str) -> str:
    """``text`` (the testbed's markdown) as HTML."""
    out: list[str] = []
    block: list[str] = []
    kind = ""

    def close() -> None:
        nonlocal kind
        if kind == "table":
            out.append(_table(block))
        elif kind == "list":
            out.append("<ul>" + "".join(f"<li>{_inline(b[2:])}</li>" for b in block) + "</ul>")
        elif kind == "p":
            out.append(f"<p>{_inline(' '.join(block))}</p>")
        block.clear()
        kind = ""

    for line in text.splitlines():
        now = ("table" if line.startswith("|") else "list" if line.startswith("- ")
               else "" if not line.strip() or line.startswith("#") else "p")
        if now != kind:
            close()
        if line.startswith("#"):
            level, _, title = line.partition(" ")
            depth = min(len(level) + 1, 4)  # the page's own title is the h1
            out.append(f"<h{depth}>{_inline(title)}</h{depth}>")
        elif now:
            kind = now
            block.append(line)
    close()
    return "\n".join(out)
