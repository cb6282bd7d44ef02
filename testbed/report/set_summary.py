"""The summaries of a set of runs on its page (docs/design.md "Reports"): the units its runs
share, each sweep point's mean over its seeds with the 95% interval, and the mean row of a
batch of seeds (``testbed.studies.intervals``)."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from testbed.figures.quantities import (
    Number,
    common_units,
    heading,
    is_fraction,
    quantity_unit,
    shown,
)
from testbed.figures.style import Units
from testbed.report.html import table
from testbed.report.run_page import run_units
from testbed.studies.intervals import counted, half_width, interval_cell

__all__ = ["interval_number", "set_units", "sweep_summary", "verdict_word"]


def set_units(runs: Sequence[Path]) -> Units:
    """The units every run of ``runs`` is in (``figures.quantities.common_units``; metres and
    seconds for a set with no run directory: each run's page says its own)."""
    return common_units(run_units(tomllib.loads((run / "scenario.toml").read_text()))
                        for run in runs)


def verdict_word(held: bool, label: str, status: str) -> str:
    """What a run did, in a word (its verdict's ``held`` and ``label``, its ``status``): holds,
    lost, diverged, ... or error."""
    if status == "error":
        return "error"
    return "holds" if held else (label or "–").split(" at ")[0]


def _numbers(rows: Sequence[Mapping[str, str]], key: str) -> list[float]:
    values = []
    for row in rows:
        try:
            value = float(row.get(key) or "nan")
        except ValueError:
            continue
        if math.isfinite(value):
            values.append(value)
    return values


def interval_number(key: str, values: Sequence[float], units: Units) -> Number | str:
    """The mean of ``values`` with the half-width of its 95% t-interval where it shows at the
    printed digits (``intervals.interval_cell``), a fraction in % (as ``heading`` says)."""
    if not values:
        return "–"
    fraction = is_fraction(key)
    return Number(interval_cell(float(np.mean(values)), half_width(values),
                                ".1f" if fraction else ".4g", 100.0 if fraction else 1.0))


def sweep_summary(rows: Sequence[Mapping[str, str]], metrics: Sequence[str], units: Units
                  ) -> str:
    """One row per point of a sweep (its block and swept values) of its ``results.csv``
    ``rows``: its seeds, what they say (verdicts counted) and each of ``metrics`` as
    ``interval_number`` over them. The swept keys are the columns between ``block`` and
    ``seed``."""
    if not rows:
        return "<p>No run has finished yet.</p>"
    columns = list(rows[0])
    swept = columns[columns.index("block") + 1:columns.index("seed")]
    points: dict[tuple, list[Mapping[str, str]]] = {}
    for row in rows:
        points.setdefault((row["block"], *(row[k] for k in swept)), []).append(row)
    header = ["block", *(heading(k, units) if quantity_unit(k, units) else k for k in swept),
              "seeds", "verdicts", *(heading(m, units) for m in metrics)]
    body = []
    for key, group in points.items():
        done = [r for r in group if r["status"] != "error"]
        body.append([key[0], *(shown(k, v) for k, v in zip(swept, key[1:], strict=True)),
                     len(group),
                     counted([verdict_word(r["held"] == "True", r["verdict"], r["status"])
                              for r in group]),
                     *(interval_number(m, _numbers(done, m), units) for m in metrics)])
    return table(header, body)
