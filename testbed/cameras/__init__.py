"""The overhead camera network and the marker localizer (docs/cameras.md).

- ``model``: pinhole cameras with OpenCV's lens, the network and its coverage;
- ``layout``: the scenario's ``[cameras]`` table, validated into a ``CameraSetup``;
- ``markers``: the ArUco markers on the robots' plates and the pose they encode;
- ``render``, ``planar``, ``bullet``: frames drawn by homographies or by PyBullet;
- ``detect``: ArUco detection, pose recovery and fusion;
- ``localizer``, ``mode_localizer``: the camera localizer and its factory;
- ``localizer_modes``: the localizer modes by name (docs/design.md "Registries");
- ``boards``, ``calibrate``, ``calibration_file``: ChArUco views, the fit and calibration.json;
- ``calibration_quality``: marker error through what the localizer knows of the cameras;
- ``footage``, ``replay``: recorded frames with time stamps, and the localizer run on them.
"""

import importlib

_EXPORTS = {
    "LOCALIZERS": "testbed.cameras.localizer_modes",
    "camera_modes": "testbed.cameras.localizer_modes",
    "rendered_modes": "testbed.cameras.localizer_modes",
    "make_camera_localizer": "testbed.cameras.mode_localizer",
    "make_renderer": "testbed.cameras.localizer_modes",
    "CameraSetup": "testbed.cameras.layout", "camera_setup": "testbed.cameras.layout",
    "CameraSettings": "testbed.cameras.settings",
    "CameraUnitSettings": "testbed.cameras.settings",
    "AnalyticSource": "testbed.cameras.localizer", "CameraLocalizer": "testbed.cameras.localizer",
    "RenderedSource": "testbed.cameras.localizer", "MarkerSpec": "testbed.cameras.markers",
    "Camera": "testbed.cameras.model", "CameraError": "testbed.cameras.model",
    "CameraNetwork": "testbed.cameras.model",
}
"""Public names and their modules; imported on first use (PEP 562), so that reading a
scenario's ``[cameras]`` settings loads neither OpenCV nor PyBullet."""

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'testbed.cameras' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
