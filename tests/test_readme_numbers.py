"""The README's numbers come from commands and hold within the intervals they are printed with
(docs/paper-readings.md "The reproduction over seeds"): a fast subset of its tables is made again
here and compared cell by cell, a number within its printed half-width plus half its last digit,
every word equal."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from testbed.studies.intervals import last_digit
from testbed.studies.reproduce import TABLE_SEEDS, report, run_readings

README = Path(__file__).resolve().parents[1] / "README.md"
REPRODUCE_HEADER = "| scenario | reading | verdict | J_t |"
SUBSET = ("sine", "star-strong", "saddle")
"""A clean boundary, the case whose numbers round-off moves, and the knife-edge saddle."""

NUMBER = re.compile(r"^(-?[\d.]+(?:e[-+]?\d+)?)(%?)(?: ± ([\d.]+(?:e[-+]?\d+)?)%?)?"
                    r"(?: \((\d+) of (\d+)\))?$")


def table(text: str, header: str) -> dict[tuple[str, str], list[str]]:
    """The rows of the markdown table under the line starting with ``header``, keyed by their
    first two cells."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header))
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0], cells[1]] = cells[2:]
    return rows


def holds(printed: str, made: str) -> bool:
    """Whether the cell ``made`` now lies within the interval the README's cell ``printed``
    states: numbers within its half-width plus half its last digit, words equal."""
    a, b = NUMBER.match(printed), NUMBER.match(made)
    if not (a and b):
        return printed == made
    value, half = float(a[1]), float(a[3] or 0.0)
    return (a[2] == b[2] and a.groups()[3:] == b.groups()[3:]
            and abs(float(b[1]) - value) <= half + last_digit(a[1]) / 2 + 1e-12)


@pytest.mark.parametrize(("printed", "made", "within"), [
    ("0.0349 ± 0.011", "0.0300 ± 0.01", True),
    ("0.0349 ± 0.011", "0.0470", False),
    ("100.0%", "99.96%", True),
    ("100.0%", "99.9%", False),
    ("38.30 (3 of 5)", "38.30 (4 of 5)", False),
    ("holds", "lost 3, holds 2", False),
])
def test_a_cell_holds_within_its_printed_interval(printed, made, within):
    assert holds(printed, made) is within


def test_the_reproduction_table_holds_within_its_intervals(tmp_path):
    printed = table(README.read_text(), REPRODUCE_HEADER)
    made = table(report(run_readings(tmp_path, SUBSET, seeds=range(TABLE_SEEDS))),
                 REPRODUCE_HEADER)
    assert set(made) <= set(printed), "every scenario and reading of the subset is printed"
    outside = {key: (printed[key][i], cell) for key, cells in made.items()
               for i, cell in enumerate(cells) if not holds(printed[key][i], cell)}
    assert outside == {}
