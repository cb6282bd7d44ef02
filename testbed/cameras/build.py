"""The camera localizers a scenario names, behind the one ``Localizer`` interface
(docs/cameras.md "The localizer").

Modes besides ``truth`` (the true pose plus Gaussian noise, built by
``testbed.run.world``): ``analytic`` (marker corners projected through the camera model with pixel
noise, no image), ``planar`` and ``pybullet`` (frames rendered by
``PlanarRenderer`` or ``PyBulletRenderer`` and searched with ArUco). The
camera modes share the network, the pose recovery, the fusion and the
latency, frame-drop and loss handling of ``CameraLocalizer``.
"""

from __future__ import annotations

import numpy as np

from testbed.cameras.config import CameraSetup, camera_setup
from testbed.cameras.localizer import AnalyticSource, CameraLocalizer, RenderedSource
from testbed.cameras.markers import MAX_MARKERS
from testbed.cameras.render import Renderer
from testbed.cameras.settings import CameraSettings
from testbed.errors import UsageError
from testbed.sensors.localizer import CAMERA_MODES, CameraLocalizerSettings

__all__ = ["CAMERA_MODES", "RENDERED_MODES", "make_camera_localizer", "make_renderer"]

RENDERED_MODES = ("planar", "pybullet")


def make_renderer(mode: str, setup: CameraSetup, n_robots: int, rng: np.random.Generator
                  ) -> Renderer:
    if mode == "planar":
        from testbed.cameras.planar import PlanarRenderer

        return PlanarRenderer(setup, n_robots, rng)
    if mode == "pybullet":
        from testbed.cameras.bullet import PyBulletRenderer

        return PyBulletRenderer(setup, n_robots, rng)
    raise UsageError(f"renderer {mode!r} is not one of {', '.join(map(repr, RENDERED_MODES))}")


def make_camera_localizer(settings: CameraLocalizerSettings, cameras: CameraSettings | None,
                          n_robots: int, rng: np.random.Generator, where: str = "[localizer]"
                          ) -> CameraLocalizer:
    """The localizer of camera mode ``settings.mode`` for ``n_robots`` robots seen by the
    network ``cameras`` (the default grid when None), drawing from ``rng``
    (``testbed.run.world`` builds the ``truth`` mode's ``TruthLocalizer``)."""
    setup = camera_setup(cameras, where=where)
    if n_robots > MAX_MARKERS:
        raise UsageError(f"{where}: key 'localizer.mode': {n_robots} robots, but "
                         f"DICT_4X4_50 has {MAX_MARKERS} marker ids")
    drops, noise = rng.spawn(2)
    if settings.mode == "analytic":
        source = AnalyticSource(setup, noise)
    else:
        source = RenderedSource(setup, make_renderer(settings.mode, setup, n_robots, noise),
                                n_robots)
    return CameraLocalizer(source, n_robots, settings.latency, settings.dropout,
                           settings.lost_after, drops)
