"""The team env's arithmetic of one control period as arrays over a leading axis of runs, one
row per run (docs/envs.md "Vector environment"): the commands held to the robots' limits, the
observations assembled and clipped into their space, the rewards, endings and infos from the
truth. ``Episode`` calls each with one row, the vector env with a row per sub-env: every
operation is elementwise or reduces along a row's own axes, so a row's numbers are the same bits
in a batch as alone.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from testbed.envs.spaces import ObservationBounds
from testbed.groundtruth.truth import Truth

__all__ = ["Outcome", "Outcomes", "check_finite", "held", "observe", "score"]


@dataclass(frozen=True)
class Outcome:
    """What one period brought: the ``reward`` (docs/envs.md "Rewards") of its terms
    ``straddle`` (every triple's straddlers on opposite sides of the truth) and ``c_distance``
    (the trackers' mean distance to the truth, over d_min), whether the episode is
    ``terminated`` (a robot left the domain, or what ``end_on`` names happened) or
    ``truncated`` (the scenario's duration ran out), and the ``info`` the envs return."""

    reward: float
    straddle: bool
    c_distance: float
    terminated: bool
    truncated: bool
    info: dict


@dataclass(frozen=True)
class Outcomes:
    """The ``Outcome`` of one period of each of R runs: each field (R,) and ``info`` the
    columns of the infos, key by key in the infos' order (arrays with a leading axis of R, or a
    list of R values where a value is a Python object)."""

    reward: np.ndarray
    straddle: np.ndarray
    c_distance: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict[str, np.ndarray | list]

    def info_of(self, row: int) -> dict:
        """Row ``row``'s info as the team env returns it: Python scalars, its pose array."""
        return {key: column[row].item() if isinstance(column, np.ndarray) and column.ndim == 1
                else column[row] for key, column in self.info.items()}

    def row(self, row: int) -> Outcome:
        """Row ``row`` as one ``Outcome``."""
        return Outcome(float(self.reward[row]), bool(self.straddle[row]),
                       float(self.c_distance[row]), bool(self.terminated[row]),
                       bool(self.truncated[row]), self.info_of(row))


def check_finite(command: np.ndarray) -> None:
    """A ValueError naming the first row of ``command`` (R, N, 2) that is not finite."""
    if not np.isfinite(command).all():
        bad = command[~np.isfinite(command).reshape(len(command), -1).all(axis=1)][0]
        raise ValueError(f"the action must be finite (V, theta) per robot, got {bad}")


def held(command: np.ndarray, top_speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speed, heading, saturated) (R, N) each held for ``command`` (R, N, 2) of (V, theta):
    V clipped to [0, top_speed] (``saturated`` where it was cut), theta to [-pi, pi]; NaN or
    inf is a ValueError."""
    check_finite(command)
    return (np.clip(command[..., 0], 0.0, top_speed), np.clip(command[..., 1], -np.pi, np.pi),
            command[..., 0] > top_speed)


def observe(bounds: ObservationBounds, space: spaces.Dict, teams: Sequence[slice],
            t: np.ndarray, pose: np.ndarray, flow: np.ndarray, stamp: np.ndarray,
            heard: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray] | None]
            ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Every robot's observation of each of R runs (docs/envs.md "Observations"), clipped into
    ``space`` (``bounds``), and how many values of each row were clipped (R,).

    t (R,), the localized ``pose`` (R, N, 3), the measured ``flow`` (R, N, 2) and the poses'
    ``stamp`` (R, N); ``heard`` per team of ``teams`` what its radio delivered (position, flow
    (R, n, n, 2) and stamp (R, n, n), [receiver, sender]), or None where the radio is perfect
    and every robot holds its team's samples at once. A teammate not heard yet (stamp -inf) is
    zeros with stamp ``bounds.not_heard``, as is an own pose without a stamp."""
    runs, n = pose.shape[:2]
    m = teams[0].stop - teams[0].start
    position, heard_flow = np.zeros((runs, n, m, 2)), np.zeros((runs, n, m, 2))
    heard_stamp = np.zeros((runs, n, m))
    for team, delivered in zip(teams, heard, strict=True):
        if delivered is None:
            delivered = (pose[:, None, team, :2], flow[:, None, team], stamp[:, None, team])
        for out, view in zip((position, heard_flow, heard_stamp), delivered, strict=True):
            out[:, team] = view
    unheard = ~np.isfinite(heard_stamp)
    position[unheard], heard_flow[unheard] = 0.0, 0.0
    heard_stamp[unheard] = bounds.not_heard
    own = np.array(stamp, dtype=float)
    own[~np.isfinite(own)] = bounds.not_heard
    return bounds.clip_rows(space, {
        "t": np.asarray(t, dtype=float)[:, None], "pose": np.array(pose, dtype=float),
        "flow": np.array(flow, dtype=float), "stamp": own, "heard_position": position,
        "heard_flow": heard_flow, "heard_stamp": heard_stamp})


def score(truth: Truth, triples: np.ndarray, d_min: float, end_on: Collection[str],
          t: np.ndarray, true_pose: np.ndarray, faults: Sequence[list], done: np.ndarray,
          status: Sequence[str], clipped: np.ndarray) -> Outcomes:
    """The ``Outcomes`` of R runs of one scenario (its ``truth``, ``triples`` (K, 3) rows of
    (left, tracker, right), ``d_min`` and ``end_on``: what a run's seed does not change) whose
    period ended at ``t`` (R,) with the robots at ``true_pose`` (R, N, 3): each run's new
    ``faults``, whether it is ``done`` (R,), its ``status`` and the values ``clipped`` into
    the observations so far (R,). The truth's sides and distances of all rows are one call
    each: a row of the truth's (T, M) contract per run, at its own time."""
    xy = true_pose[..., :2]
    left, centre, right = triples.T
    k = len(left)
    sides = truth.side(t, xy[:, np.concatenate([left, right])])
    straddle = (sides[:, :k] * sides[:, k:] < 0).all(axis=1)
    c_distance = np.mean(truth.distance(t, xy[:, centre]), axis=1) / d_min
    reward = straddle.astype(float) - c_distance
    status = np.asarray(status, dtype=object)
    has_faults = np.array([bool(f) for f in faults], dtype=bool)
    terminated = done & (status != "completed")  # a robot left the domain
    if "straddle_loss" in end_on:
        terminated |= ~straddle
    if "faults" in end_on:
        terminated |= has_faults
    truncated = done & ~terminated
    info = {"t": np.asarray(t, dtype=float), "straddle": straddle, "c_distance": c_distance,
            "faults": list(faults), "status": np.where(done, status, "running").tolist(),
            "true_pose": true_pose, "clipped": np.asarray(clipped, dtype=np.int64)}
    return Outcomes(reward, straddle, c_distance, terminated, truncated, info)
