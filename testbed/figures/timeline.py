"""A run's faults as a timeline: one row per robot, a mark per fault at its onset, the end of
the run and its status (docs/design.md "Faults and statuses")."""

from __future__ import annotations

from collections.abc import Sequence

from testbed.figures.style import ROLE_COLOURS, Units

__all__ = ["FAULT_MARKERS", "draw_timeline"]

FAULT_MARKERS = {"left_domain": "X", "wall_contact": "s", "robot_contact": "D", "tipped": "v",
                 "stuck": "P", "lost": "o"}
"""The marker of each recorded fault kind; another kind is drawn as a star."""


def draw_timeline(ax, faults: Sequence[dict], roles: Sequence[str], end: float, status: str,
                  units: Units) -> None:
    """The ``faults`` of ``summary.json`` (t, robot, kind) over [0, ``end``] on ``ax``, a row
    per robot labelled with its index and role, the run's ``status`` at its end."""
    n = len(roles)
    for i in range(n):
        ax.axhline(i, color="0.85", lw=0.8, zorder=0)
    seen = set()
    for fault in faults:
        kind = fault["kind"]
        ax.plot(fault["t"], fault["robot"], FAULT_MARKERS.get(kind, "*"), ms=7, mec="k",
                color=ROLE_COLOURS.get(roles[fault["robot"]], "0.5") if 0 <= fault["robot"] < n
                else "0.5", label=None if kind in seen else kind, ls="none")
        seen.add(kind)
    ax.axvline(end, color="k", lw=1.0)
    ax.text(end, n - 0.5, f" {status}", ha="right" if end > 0 else "left", va="bottom",
            fontsize=8)
    ax.set_yticks(range(n), [f"{i} {role}" for i, role in enumerate(roles)])
    ax.set_ylim(-0.6, n - 0.2)
    ax.set_xlim(0.0, max(end, 1e-9) * 1.02)
    ax.invert_yaxis()
    ax.set_xlabel(units.axis("time t", units.time))
    ax.set_ylabel("robot")
    if faults:
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), title="fault")
    else:
        ax.set_title("no faults recorded", fontsize="medium")
