"""The summary figures of a sweep: each metric against each swept parameter, with each axis in
its unit (the block's scenario's length and time units, ``testbed.figures.quantities``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from testbed.figures.quantities import quantity_unit
from testbed.figures.style import Units, plt, save_figure
from testbed.settings.scenario import toml_literal

__all__ = ["plot_summary"]


def _label(key: str, units: Units) -> str:
    unit = quantity_unit(key, units)
    return f"{key} ({unit})" if unit else key


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _curves(runs, param: str) -> dict[str, dict[tuple, dict[Any, list[dict]]]]:
    """Rows of the points sweeping ``param``: block -> other swept values -> value -> rows."""
    curves: dict[str, dict[tuple, dict[Any, list[dict]]]] = {}
    for point, row in runs:
        values = dict(point.params)
        if param in values:
            others = tuple((k, toml_literal(v)) for k, v in point.params if k != param)
            x = values[param]
            x = toml_literal(x) if isinstance(x, list) else x
            curves.setdefault(point.block, {}).setdefault(others, {}).setdefault(x, []).append(row)
    return curves


def _draw(ax, by_value: dict[Any, list[dict]], metric: str, label: str) -> None:
    """Mean and standard deviation over seeds of ``metric`` at each value (NaN where none)."""
    xs = sorted(by_value, key=lambda v: (isinstance(v, str), v))
    stats = []
    for x in xs:
        ys = [_number(r.get(metric, "")) for r in by_value[x]]
        ys = [y for y in ys if isinstance(y, float) and math.isfinite(y)]
        stats.append((np.mean(ys), np.std(ys)) if ys else (np.nan, np.nan))
    mean, spread = np.array(stats).T
    categorical = any(isinstance(x, str) for x in xs)
    where = list(range(len(xs))) if categorical else xs
    ax.errorbar(where, mean, yerr=spread, marker="o", ms=4, capsize=3, lw=1.2, label=label)
    if categorical:
        ax.set_xticks(where, [str(x) for x in xs])


def plot_summary(spec, rows: list[dict[str, str]], out: Path, block_units: dict[str, Units]
                 ) -> list[Path]:
    """One figure per swept parameter, ``sweep-PARAM.png``: a row of panels per block that
    sweeps it, one panel per metric of ``spec.metrics`` against it, mean and one standard
    deviation over seeds, one line per combination of the block's other swept values, its axes
    in the ``block_units`` of each block. ``spec`` is a ``testbed.studies.sweep_spec.SweepSpec``
    (its name, parameters, metrics and points)."""
    ids = {p.point_id: p for p in spec.points}
    runs = [(ids[r["point_id"]], r) for r in rows
            if r["point_id"] in ids and r["status"] != "error"]
    paths = []
    for param in spec.parameters:
        curves = _curves(runs, param)
        if not curves:
            continue
        fig, axes = plt.subplots(len(curves), len(spec.metrics), squeeze=False,
                                 figsize=(4.2 * len(spec.metrics), 3.2 * len(curves)))
        for row_axes, (block, lines) in zip(axes, curves.items(), strict=True):
            units = block_units[block]
            for ax, metric in zip(row_axes, spec.metrics, strict=True):
                for others, by_value in lines.items():
                    label = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in others) or block
                    _draw(ax, by_value, metric, label)
                ax.set_title(block)
                ax.set_xlabel(_label(param, units))
                ax.set_ylabel(_label(metric, units))
                ax.grid(alpha=0.3)
            row_axes[0].legend(fontsize=7)
        fig.suptitle(f"sweep {spec.name}: mean and one standard deviation over seeds")
        path = out / f"sweep-{param.replace('.', '_')}.png"
        save_figure(fig, path)
        plt.close(fig)
        paths.append(path)
    return paths
