"""The project stands on its own: what its code cites is in the repository.

- No file of ``robots/``, ``testbed/``, ``tests/`` or ``benchmarks/`` cites the issue tracker
  ("issue 6", "issue-6", "issue: ...", "the issue's"), the paper notes or the design and style
  notes that lived outside the repository; they cite the ``docs/`` pages instead.
- Every ``docs/<page>.md`` cited there (or by another docs page) exists, and every section it is
  cited with (``docs/design.md "Settings"``) is a heading of that page, or the start of one.
- Every paper reading cited by number (P1 ... P10) is a section of docs/paper-readings.md.

Each failure names file:line and the citation.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SOURCES = ("robots", "testbed", "tests", "benchmarks")
SUFFIXES = {".py", ".toml", ".md", ".txt", ".cfg", ".ini"}
SELF = Path(__file__).resolve()
"""This file names the forbidden citations in its patterns, so it is not searched for them."""

OUTSIDE = re.compile(
    r"\b[Ii]ssues?(?:[\s#-]*\d|:|'s\b)"  # the issue tracker
    r"|PAPER[-_ ]NOTES"  # the paper notes
    r"|(?<![\w/])(?:DESIGN|STYLE)\.md"  # the design and style notes (docs/design.md is ours)
    r"|\.\./shared|/work/shared"
)
PAGE = re.compile(r"docs/([\w-]+)\.md")
SECTION = re.compile(r'docs/([\w-]+)\.md,?\s*(?:P\d+(?:-P?\d+)?(?:,\s*|\s+))*"([A-Za-z][^"]*)"')
READING = re.compile(r"\bP(\d+)\b")
HEADING = re.compile(r"^#+\s+(.+?)\s*$", re.MULTILINE)
READING_HEADING = re.compile(r"^#+\s+P(\d+)\.", re.MULTILINE)


def _files(roots: tuple[str, ...]) -> list[Path]:
    found = []
    for root in roots:
        for path in sorted((ROOT / root).rglob("*")):
            if path.suffix in SUFFIXES and "__pycache__" not in path.parts and path.is_file():
                found.append(path)
    return found


def _where(path: Path, text: str, offset: int) -> str:
    return f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, offset) + 1}"


def _flat(text: str) -> tuple[str, list[int]]:
    """``text`` with every run of whitespace (and of comment or docstring continuation marks
    between lines) made one space, and each flat character's offset in ``text``, so that a
    citation broken over lines is found whole and still reported at its own line."""
    flat, offsets = [], []
    for match in re.finditer(r"(\s*\n\s*(?:#\s*)?|\s+)|(.)", text, re.DOTALL):
        flat.append(" " if match.group(1) is not None else match.group(2))
        offsets.append(match.start())
    return "".join(flat), offsets


def _plain(heading: str) -> str:
    return heading.replace("`", "").strip().lower()


def test_no_citation_points_outside_the_repository():
    found = []
    for path in _files(SOURCES):
        if path.resolve() == SELF:
            continue
        text = path.read_text()
        found += [f"{_where(path, text, m.start())}: {m.group(0)!r}"
                  for m in OUTSIDE.finditer(text)]
    assert not found, "cite the docs/ pages instead:\n" + "\n".join(found)


def test_every_cited_docs_page_and_section_exists():
    headings = {p.stem: [_plain(h) for h in HEADING.findall(p.read_text())]
                for p in DOCS.glob("*.md")}
    missing = []
    for path in _files(SOURCES) + sorted(DOCS.glob("*.md")):
        text = path.read_text()
        for m in PAGE.finditer(text):
            if m.group(1) not in headings:
                missing.append(f"{_where(path, text, m.start())}: {m.group(0)} does not exist")
        flat, offsets = _flat(text)
        for m in SECTION.finditer(flat):
            page, section = m.group(1), _plain(m.group(2))
            if page in headings and not any(h.startswith(section) for h in headings[page]):
                missing.append(f"{_where(path, text, offsets[m.start()])}: docs/{page}.md has no "
                               f"section {m.group(2)!r}")
    assert not missing, "\n".join(missing)


def test_every_cited_paper_reading_exists():
    readings = set(READING_HEADING.findall((DOCS / "paper-readings.md").read_text()))
    assert readings == {str(k) for k in range(1, 11)}, f"expected P1 ... P10: {sorted(readings)}"
    unknown = []
    for path in _files(SOURCES):
        text = path.read_text()
        unknown += [f"{_where(path, text, m.start())}: {m.group(0)}"
                    for m in READING.finditer(text) if m.group(1) not in readings]
    assert not unknown, "not in docs/paper-readings.md:\n" + "\n".join(unknown)
