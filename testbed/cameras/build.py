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
from testbed.errors import UsageError
from testbed.settings.scenario import Scenario

__all__ = ["CAMERA_MODES", "RENDERED_MODES", "make_camera_localizer", "make_renderer",
           "scenario_setup"]

CAMERA_MODES = ("analytic", "planar", "pybullet")
RENDERED_MODES = ("planar", "pybullet")


def scenario_setup(scn: Scenario) -> CameraSetup:
    """The scenario's validated ``[cameras]`` table (the default grid when it has none)."""
    return camera_setup(scn.cameras, scn.source)


def make_renderer(mode: str, setup: CameraSetup, n_robots: int, rng: np.random.Generator
                  ) -> Renderer:
    if mode == "planar":
        from testbed.cameras.planar import PlanarRenderer

        return PlanarRenderer(setup, n_robots, rng)
    if mode == "pybullet":
        from testbed.cameras.bullet import PyBulletRenderer

        return PyBulletRenderer(setup, n_robots, rng)
    raise UsageError(f"renderer {mode!r} is not one of {', '.join(map(repr, RENDERED_MODES))}")


def make_camera_localizer(scn: Scenario, n_robots: int, rng: np.random.Generator
                          ) -> CameraLocalizer:
    """The localizer of a camera mode of ``scn.localizer`` for ``n_robots`` robots, drawing
    from ``rng`` (``testbed.run.world`` builds the ``truth`` mode's ``TruthLocalizer``)."""
    loc = scn.localizer
    if loc.mode not in CAMERA_MODES:
        raise UsageError(f"{scn.source}: key 'localizer.mode': {loc.mode!r} is not a camera "
                         f"mode ({', '.join(map(repr, CAMERA_MODES))})")
    for key in ("position_sigma", "heading_sigma"):
        if getattr(loc, key) != 0:
            raise UsageError(f"{scn.source}: key 'localizer.{key}': must be 0 in mode "
                             f"{loc.mode!r}, whose noise comes from the cameras (set "
                             "cameras.pixel_noise for 'analytic', cameras.noise for rendered "
                             "frames)")
    setup = scenario_setup(scn)
    if n_robots > MAX_MARKERS:
        raise UsageError(f"{scn.source}: key 'localizer.mode': {n_robots} robots, but "
                         f"DICT_4X4_50 has {MAX_MARKERS} marker ids")
    drops, noise = rng.spawn(2)
    if loc.mode == "analytic":
        source = AnalyticSource(setup, noise)
    else:
        source = RenderedSource(setup, make_renderer(loc.mode, setup, n_robots, noise), n_robots)
    return CameraLocalizer(source, n_robots, loc.latency, loc.dropout, loc.lost_after, drops)
