"""The report pages in a real browser (docs/design.md "Reports"): the system's Chromium,
headless, driven by Playwright, loads a run's page and a sweep's index page served from their
folders on localhost; no console error, every image decodes, and the video becomes playable.

The browser is the system's Chromium, ``/usr/bin/chromium`` (or ``LCS_CHROMIUM``): ``make test``
installs Debian's package where it can (root and apt-get); elsewhere these tests skip with one
line that says how to get it. ``LCS_REPORT_SCREENSHOT=docs/figures/report.png`` also saves the
run page as the test browser shows it (the README's screenshot).
"""

from __future__ import annotations

import functools
import os
import tempfile
import threading
from contextlib import contextmanager
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from testbed.cli import main

CHROMIUM = Path(os.environ.get("LCS_CHROMIUM", "/usr/bin/chromium"))
NO_BROWSER = (f"no Chromium at {CHROMIUM}: the report's browser tests need the system's Chromium "
              "(as root: apt-get install chromium; `make test` installs it where it can)")
pytestmark = pytest.mark.skipif(not CHROMIUM.is_file(), reason=NO_BROWSER)
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SCREENSHOT = "LCS_REPORT_SCREENSHOT"
SWEEP = """name = "tiny"
seeds = [0, 1]
metrics = ["straddle_fraction", "c_error_mean_dmin"]
save_runs = true
scenario = "star"
set = ["duration=5"]
[grid]
"strategy.d_min" = [0.25, 0.3]
"""


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@contextmanager
def _served(directory: Path):
    """``http://127.0.0.1:PORT/`` serving ``directory`` from a thread."""
    server = ThreadingHTTPServer(("127.0.0.1", 0),
                                 functools.partial(_Quiet, directory=str(directory)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


@contextmanager
def _browser():
    """A fresh headless Chromium (an empty profile), one page, its console errors collected."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), headless=True, args=FLAGS,
            viewport={"width": 1100, "height": 1400})
        try:
            page = context.new_page()
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("requestfailed", lambda r: errors.append(f"failed: {r.url}"))
            yield page, errors
        finally:
            context.close()


def _images(page) -> list[dict]:
    return page.evaluate("""() => Array.from(document.images, i => ({
        src: i.getAttribute('src').slice(0, 60), complete: i.complete, width: i.naturalWidth}))""")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "run"
    assert main(["run", "star", "--set", "duration=20", "--out", str(out), "--quiet",
                 "--video"]) == 0
    return out


def _no_sideways_scroll(page) -> None:
    """The page is no wider than a 1400 px window (wide tables scroll in their own box)."""
    page.set_viewport_size({"width": 1400, "height": 1000})
    assert page.evaluate("document.documentElement.scrollWidth") <= 1400


def _provenance(page) -> dict[str, str]:
    return page.evaluate("""() => Object.fromEntries(Array.from(
        document.querySelectorAll('#provenance dt'), dt => [dt.textContent,
        dt.nextElementSibling.textContent]))""")


def test_a_run_page_loads_its_images_and_plays_its_video(run_dir):
    with _browser() as (page, errors), _served(run_dir) as url:
        page.goto(url + "report.html", wait_until="load")
        images = _images(page)
        # the fault timeline and trajectories.png (the error over time is interactive)
        assert len(images) == 2
        assert all(i["complete"] and i["width"] > 0 for i in images), images
        # Debian's Chromium decodes H.264 (through its ffmpeg), so no WebM copy is needed
        assert page.evaluate("""() => document.querySelector('video')
            .canPlayType('video/mp4; codecs="avc1.42E01E"')""") == "probably"
        page.wait_for_function("document.querySelector('video').readyState >= 3",
                               timeout=30_000)
        video = page.evaluate("""() => { const v = document.querySelector('video');
            return {state: v.readyState, duration: v.duration, error: v.error && v.error.code,
                    width: v.videoWidth}; }""")
        assert video["error"] is None and video["width"] > 0
        assert video["duration"] == pytest.approx(20.0, abs=0.2)
        assert page.title() == "star (paper, seed 0)"
        assert errors == []
        if os.environ.get(SCREENSHOT):
            page.set_viewport_size({"width": 1400, "height": 1800})
            page.wait_for_timeout(500)  # Bokeh lays its plots out again for the width
            page.screenshot(path=os.environ[SCREENSHOT])


def test_a_run_page_has_its_provenance_tables_with_units_and_interactive_plots(run_dir):
    with _browser() as (page, errors), _served(run_dir) as url:
        page.goto(url + "report.html", wait_until="load")
        found = _provenance(page)
        assert found["command"] == (f"testbed run star --set duration=20 --out {run_dir} "
                                    "--quiet --video")
        assert found["testbed"].startswith("lcs-testbed ")
        assert found["python"].startswith("CPython 3.") and "cores" in found["machine"]
        assert "numpy" in found["packages"]
        headings = page.evaluate("""() => Array.from(document.querySelectorAll('.metrics span'),
            s => s.textContent)""")
        assert "C error, mean (m)" in headings and "straddle (%)" in headings
        # Bokeh draws both plots (canvases) and answers a hover over the error plot
        page.wait_for_function("document.querySelectorAll('.bk-Figure, .bk-Canvas').length >= 2"
                               " || window.Bokeh && Bokeh.documents.length > 0",
                               timeout=30_000)
        plots = page.evaluate("""() => Bokeh.documents[0].roots().map(r => r.type)""")
        assert plots.count("Figure") == 2, plots
        box = page.locator(".plot").first.bounding_box()
        assert box["width"] > 600 and box["height"] > 250
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.wheel(0, -200)  # a zoom by the wheel raises nothing
        _no_sideways_scroll(page)
        assert errors == []


def test_a_sweep_index_links_every_run_page(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(SWEEP)
    out = tmp_path / "sweep"
    assert main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--quiet"]) == 0
    with _browser() as (page, errors), _served(out) as url:
        page.goto(url + "report.html", wait_until="load")
        images = _images(page)
        assert len(images) == 1  # sweep-strategy_d_min.png
        assert all(i["complete"] and i["width"] > 0 for i in images), images
        assert page.title() == "sweep tiny"
        assert _provenance(page)["command"] == (f"testbed sweep {spec} --workers 1 --out {out} "
                                                "--quiet")
        summary = page.locator("h2:text('Summary') + p + div.table table")
        assert summary.locator("th").all_text_contents()[:5] == [
            "block", "d_min (m)", "seeds", "verdicts", "straddle (%)"]
        _no_sideways_scroll(page)
        links = page.evaluate("""() => Array.from(document.querySelectorAll('a'),
            a => a.getAttribute('href')).filter(h => h.endsWith('/report.html'))""")
        assert len(links) == 4
        page.goto(url + links[0], wait_until="load")
        assert all(i["complete"] and i["width"] > 0 for i in _images(page))
        page.click("text=up: the whole set")
        page.wait_for_url(url + "report.html")
        assert errors == []
