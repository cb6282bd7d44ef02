"""report.html (docs/design.md "Reports"): written by every run unless --no-report, escaped,
self-contained or relatively linked, replacing only a report the testbed wrote; the pages in
a browser are tested in test_report_browser.py."""

import json
import re
from html.parser import HTMLParser
from urllib.parse import unquote

import pytest

from testbed.cli import main
from testbed.report.html import GENERATOR, is_report


class _Links(HTMLParser):
    """Every src and href of a page."""

    def __init__(self):
        super().__init__()
        self.found = []

    def handle_starttag(self, tag, attrs):
        self.found += [v for k, v in attrs if k in ("src", "href")]


def _links(path):
    parser = _Links()
    parser.feed(path.read_text())
    return parser.found


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "run"
    assert main(["run", "star", "--set", "duration=4", "--set",
                 'description="<script>alert(1)</script> & more"', "--out", str(out),
                 "--quiet"]) == 0
    return out


def test_every_run_writes_its_report_and_escapes_what_it_shows(run_dir):
    page = (run_dir / "report.html").read_text()
    assert is_report(run_dir / "report.html") and GENERATOR in page
    assert "<script>alert(1)" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; more" in page
    assert "<span>C error, mean (m)</span>" in page and "trajectories.png" in page


def test_a_report_links_only_files_beside_it_or_data(run_dir):
    links = _links(run_dir / "report.html")
    assert "trajectories.png" in links and "summary.json" in links
    for link in links:
        if link.startswith("data:"):
            continue
        assert "://" not in link and not link.startswith("/"), link
        assert (run_dir / unquote(link)).is_file(), link
    # the drawn panel (the fault timeline) and the interactive plots, their script too, are
    # inside the page
    assert sum(link.startswith("data:image/svg+xml;base64,") for link in links) == 1
    page = (run_dir / "report.html").read_text()
    assert "/* BEGIN bokeh.min.js */" in page and "<script src" not in page


def test_no_report_writes_none(tmp_path):
    assert main(["run", "star", "--set", "duration=1", "--out", str(tmp_path / "r"), "--quiet",
                 "--no-report"]) == 0
    assert not (tmp_path / "r" / "report.html").exists()
    assert main(["report", str(tmp_path / "r"), "--quiet"]) == 0
    assert is_report(tmp_path / "r" / "report.html")


def test_a_report_replaces_only_its_own_page(run_dir, capsys):
    before = (run_dir / "report.html").stat().st_mtime_ns
    assert main(["report", str(run_dir), "--quiet"]) == 0
    assert (run_dir / "report.html").stat().st_mtime_ns >= before
    (run_dir / "report.html").write_text("<p>my notes</p>")
    capsys.readouterr()
    assert main(["report", str(run_dir), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a report the testbed wrote" in err
    assert (run_dir / "report.html").read_text() == "<p>my notes</p>"
    assert not list(run_dir.glob(".report*"))
    (run_dir / "report.html").unlink()
    assert main(["report", str(run_dir), "--quiet"]) == 0


def test_report_refuses_what_is_not_a_result(tmp_path, capsys):
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "not a run, sweep, compare or study directory" in capsys.readouterr().err
    assert not (tmp_path / "report.html").exists()


def test_a_set_page_links_each_run_page(run_dir, tmp_path):
    # a folder of runs (as a reproduction holds them) gets an index and a page per run
    for name in ("a", "b"):
        assert main(["run", "star", "--set", "duration=1", "--seed", "3", "--out",
                     str(tmp_path / "set" / name), "--quiet", "--no-report"]) == 0
    assert main(["report", str(tmp_path / "set"), "--quiet"]) == 0
    links = _links(tmp_path / "set" / "report.html")
    assert [lk for lk in links if lk.endswith("report.html")] == ["a/report.html",
                                                                   "b/report.html"]
    assert "../report.html" in _links(tmp_path / "set" / "a" / "report.html")


def test_a_sweep_on_dask_prints_its_dashboard_address(tmp_path, capsys):
    spec = tmp_path / "two.toml"
    spec.write_text('name = "two"\nseeds = [0, 1]\nmetrics = ["straddle_fraction"]\n'
                    'scenario = "star"\nset = ["duration=1"]\n[grid]\n"strategy.d_min" = [0.3]\n')
    assert main(["sweep", str(spec), "--workers", "2", "--out", str(tmp_path / "s"),
                 "--quiet"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"^Dask dashboard: http://127\.0\.0\.1:\d+/status$", err, re.M), err
    assert is_report(tmp_path / "s" / "report.html")
    # titled by its spec's name; its two runs counted though it kept no run directory
    page = (tmp_path / "s" / "report.html").read_text()
    assert "<title>sweep two</title>" in page
    assert "2 runs (sweep); their run directories were not kept" in page
    assert "<th>d_min (m)</th><th>seeds</th><th>verdicts</th><th>straddle (%)</th>" in page
    assert re.search(r"<td>star</td><td class=\"num\">0.3</td><td class=\"num\">2</td>"
                     r"<td>holds</td>"
                     r"<td class=\"num\">100.0</td>", page), "one row per point, its seeds' mean"


def test_a_comparison_index_links_every_run_and_shows_its_tables(tmp_path):
    from testbed.report import write_report
    from testbed.studies.compare import compare
    from tests.testbed.studies.test_compare import TINY

    out = tmp_path / "c"
    compare(["paper"], TINY, (0, 1), out, workers=1)
    write_report(out)
    page = (out / "report.html").read_text()
    assert "<title>comparison on suite tiny</title>" in page
    links = [lk for lk in _links(out / "report.html") if lk.endswith("/report.html")]
    assert links == [f"runs/paper/{case.label}-seed{seed}/report.html"
                     for case in TINY.cases for seed in (0, 1)]
    assert all((out / link).is_file() for link in links)
    # its summary, table.md, as HTML tables; the CSV tables are linked, not dumped
    assert "<h2>Summary</h2>" in page and "<h2>table.csv</h2>" not in page
    assert "|---|" not in page and "<th>case</th><th>paper</th>" in page
    assert "<th>C err mean (d_min)</th>" in page and "<th>C err mean (m)</th>" in page
    assert 'href="table.csv"' in page and 'href="results.csv"' in page
    assert 'src="trajectories.png"' in page


LOST = ("star-strong", "--set", "duration=39")
"""star-strong (a = 0.1) loses the straddle at t = 38.3 (docs/paper-readings.md "What the literal
tracker can and cannot do"): 39 s of it is a run that completes and does not hold."""


def _badges(page: str) -> list[tuple[str, str]]:
    """(kind, text) of every verdict badge of a page."""
    return re.findall(r'<span class="verdict (\w+)">([^<]*)</span>', page)


@pytest.fixture(scope="module")
def lost_seeds(tmp_path_factory):
    """Two seeds of a run that completes and loses its straddle, each with its page, and the
    batch's index page."""
    out = tmp_path_factory.mktemp("lost") / "seeds"
    assert main(["run", *LOST, "--seeds", "2", "--out", str(out), "--quiet"]) == 0
    return out


def test_a_run_that_loses_its_straddle_is_lost_in_its_summary_first(lost_seeds):
    summary = json.loads((lost_seeds / "seed0" / "summary.json").read_text())
    assert list(summary)[0] == "verdict", "the verdict leads"
    assert summary["verdict"] == {"held": False, "label": "lost at t = 38.30",
                                  "lost_at_t": summary["metrics"]["first_straddle_loss_t"],
                                  "straddle_fraction": summary["metrics"]["straddle_fraction"]}
    assert summary["verdict"]["lost_at_t"] == pytest.approx(38.3)
    assert summary["status"] == "completed", "the status says only that it ran to its end"


def test_a_lost_run_page_badges_it_lost_with_the_time_not_a_green_completed(lost_seeds):
    page = (lost_seeds / "seed0" / "report.html").read_text()
    assert _badges(page) == [("lost", "lost at t = 38.30")]
    assert '<span class="status">completed</span>' in page, "the status beside, uncoloured"
    assert not re.search(r'class="[^"]*\bcompleted\b', page), "no badge coloured by status"


def test_a_run_that_holds_is_badged_holds(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["verdict"]["held"] is True and summary["verdict"]["label"] == "holds"
    assert _badges((run_dir / "report.html").read_text()) == [("held", "holds")]


def test_a_seeds_index_has_a_verdict_column_and_a_mean_row(lost_seeds):
    page = (lost_seeds / "report.html").read_text()
    assert "<th>run</th><th>verdict</th><th>status</th>" in page
    assert _badges(page) == [("lost", "lost at t = 38.30")] * 2
    assert "<title>star-strong (paper), seeds 0, 1</title>" in page
    foot = page[page.index("<tfoot>"):page.index("</tfoot>")]
    summaries = [json.loads((lost_seeds / f"seed{k}" / "summary.json").read_text())
                 for k in (0, 1)]
    straddle = [s["metrics"]["straddle_fraction"] for s in summaries]
    assert "<td>mean ± 95%</td><td>lost</td><td>completed</td>" in foot
    assert f"{100 * sum(straddle) / 2:.1f}" in foot
    # the error over time of every seed, drawn into the page
    assert "Error over time of every seed" in page


def test_a_comparison_index_has_a_verdict_column(tmp_path):
    from testbed.report import write_report
    from testbed.studies.compare import Case, Suite, compare

    suite = Suite("lose", "a run that completes and loses",
                  (Case("star-strong-39s", "star-strong", ("duration=39.0",)),))
    out = tmp_path / "c"
    compare(["paper"], suite, (0,), out, workers=1, figures=False, progress=False)
    page = write_report(out).read_text()
    assert "<th>run</th><th>verdict</th><th>status</th>" in page
    assert _badges(page) == [("lost", "lost at t = 38.30")]


def test_a_run_that_leaves_the_domain_off_its_manifold_is_badged_red_with_the_time(tmp_path):
    # a strongly repelling star (a = 0.5) throws the team off at t = 1.3, every straddle held
    out = tmp_path / "off"
    assert main(["run", "star", "--set", "flow.a=0.5", "--set", "duration=5", "--out", str(out),
                 "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    found = summary["verdict"]
    assert found["held"] is False and found["lost_at_t"] == pytest.approx(1.3)
    assert _badges((out / "report.html").read_text()) == [("ended", "diverged at t = 1.30")]


def _summary(status, loss=None, left=None):
    faults = [] if left is None else [{"t": left, "robot": 0, "kind": "left_domain"}]
    return {"status": status, "faults": faults,
            "metrics": {"first_straddle_loss_t": loss, "straddle_fraction": 0.5}}


@pytest.mark.parametrize(("summary", "held", "label", "lost_at_t"), [
    (_summary("completed"), True, "holds", None),
    (_summary("completed", loss=38.3), False, "lost at t = 38.30", 38.3),
    (_summary("reached_edge", left=2.87), True, "holds to the edge at t = 2.87", None),
    (_summary("reached_edge", loss=1.0, left=2.87), False, "lost at t = 1.00", 1.0),
    (_summary("diverged", loss=1.24, left=3.34), False, "diverged at t = 3.34", 1.24),
])
def test_the_verdict_of_each_way_a_run_ends(summary, held, label, lost_at_t):
    from testbed.scoring.verdict import verdict

    assert verdict(summary) == {"held": held, "label": label, "lost_at_t": lost_at_t,
                                "straddle_fraction": 0.5}


def test_a_video_made_later_refreshes_the_run_page_and_keeps_its_link_up(tmp_path, capsys):
    out = tmp_path / "set"
    assert main(["run", "star", "--set", "duration=2", "--seeds", "0,1", "--out", str(out),
                 "--quiet"]) == 0
    run = out / "seed0"
    assert "<video" not in (run / "report.html").read_text()
    capsys.readouterr()
    assert main(["video", str(run), "--view", "topdown", "--quiet"]) == 0
    assert f"report: {run / 'report.html'}" in capsys.readouterr().out
    page = (run / "report.html").read_text()
    assert '<source src="video.mp4" type="video/mp4">' in page
    assert "../report.html" in _links(run / "report.html")
    # a page the testbed did not write is left as it is
    (out / "seed1" / "report.html").write_text("<p>my notes</p>")
    assert main(["video", str(out / "seed1"), "--view", "topdown", "--quiet"]) == 0
    assert (out / "seed1" / "report.html").read_text() == "<p>my notes</p>"


def test_without_bokeh_the_run_page_draws_the_error_over_time_as_a_picture(run_dir,
                                                                         monkeypatch):
    from testbed.report import interactive
    from testbed.report.run_page import run_page

    monkeypatch.setattr(interactive, "available", lambda: False)
    page = run_page(run_dir)
    assert "bokeh" not in page.lower()
    assert page.count("data:image/svg+xml;base64,") == 2, "the timeline and the error over time"
    assert page.count("<h2>Error over time</h2>") == 1
