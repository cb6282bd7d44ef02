"""Localizers: the poses the robots are told, with noise, latency and dropouts.

``TruthLocalizer`` takes the true pose and adds Gaussian position and heading
noise; camera models (rendered or analytic) live behind the same interface. The
``[localizer]`` scenario table is ``TruthLocalizerSettings`` in mode "truth" and
``CameraLocalizerSettings`` in the camera modes (docs/design.md "Settings"); each mode is a
``LocalizerSpec`` registered in ``testbed.cameras.localizer_modes`` (docs/design.md
"Registries").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from testbed.registry import Spec

__all__ = ["TRUTH_MODE", "CameraLocalizerSettings", "LocalizerSpec", "TruthLocalizerSettings",
           "LocalizerReading", "Localizer", "TruthLocalizer"]


@dataclass(frozen=True)
class LocalizerReading:
    """pose (N, 3) the poses handed to the robots; stamp (N,) the time each was
    taken; fresh (N,) False where the pose was dropped and the last one held;
    lost (N,) True once a robot has gone unseen for longer than ``lost_after``."""

    pose: np.ndarray
    stamp: np.ndarray
    fresh: np.ndarray
    lost: np.ndarray


@dataclass(frozen=True)
class CameraLocalizerSettings:
    """The localizer's timing in every mode: ``latency`` of each pose (time units), the chance
    ``dropout`` in [0, 1) that a period brings no pose, and ``lost_after``, the age of a robot's
    last pose beyond which it counts as lost. In the camera modes the pose noise comes from the
    cameras (``[cameras]``)."""

    mode: str = "analytic"
    latency: float = field(default=0.0, metadata={"ge": 0})
    dropout: float = field(default=0.0, metadata={"ge": 0, "lt": 1})
    lost_after: float = field(default=1.0, metadata={"gt": 0})


@dataclass(frozen=True, kw_only=True)
class TruthLocalizerSettings(CameraLocalizerSettings):
    """``mode = "truth"``: the true pose plus Gaussian noise of ``position_sigma`` (length) and
    ``heading_sigma`` (rad), with the timing of ``CameraLocalizerSettings``."""

    mode: str = "truth"
    position_sigma: float = field(default=0.0, metadata={"ge": 0})
    heading_sigma: float = field(default=0.0, metadata={"ge": 0})


class Localizer(ABC):
    """Poses as the robots receive them; the run that built one closes it (a camera localizer
    holds renderers)."""

    @abstractmethod
    def observe(self, t: float, true_poses: np.ndarray) -> LocalizerReading:
        """The reading available at time ``t`` given the true poses (N, 3) now."""

    def close(self) -> None:  # noqa: B027 - a localizer that holds nothing has nothing to close
        """Release what the localizer holds; closing twice is harmless."""


@dataclass
class TruthLocalizer(Localizer):
    """The true pose plus the noise of its ``settings``, delivered ``latency`` seconds late.

    With probability ``dropout`` a robot's pose is not delivered at a call and
    its last one is held (flagged not fresh); a robot whose held pose is older
    than ``lost_after`` is flagged lost. Until ``latency`` has elapsed the
    first pose is delivered.
    """

    settings: TruthLocalizerSettings
    rng: np.random.Generator
    _pending: deque = field(init=False, default_factory=deque, repr=False)
    _held: LocalizerReading | None = field(init=False, default=None, repr=False)

    def observe(self, t: float, true_poses: np.ndarray) -> LocalizerReading:
        n, settings = len(true_poses), self.settings
        noisy = np.array(true_poses, dtype=float)
        # random numbers are drawn only for the effects that are on: the control loop
        # calls this every period, and a noise-free localizer costs nothing then
        if settings.position_sigma > 0:
            noisy[:, :2] += settings.position_sigma * self.rng.standard_normal((n, 2))
        if settings.heading_sigma > 0:
            noisy[:, 2] += settings.heading_sigma * self.rng.standard_normal(n)
        self._pending.append((t, noisy))
        while len(self._pending) > 1 and self._pending[1][0] <= t - settings.latency + 1e-12:
            self._pending.popleft()
        stamp_t, delivered = self._pending[0]
        if self._held is None or settings.dropout == 0:
            dropped = np.zeros(n, dtype=bool)
            pose, stamp = delivered, np.full(n, stamp_t)
        else:
            dropped = self.rng.random(n) < settings.dropout
            pose = np.where(dropped[:, None], self._held.pose, delivered)
            stamp = np.where(dropped, self._held.stamp, stamp_t)
        self._held = LocalizerReading(pose, stamp, ~dropped, t - stamp > settings.lost_after)
        return self._held


@dataclass(frozen=True)
class LocalizerSpec(Spec):
    """A localizer mode: ``build(settings, cameras, n_robots, rng)`` makes its ``Localizer``
    (``cameras``: the ``[cameras]`` settings, None where the mode reads none), its bad input an
    ``InputError`` of the key to blame (docs/design.md "Errors"). ``cameras``: the mode reads
    ``[cameras]``; ``renderer``: for a mode that renders frames, ``renderer(setup, n_robots,
    rng)`` makes its renderer, imported only then."""

    build: Callable[..., Localizer]
    cameras: bool = False
    renderer: Callable[..., object] | None = None


def _truth_localizer(settings: TruthLocalizerSettings, cameras: None, n_robots: int,
                     rng: np.random.Generator) -> TruthLocalizer:
    return TruthLocalizer(settings, rng)


TRUTH_MODE = LocalizerSpec("truth", TruthLocalizerSettings, _truth_localizer)
"""``mode = "truth"``: the true pose plus noise."""
