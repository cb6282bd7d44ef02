"""The camera localizer of a camera mode, behind the one ``Localizer`` interface
(docs/cameras.md "The localizer").

The camera modes (``testbed.cameras.localizer_modes``) share the network, the pose recovery,
the fusion and the latency, frame-drop and loss handling of ``CameraLocalizer``; a mode that
renders frames hands in its renderer, one that does not sees the markers analytically.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from testbed.cameras.layout import CameraSetup, camera_setup
from testbed.cameras.localizer import AnalyticSource, CameraLocalizer, RenderedSource
from testbed.cameras.markers import MAX_MARKERS
from testbed.cameras.model import CameraError
from testbed.cameras.render import Renderer
from testbed.cameras.settings import CameraSettings
from testbed.sensors.localizer import CameraLocalizerSettings

__all__ = ["make_camera_localizer"]


def make_camera_localizer(settings: CameraLocalizerSettings, cameras: CameraSettings | None,
                          n_robots: int, rng: np.random.Generator,
                          renderer: Callable[[CameraSetup, int, np.random.Generator], Renderer]
                          | None = None) -> CameraLocalizer:
    """The camera localizer for ``n_robots`` robots seen by the network ``cameras`` (the default
    grid when None), drawing from ``rng``: its frames rendered by ``renderer(setup, n_robots,
    rng)``, or without one the markers' corners projected analytically."""
    setup = camera_setup(cameras)
    if n_robots > MAX_MARKERS:
        raise CameraError(f"{n_robots} robots, but DICT_4X4_50 has {MAX_MARKERS} marker ids",
                          key="localizer.mode")
    drops, noise = rng.spawn(2)
    if renderer is None:
        source = AnalyticSource(setup, noise)
    else:
        source = RenderedSource(setup, renderer(setup, n_robots, noise), n_robots)
    return CameraLocalizer(source, n_robots, settings, drops)
