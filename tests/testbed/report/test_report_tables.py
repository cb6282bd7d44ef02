"""The tables of every report page (docs/design.md "Reports"): HTML tables with numbers rounded,
units in the headings and names a person reads; the testbed's markdown (report.md, table.md)
rendered through the same table."""

from html.parser import HTMLParser

import pytest

from testbed.figures.quantities import heading, quantity_name, shown
from testbed.figures.style import Units
from testbed.report.markdown import markdown_html

METRES, PAPER = Units("m", "s"), Units("", "")


@pytest.mark.parametrize(("key", "units", "expected"), [
    ("straddle_fraction", METRES, "straddle (%)"),
    ("c_error_mean", METRES, "C error, mean (m)"),
    ("c_error_mean_dmin", METRES, "C error, mean (d_min)"),
    ("c_error_p95", PAPER, "C error, p95 (paper units)"),
    ("first_straddle_loss_t", METRES, "first loss t (s)"),
    ("arc_speed", METRES, "speed along the boundary (m/s)"),
    ("wall_seconds", PAPER, "wall time (s)"),
    ("strategy.d_min", METRES, "d_min (m)"),
    ("seed", METRES, "seed"),
])
def test_a_heading_is_a_name_and_its_unit(key, units, expected):
    assert heading(key, units) == expected


def test_every_metric_of_a_run_has_a_name_in_words():
    metrics = ["c_error_max_dmin", "estimate_error_mean", "map_good_fraction", "map_rate"]
    assert [quantity_name(m) for m in metrics] == [
        "C error, max", "estimate error, mean", "map within tolerance", "map growth"]


@pytest.mark.parametrize(("key", "cell", "expected"), [
    ("c_error_mean", "0.18426924250000223", "0.1843"),
    ("first_straddle_loss_t", "38.300000000000004", "38.3"),
    ("straddle_fraction", "0.98426924250000223", "98.4"),
    ("straddle_fraction", 1.0, "100.0"),
    ("seed", 3, "3"),
    ("c_error_mean", "", "–"),
    ("c_error_mean", None, "–"),
    ("status", "completed", "completed"),
])
def test_a_cell_is_rounded_as_its_heading_says(key, cell, expected):
    assert shown(key, cell) == expected


class _Cells(HTMLParser):
    """The text of every th and td of a page, and the class of every td."""

    def __init__(self):
        super().__init__()
        self.th, self.td, self.classes, self._in = [], [], [], None

    def handle_starttag(self, tag, attrs):
        if tag in ("th", "td"):
            self._in = tag
            getattr(self, tag).append("")
            if tag == "td":
                self.classes.append(dict(attrs).get("class"))

    def handle_endtag(self, tag):
        if tag in ("th", "td"):
            self._in = None

    def handle_data(self, data):
        if self._in:
            getattr(self, self._in)[-1] += data


REPORT = """# Reproduction

Errors are C's distance to the true boundary; `strategy.name` <b>.

| scenario | reading | verdict | straddle | first loss t |
|---|---|---|---|---|
| saddle | literal | lost 5, holds 5 | 76.1% ± 5.6% | 22.84 ± 1.7 (5 of 10) |
| star | literal | **holds** | 100.0% | never |

- a list item
"""


def test_the_testbeds_markdown_is_an_html_table_not_raw_text():
    html = markdown_html(REPORT)
    assert "|---|" not in html and "| saddle |" not in html
    assert "<h2>Reproduction</h2>" in html
    assert "<code>strategy.name</code> &lt;b&gt;." in html, "escaped, code kept"
    cells = _Cells()
    cells.feed(html)
    assert cells.th == ["scenario", "reading", "verdict", "straddle", "first loss t"]
    assert cells.td[:5] == ["saddle", "literal", "lost 5, holds 5", "76.1% ± 5.6%",
                            "22.84 ± 1.7 (5 of 10)"]
    assert cells.classes[3:5] == ["num", "num"], "numbers with their intervals right-aligned"
    marked = _Cells()
    marked.feed(markdown_html("| a | b | c |\n|---|---|---|\n| x | 100.0% / 0.17 ^ | "
                              "49.6% / 0.62 ! ^ |\n"))
    assert marked.classes[1:] == ["num", "num"], "compare's cells with their marks too"
    assert cells.classes[:3] == [None, None, None]
    assert "<td><strong>holds</strong></td>" in html
    assert "<ul><li>a list item</li></ul>" in html


def test_a_csv_heading_carries_its_unit_and_reads_back_to_its_key(tmp_path):
    from testbed.figures.quantities import MIXED, common_units, csv_heading, read_rows

    assert csv_heading("c_error_mean", METRES) == "c_error_mean [m]"
    assert csv_heading("c_error_mean_dmin", PAPER) == "c_error_mean_dmin [d_min]"
    assert csv_heading("arc_speed", PAPER) == "arc_speed [paper units]"
    assert csv_heading("straddle_mean", METRES) == "straddle_mean [fraction]"
    assert csv_heading("first_straddle_loss_t", METRES) == "first_straddle_loss_t [s]"
    assert csv_heading("seed", METRES) == "seed"
    # a set of runs in metres and in the paper's units says both
    assert common_units([METRES, PAPER, METRES]) is MIXED
    assert csv_heading("error_mean", MIXED) == "error_mean [m or paper units]"
    assert csv_heading("arc_speed", MIXED) == "arc_speed [m/s or paper units]"
    assert common_units([PAPER, PAPER]) == PAPER
    path = tmp_path / "t.csv"
    path.write_text("point_id,c_error_mean [m],seed\na,0.5,3\n")
    assert read_rows(path) == [{"point_id": "a", "c_error_mean": "0.5", "seed": "3"}]
