"""The pieces every report page is made of, every text escaped (``html.escape``): the page with
its style, headings, tables, figures drawn into the page, and the marker that says the testbed
wrote it (docs/design.md "Reports")."""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Iterable, Sequence
from html import escape
from pathlib import Path
from urllib.parse import quote

from testbed.figures.quantities import Number

__all__ = ["GENERATOR", "embedded_figure", "figure", "file_links", "is_report", "link", "page",
           "pairs", "table", "value"]

GENERATOR = "lcs-testbed report"
"""The ``<meta name="generator">`` of every page the testbed wrote: only such a report.html is
replaced when a report is written again."""
_META = f'<meta name="generator" content="{GENERATOR}">'

STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 1.5em auto; max-width: min(96vw, 110em);
       padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em;
       border-bottom: 1px solid #ddd; }
div.table { max-width: 100%; overflow-x: auto; margin: 0.5em 0; }
table { border-collapse: collapse; font-size: 0.85em; }
td, th { border: 1px solid #ddd; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f4f4f4; font-weight: 600; } tfoot td { border-top: 2px solid #888;
       font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figure img, video { max-width: min(100%, 60em); border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.verdict, .status { display: inline-block; padding: 0.1em 0.6em; border-radius: 0.3em; }
.verdict { color: #fff; font-weight: 600; } .verdict.held { background: #2a7d2a; }
.verdict.lost { background: #b86e00; } .verdict.ended { background: #b02a2a; }
.status { border: 1px solid #bbb; color: #444; } .muted { color: #666; }
.row { display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }
.row > figure { flex: 1 1 28em; margin: 0; } .plot { margin: 0.5em 0 1em; }
.metrics { display: grid; grid-template-columns: repeat(auto-fill, minmax(19em, 1fr));
           gap: 0.3em 1.5em; font-size: 0.9em; }
.metrics div { display: flex; justify-content: space-between; border-bottom: 1px dotted #ccc; }
.metrics span:last-child { font-variant-numeric: tabular-nums; }
dl.provenance { display: grid; grid-template-columns: max-content 1fr; gap: 0 1em;
       font-size: 0.8em; color: #444; background: #f7f7f7; padding: 0.5em 0.8em; margin: 0; }
dl.provenance dt { font-weight: 600; } dl.provenance dd { margin: 0; overflow-wrap: anywhere; }
"""


def page(title: str, body: Iterable[str], head: str = "") -> str:
    """A whole HTML5 page: ``title`` (escaped here), the ``body`` parts and what goes in its
    ``head`` (scripts; both already HTML)."""
    return "\n".join([
        "<!doctype html>", '<html lang="en">', "<head>", '<meta charset="utf-8">', _META,
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        '<link rel="icon" href="data:,">',  # no request for a favicon.ico that is not there
        f"<title>{escape(title)}</title>", f"<style>{STYLE}</style>", head, "</head>",
        "<body>", *body, "</body>", "</html>", ""])


def is_report(path: Path) -> bool:
    """Whether the file ``path`` is a page this module wrote (it carries the generator)."""
    try:
        with open(path, "rb") as fh:
            return _META.encode() in fh.read(4096)
    except OSError:
        return False


def link(href: str, text: str) -> str:
    """A relative link (the path percent-encoded, the text escaped)."""
    return f'<a href="{escape(quote(href))}">{escape(text)}</a>'


def value(v) -> str:
    """A cell's text: numbers to four significant digits, None as a dash."""
    if isinstance(v, Number):
        return str(v)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _cell(cell, is_html: bool) -> str:
    text = cell if is_html else escape(value(cell))
    number = isinstance(cell, Number) or (isinstance(cell, int | float)
                                          and not isinstance(cell, bool))
    return f'<td class="num">{text}</td>' if number else f"<td>{text}</td>"


def table(header: Sequence[str], rows: Iterable[Sequence], html_columns: Sequence[int] = (),
          foot: Iterable[Sequence] = ()) -> str:
    """The one table of every page: ``header`` (its units in it, ``figures.quantities.
    heading``), ``rows`` and ``foot`` rows (a summary: means over seeds) beneath a rule. The
    cells of ``html_columns`` are HTML already (links, badges); every other is escaped, numbers
    (and ``Number`` texts) right-aligned. In a box that scrolls sideways by itself, so that no
    page is wider than the window."""
    out = ['<div class="table"><table>',
           "<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in header) + "</tr></thead>",
           "<tbody>"]
    out += ["<tr>" + "".join(_cell(c, k in html_columns) for k, c in enumerate(row)) + "</tr>"
            for row in rows]
    out.append("</tbody>")
    foot = ["<tr>" + "".join(_cell(c, k in html_columns) for k, c in enumerate(row)) + "</tr>"
            for row in foot]
    if foot:
        out += ["<tfoot>", *foot, "</tfoot>"]
    out.append("</table></div>")
    return "\n".join(out)


def pairs(items: Iterable[tuple[str, object]]) -> str:
    """Names and values in a compact grid (a run's metrics: ``figures.quantities.heading``
    and ``shown``)."""
    cells = "".join(f"<div><span>{escape(str(k))}</span><span>{escape(value(v))}</span></div>"
                    for k, v in items)
    return f'<div class="metrics">{cells}</div>'


def figure(src: str, caption: str, alt: str | None = None) -> str:
    """A figure from a file beside the page (``src``, relative)."""
    return (f'<figure><img src="{escape(quote(src))}" alt="{escape(alt or caption)}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def embedded_figure(fig, caption: str) -> str:
    """A matplotlib figure drawn into the page as an SVG data URI (no file beside it)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="svg")
    data = base64.b64encode(buffer.getvalue()).decode("ascii")
    return (f'<figure><img src="data:image/svg+xml;base64,{data}" alt="{escape(caption)}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def file_links(directory: Path, names: Iterable[str]) -> str:
    """A list of links to the files ``names`` of ``directory`` with their sizes."""
    items = []
    for name in names:
        size = (directory / name).stat().st_size
        items.append(f"<li>{link(name, name)} <span class=muted>({size:,} bytes)</span></li>")
    return "<ul>" + "".join(items) + "</ul>"
