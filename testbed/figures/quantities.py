"""What each metric and results column measures: its unit in a scenario's units and the name a
person reads, for axis labels, table headings and CSV headers (docs/design.md "Reports")."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from pathlib import Path

from testbed.figures.style import Units

__all__ = ["MIXED", "Number", "common_units", "csv_heading", "csv_key", "heading", "is_fraction",
           "quantity_name", "quantity_unit", "read_rows", "shown"]

MIXED = Units("m or paper units", "s or paper units")
"""The units of a set of runs in different units (the gyres in the paper's, the others in
metres and seconds): each run's own files say which."""
_MIXED_UNITS = {"length": MIXED.length, "time": MIXED.time, "length/time": "m/s or paper units"}

_UNITLESS = {"fraction": ("_fraction", "radio.drop", "radio.burst_", "straddle_mean",
                          "straddle_min", "straddle_ci"),
             "d_min": ("_dmin",), "robots": ("strategy.robots",)}
_DIMENSIONS = {
    "time": ("first_straddle_loss_t", "duration", "radio_age", "radio.latency", "radio.jitter",
             "radio.message_period", "radio.hold_after", "control_period", "simulated_seconds",
             "scheduled_seconds", "first_loss", "earliest_end", "earliest_out"),
    "length/time": ("arc_speed", "map_rate", "top_speed"),
    "length": ("error", "map_length", "map_span", "d_min", "d_max", "lookahead", "spacing",
               "radio.range"),
}
"""What each metric or swept key measures, by a piece of its name, first match wins."""
_WALL = {"wall_seconds": "s", "step_us": "us"}
"""Quantities of the machine, not of the flow: always in seconds (microseconds)."""

_NAMES = {
    "straddle_fraction": "straddle", "straddle_mean": "straddle, mean",
    "straddle_min": "straddle, min", "straddle_ci": "straddle, ± 95%",
    "valid_fraction": "valid samples", "active_fraction": "active (U_A)",
    "saturation_fraction": "saturated", "map_good_fraction": "map within tolerance",
    "c_error_mean": "C error, mean", "c_error_p95": "C error, p95", "c_error_max": "C error, max",
    "error_mean": "C error, mean", "error_p95": "C error, p95",
    "error_dmin_ci": "C error, ± 95%", "estimate_error_mean": "estimate error, mean",
    "first_straddle_loss_t": "first loss t", "first_loss": "first loss t",
    "arc_speed": "speed along the boundary", "duration": "scored time",
    "map_length": "map length", "map_rate": "map growth", "map_error_mean": "map error, mean",
    "map_error_p95": "map error, p95", "map_span_mean": "map span, mean",
    "simulated_seconds": "simulated time", "scheduled_seconds": "scheduled time",
    "wall_seconds": "wall time", "step_us": "per step", "lost_runs": "lost (runs)",
    "ended_early": "ended early", "earliest_end": "earliest end", "strategy.d_min": "d_min",
    "followed_out": "followed out", "earliest_out": "earliest out",
    "strategy.robots": "robots",
}
"""The name a person reads for a key whose own is not plain words."""


def quantity_unit(key: str, units: Units) -> str:
    """The unit of the metric or scenario key ``key`` in ``units`` ("" if it has none known):
    "fraction", "d_min", "robots", or a length, time or speed unit."""
    if key in _WALL:
        return _WALL[key]
    for unit, pieces in _UNITLESS.items():
        if any(piece in key for piece in pieces):
            return unit
    for dimension, pieces in _DIMENSIONS.items():
        if any(piece in key for piece in pieces):
            if units == MIXED:
                return _MIXED_UNITS[dimension]
            if not units.length:
                return "paper units"
            return dimension.replace("length", units.length).replace("time", units.time)
    return ""


def is_fraction(key: str) -> bool:
    """Whether ``key`` is a fraction (shown in %)."""
    return quantity_unit(key, Units("", "")) == "fraction"


def quantity_name(key: str) -> str:
    """The name of ``key`` a person reads: "C error, mean" for ``c_error_mean``, the same
    name for its ``_dmin`` twin (its unit says d_min), a dotted key's last part in words."""
    base = key[:-len("_dmin")] if key.endswith("_dmin") else key
    base = base.replace("_dmin_", "_")
    if base in _NAMES:
        return _NAMES[base]
    return base.rpartition(".")[2].replace("_", " ")


def heading(key: str, units: Units) -> str:
    """A table heading: the name and the unit, a fraction in %: "C error, mean (m)",
    "straddle (%)", "C error, mean (d_min)"."""
    unit = "%" if is_fraction(key) else quantity_unit(key, units)
    return f"{quantity_name(key)} ({unit})" if unit else quantity_name(key)


class Number(str):
    """A number as a table shows it (``shown``): right-aligned, in tabular figures."""


def shown(key: str, value):
    """``value`` of ``key`` as a table shows it: a fraction in % to one decimal, another number
    to four significant digits, a numeric string read first (a CSV cell); other values as
    they are, None and NaN as a dash."""
    if isinstance(value, str):
        try:
            value = float(value) if value.strip() else None
        except ValueError:
            return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, bool):
        return str(value).lower()
    if is_fraction(key):
        return Number(f"{100 * value:.1f}")
    if isinstance(value, int) or float(value).is_integer() and abs(value) < 1e6:
        return Number(f"{value:g}")
    return Number(f"{value:.4g}")


def common_units(found: Iterable[Units]) -> Units:
    """The units all of ``found`` share, ``MIXED`` when they differ (metres and seconds for
    none)."""
    distinct = set(found)
    return distinct.pop() if len(distinct) == 1 else MIXED if distinct else Units("m", "s")


def csv_heading(key: str, units: Units) -> str:
    """A CSV column's heading: the key with its unit in brackets (``c_error_mean [m]``,
    ``straddle_fraction [fraction]``), the key alone where it has none (``seed``)."""
    unit = quantity_unit(key, units)
    return f"{key} [{unit}]" if unit else key


def csv_key(text: str) -> str:
    """The key of a CSV heading (``csv_heading``), of one with no unit too."""
    return text.split(" [", 1)[0]


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV table the testbed wrote (``results.csv``, ``table.csv``), each keyed
    by its columns' keys (``csv_key``), whether its headings carry units or not."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        keys = [csv_key(h) for h in next(reader, [])]
        return [dict(zip(keys, row, strict=True)) for row in reader if len(row) == len(keys)]
