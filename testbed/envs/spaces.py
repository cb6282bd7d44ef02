"""The spaces of the learning environments: finite observation bounds from the scenario, the
actions raw or normalised to [-1, 1], observations as a Dict or one flat vector (docs/envs.md
"Spaces").

Bounds (``ObservationBounds``), in the scenario's units:

- ``t`` and the stamps: [``NOT_HEARD``, duration], where ``NOT_HEARD`` = -control period is
  the stamp of a teammate not heard yet (older than any real sample; the run's channel holds
  -inf there, which a bounded space cannot hold);
- positions: the flow's domain grown on each side by what a robot can cover in one period at
  top speed plus the flow's speed bound (the last period of a robot that leaves the domain),
  six of the localizer's ``position_sigma`` and a tenth of the domain's longer side (what a
  camera localizer or an escaped robot may add);
- headings: [-pi, pi] grown by six ``heading_sigma``;
- flow components: 1.5 times the largest |u|, |v| of the flow sampled on a 33 x 33 grid over
  the domain at 17 times over the run (one for a steady flow), plus six standard deviations of
  the probe's noise.

An observation is clipped into these bounds (``clip_rows``), so that it always lies in its space,
and every value clipped is counted in ``info["clipped"]``. The recorded run of every shipped
scenario lies inside its bounds but one: the star's flow is singular at its centre (|u| ~ 1/r),
and ``star-strong``'s team, after it lost the boundary, sits within 0.09 of the centre, where
11 of its 360 recorded positions see a flow beyond the bound
(tests/testbed/envs/test_env_spaces.py).
"""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass
from typing import Literal

import numpy as np
from gymnasium import spaces

from testbed.flows.base import Flow
from testbed.settings.scenario import Scenario

__all__ = ["ACTIONS", "OBSERVATIONS", "ActionScale", "ObservationBounds", "check_choice",
           "observation_bounds"]

Actions = Literal["raw", "normalized"]
ACTIONS = typing.get_args(Actions)
"""``actions``: (V, theta) as the robots take them, or each in [-1, 1]."""
Observations = Literal["dict", "flat"]
OBSERVATIONS = typing.get_args(Observations)
"""``observations``: the Dict of docs/envs.md "Observations", or it flattened to one vector
(``gymnasium.spaces.flatten``, the order ``gymnasium.wrappers.FlattenObservation`` gives)."""

SIGMAS = 6.0
"""How many standard deviations of a noise the bounds hold."""
SPEED_SAFETY = 1.5
"""The factor on the flow speed sampled, for the peaks between the samples."""
DOMAIN_SLACK = 0.1
"""The share of the domain's longer side added around it."""


@dataclass(frozen=True)
class ObservationBounds:
    """Finite bounds of every observation key (module docstring): ``xy`` (xmin, xmax, ymin,
    ymax) of positions, ``heading`` (its absolute bound), ``speed`` (of a flow component),
    ``t_end`` (the run's duration) and ``not_heard`` (the stamp of a sample not heard yet)."""

    xy: tuple[float, float, float, float]
    heading: float
    speed: float
    t_end: float
    not_heard: float

    def _box(self, key: str, shape: tuple[int, ...]) -> spaces.Box:
        """The Box of ``key`` for ``shape`` (robot rows first, its last axis the components)."""
        if key in ("t", "stamp", "heard_stamp"):
            low, high = (self.not_heard if key != "t" else 0.0), self.t_end
        elif key in ("flow", "heard_flow"):
            low, high = -self.speed, self.speed
        elif key == "pose":
            low = np.array([self.xy[0], self.xy[2], -self.heading])
            high = np.array([self.xy[1], self.xy[3], self.heading])
        else:  # heard_position
            low, high = np.array(self.xy[::2]), np.array(self.xy[1::2])
        return spaces.Box(np.broadcast_to(low, shape).astype(np.float64),
                          np.broadcast_to(high, shape).astype(np.float64), shape, np.float64)

    def space(self, shapes: dict[str, tuple[int, ...]]) -> spaces.Dict:
        """The Dict space of observations whose keys have ``shapes``."""
        return spaces.Dict({key: self._box(key, shape) for key, shape in shapes.items()})

    def clip_rows(self, space: spaces.Dict, obs: dict[str, np.ndarray]
                  ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """``obs``, each key with a leading axis of R rows of ``space``'s shape, clipped into
        ``space``, and how many values of each row were clipped (R,)."""
        clipped, count = {}, 0
        for key, value in obs.items():
            box = space[key]
            inside = np.clip(value, box.low, box.high)
            count = count + (inside != value).reshape(len(value), -1).sum(axis=1)
            clipped[key] = inside
        return clipped, count


def _speed_bound(flow: Flow, duration: float) -> float:
    box = flow.domain
    xs, ys = np.linspace(box.xmin, box.xmax, 33), np.linspace(box.ymin, box.ymax, 33)
    times = np.zeros(1) if flow.steady else np.linspace(0.0, duration, 17)
    tt, yy, xx = np.meshgrid(times, ys, xs, indexing="ij")
    uv = np.asarray(flow.velocity(tt, np.stack([xx, yy], axis=-1)))
    return float(np.nanmax(np.abs(uv))) if np.isfinite(uv).any() else 0.0


def observation_bounds(scn: Scenario, flow: Flow) -> ObservationBounds:
    """The bounds of a scenario's observations, its robots living in ``flow`` (module
    docstring)."""
    period = scn.control_period
    noise = SIGMAS * scn.noise.measurement / math.sqrt(period)
    speed = SPEED_SAFETY * _speed_bound(flow, scn.duration) + noise
    box = flow.domain
    grow = ((scn.strategy.team.top_speed + speed) * period
            + SIGMAS * getattr(scn.localizer, "position_sigma", 0.0)
            + DOMAIN_SLACK * max(box.width, box.height))
    heading = math.pi + SIGMAS * getattr(scn.localizer, "heading_sigma", 0.0)
    return ObservationBounds((box.xmin - grow, box.xmax + grow, box.ymin - grow, box.ymax + grow),
                             heading, speed, scn.duration, -period)


@dataclass(frozen=True)
class ActionScale:
    """(V, theta) per robot from the agent's action: as given (``raw``: V in [0, top_speed],
    theta in [-pi, pi]), or from [-1, 1] each (``normalized``: V = (a + 1) / 2 top_speed,
    theta = a pi)."""

    mode: Actions
    top_speed: float

    def space(self, shape: tuple[int, ...]) -> spaces.Box:
        """The action Box of ``shape`` (..., 2)."""
        if self.mode == "normalized":
            return spaces.Box(-1.0, 1.0, shape, np.float64)
        low = np.broadcast_to([0.0, -np.pi], shape).astype(np.float64)
        high = np.broadcast_to([self.top_speed, np.pi], shape).astype(np.float64)
        return spaces.Box(low, high, shape, np.float64)

    def command(self, action) -> np.ndarray:
        """The (V, theta) of ``action`` (..., 2), before the robots' limits clip it."""
        action = np.asarray(action, dtype=float)
        if self.mode == "raw":
            return action
        return np.stack([(action[..., 0] + 1.0) / 2.0 * self.top_speed, action[..., 1] * np.pi],
                        axis=-1)


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    """ValueError naming ``name`` and the ``allowed`` values unless ``value`` is one."""
    if value not in allowed:
        raise ValueError(f"{name} {value!r}: allowed: {', '.join(map(repr, allowed))}")
