"""Run every benchmark and write what it printed into docs/performance.md, section "The benchmarks,
as last run", with the command, the commit, the machine and the load it ran at: ``make bench``.

Only that section is rewritten (between its two marker lines), atomically; the page's other
sections are the history of the figures, each with the commit it was measured at. A benchmark that
fails stops the page unwritten, with its output on stderr.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "performance.md"
BEGIN = "<!-- begin: written by benchmarks/write_page.py; make bench writes it again -->"
END = "<!-- end: written by benchmarks/write_page.py -->"


def benchmarks() -> list[Path]:
    """Every benchmark script but this one, by name."""
    return sorted(p for p in (ROOT / "benchmarks").glob("*.py")
                  if p.name not in ("__init__.py", Path(__file__).name))


def _git(*args: str) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else "unknown"


def machine() -> str:
    """The CPU model, its cores, Python and numpy: what the figures were measured on."""
    import numpy as np

    from testbed.run.recorder import cpu_model

    return (f"{cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {np.__version__}")


def run(script: Path) -> tuple[str, float, tuple[float, float, float]]:
    """``script``'s standard output, its wall time and the load average after it."""
    started = time.perf_counter()
    done = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True,
                          text=True)
    if done.returncode:
        sys.stderr.write(done.stdout + done.stderr)
        raise SystemExit(f"{script.relative_to(ROOT)} failed (exit {done.returncode}): "
                         "docs/performance.md is left as it was")
    return done.stdout.rstrip(), time.perf_counter() - started, os.getloadavg()


def section(results: list[tuple[Path, str, float, tuple[float, float, float]]]) -> str:
    """The generated section: one block per benchmark, its command and what it printed."""
    dirty = " (with uncommitted changes)" if _git("status", "--porcelain") else ""
    lines = [BEGIN, "", "## The benchmarks, as last run", "",
             f"`make bench` at commit {_git('rev-parse', '--short', 'HEAD')}{dirty}, "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, on {machine()}. Each "
             "block is what its command printed, with its wall time and the load average after "
             "it (the machine may have been shared).", ""]
    for script, text, seconds, load in results:
        name = script.relative_to(ROOT)
        lines += [f"### {name}", "",
                  f"`.venv/bin/python {name}`: {seconds:.0f} s, load average "
                  f"{load[0]:.1f}", "", "```", text, "```", ""]
    return "\n".join([*lines, END])


def write(text: str) -> None:
    """Put ``text`` between the page's markers (or before its first section), atomically."""
    page = PAGE.read_text()
    if BEGIN in page and END in page:
        head, rest = page.split(BEGIN, 1)
        page = head + text + rest.split(END, 1)[1]
    else:
        first = page.index("\n## ")
        page = page[:first + 1] + text + "\n\n" + page[first + 1:]
    tmp = PAGE.with_suffix(".md.tmp")
    tmp.write_text(page)
    os.replace(tmp, PAGE)


def main() -> None:
    results = []
    for script in benchmarks():
        print(f"running {script.relative_to(ROOT)}", file=sys.stderr, flush=True)
        results.append((script, *run(script)))
    write(section(results))
    print(f"wrote {PAGE.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    main()
