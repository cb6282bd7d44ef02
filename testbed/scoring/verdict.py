"""How a run ended against the truth, so it is scoring's (docs/design.md "Faults and statuses"):
the status of a run that left the flow's domain (at its manifold's end, or off it), and the
verdict of any run, whether its team held the structure, which every summary leads with."""

from __future__ import annotations

import numpy as np

from testbed.flows.base import Box
from testbed.groundtruth.truth import Truth

__all__ = ["EDGE_REACH", "FOLLOWED_OUT", "WENT_ON", "exit_status", "outcome", "verdict"]


EDGE_REACH = 3.0
"""A run whose robots leave the domain within this many d_min of an end of the truth that lies
within d_min of the domain's boundary, every straddle holding at the last sample, has reached
the manifold's end (``reached_edge``) rather than ``diverged``."""

FOLLOWED_OUT = "reached_edge"
"""The status of a run that followed its structure out of the domain: at its last sample every
straddle held across the truth and the robots that left did so within ``EDGE_REACH`` d_min of an
end of the truth on the domain's edge (``exit_status``, against the truth); a run that left
elsewhere, or no longer straddling, is ``diverged``."""

WENT_ON = ("completed", FOLLOWED_OUT)
"""The statuses of a run that went on to its end, or followed its manifold to the domain's edge:
the runs that can hold the structure."""


def _truth_ends(truth: Truth, domain: Box, d_min: float, t: float) -> np.ndarray:
    """(M, 2) the ends of the truth's open curves at time ``t`` that lie within d_min of the
    flow's domain boundary: where the truth meets the domain's edge."""
    if truth.period:
        return np.zeros((0, 2))
    box, ends = domain, []
    for line in truth.polylines(t):
        for x, y in (line[0], line[-1]):
            if min(x - box.xmin, box.xmax - x, y - box.ymin, box.ymax - y) <= d_min:
                ends.append((x, y))
    return np.array(ends, dtype=float).reshape(-1, 2)


def exit_status(truth: Truth, domain: Box, triples: np.ndarray, d_min: float, t: float,
                before: np.ndarray, after: np.ndarray) -> str:
    """``reached_edge`` or ``diverged`` for robots that left ``domain`` between the last sample
    (``before`` (N, 2), at ``t``) and ``after`` (N, 2) (``EDGE_REACH``); ``triples`` (K, 3) are
    the rows (left, tracker, right) whose straddles must hold."""
    left, _, right = triples.T
    side = truth.side
    held = bool((side(np.array([t]), before[None, left])
                 * side(np.array([t]), before[None, right]) < 0).all())
    ends = _truth_ends(truth, domain, d_min, t)
    outside = after[~domain.contains(after)]
    if not held or not len(ends):
        return "diverged"
    gap = np.hypot(*(outside[:, None] - ends[None]).transpose(2, 0, 1)).min(axis=1)
    return FOLLOWED_OUT if (gap <= EDGE_REACH * d_min).all() else "diverged"


def verdict(summary: dict) -> dict:
    """Whether the run of ``summary`` (its ``status``, ``faults`` and ``metrics``) held the
    structure: ``held`` only when no scored period lost the straddle and the run ran to its end
    or followed its manifold to the domain's edge; ``label`` "holds", "holds to the edge at
    t = T", "lost at t = T" or "STATUS at t = T" (the time the run left the domain);
    ``lost_at_t`` the first period without the straddle, else the time a run that diverged
    ended, else None; ``straddle_fraction`` as in the metrics. A search start whose team never
    formed a straddle (``summary["search"]``) says so: "no structure found (how: why)"."""
    status, metrics = summary["status"], summary["metrics"]
    search = summary.get("search")
    if search is not None and search["found_at"] is None:
        how = "gave up" if search["gave_up"] else f"{status}, searching"
        why = f": {search['reason']}" if "reason" in search else ""
        return {"held": False, "label": f"no structure found ({how}{why})", "lost_at_t": None,
                "straddle_fraction": None}
    lost, fraction = metrics["first_straddle_loss_t"], metrics["straddle_fraction"]
    left = [f["t"] for f in summary["faults"] if f["kind"] == "left_domain"]
    ended = left[-1] if status != "completed" and left else None
    held = lost is None and status in WENT_ON
    if status not in WENT_ON:
        label = status if ended is None else f"{status} at t = {ended:.2f}"
        lost = ended if lost is None else lost
    elif lost is not None:
        label = f"lost at t = {lost:.2f}"
    else:
        label = "holds" if ended is None else f"holds to the edge at t = {ended:.2f}"
    return {"held": held, "label": label, "lost_at_t": lost, "straddle_fraction": fraction}


def outcome(held: bool, status: str) -> str:
    """A run's verdict in a word, to count runs by: "held"; "lost" for a run that lost the
    straddle and went on to its end or the domain's edge; else the status of the run that left
    the domain off the structure ("diverged")."""
    if held:
        return "held"
    return "lost" if status in WENT_ON else status
