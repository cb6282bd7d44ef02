"""The overhead camera network and the marker localizer (docs/cameras.md).

- ``model``: pinhole cameras with radial distortion, the network and its coverage;
- ``config``: the scenario's ``[cameras]`` table, validated into a ``CameraSetup``;
- ``markers``: the ArUco markers on the robots' plates and the pose they encode;
- ``render``, ``planar``, ``bullet``: frames drawn by homographies or by PyBullet;
- ``detect``: ArUco detection, pose recovery and fusion;
- ``localizer``, ``build``: the camera localizer and the factory of every mode.
"""

from testbed.cameras.build import (
    CAMERA_MODES,
    RENDERED_MODES,
    make_camera_localizer,
    make_renderer,
    scenario_setup,
)
from testbed.cameras.config import CameraSetup, camera_setup
from testbed.cameras.localizer import AnalyticSource, CameraLocalizer, RenderedSource
from testbed.cameras.markers import MarkerSpec
from testbed.cameras.model import Camera, CameraError, CameraNetwork

__all__ = [
    "CAMERA_MODES", "RENDERED_MODES", "make_camera_localizer", "make_renderer", "scenario_setup",
    "CameraSetup", "camera_setup", "AnalyticSource", "CameraLocalizer", "RenderedSource",
    "MarkerSpec", "Camera", "CameraError", "CameraNetwork",
]
