"""``calibration.json``: what a calibration knows of each camera (docs/cameras.md "Calibration").

Per camera, the content of ROS's ``sensor_msgs/CameraInfo`` (``width``, ``height``,
``distortion_model`` "plumb_bob", ``D`` = OpenCV's (k1, k2, p1, p2, k3), ``K``, ``R`` the
identity, ``P``) and the camera's pose in the arena frame: ``rotation`` (3 x 3, camera to
arena, columns the camera's axes) and ``translation`` (the optical centre, m), so that a point
x_c in the camera frame is ``rotation @ x_c + translation`` in the arena; with the
``reprojection_rms_px`` of the fit and the number of board ``views`` it used.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from testbed.cameras.model import Camera, CameraError, mounting_angles

__all__ = ["FORMAT", "camera_entry", "read_calibration", "check_matches"]

FORMAT = "lcs-testbed calibration 1"
KEY = "cameras.calibration"


def camera_entry(camera: Camera, rms: float, views: int) -> dict:
    """The calibration.json entry of a fitted ``camera``."""
    k = camera.intrinsics
    return {"name": camera.name, "width": camera.width, "height": camera.height,
            "distortion_model": "plumb_bob", "D": camera.distortion.tolist(),
            "K": k.tolist(), "R": np.eye(3).tolist(),
            "P": np.column_stack([k, np.zeros(3)]).tolist(),
            "rotation": camera.rotation.tolist(), "translation": list(camera.position),
            "reprojection_rms_px": float(rms), "views": int(views)}


def _camera(entry: dict, where: str) -> Camera:
    try:
        k = np.asarray(entry["K"], dtype=float)
        d = [float(v) for v in entry["D"]]
        rotation = np.asarray(entry["rotation"], dtype=float)
        position = tuple(float(v) for v in entry["translation"])
        name, width, height = str(entry["name"]), entry["width"], entry["height"]
    except (KeyError, TypeError, ValueError) as err:
        raise CameraError(f"{where}: a camera entry lacks or mangles {err}", key=KEY) from None
    if (k.shape != (3, 3) or rotation.shape != (3, 3) or len(position) != 3
            or len(d) not in (4, 5)):
        raise CameraError(f"{where}: camera {name!r}: K and rotation must be 3 x 3, translation "
                          "3 values and D 4 or 5", key=KEY)
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6):
        raise CameraError(f"{where}: camera {name!r}: rotation is not a rotation", key=KEY)
    yaw, tilt, lean = mounting_angles(rotation)
    k1, k2, p1, p2, k3 = (d + [0.0])[:5]
    return Camera(name, position, yaw, tilt, width, height, float(k[0, 0]), float(k[1, 1]),
                  float(k[0, 2]), float(k[1, 2]), k1, k2, p1=p1, p2=p2, k3=k3, lean=lean)


def read_calibration(path: str | Path) -> tuple[Camera, ...]:
    """The cameras of a calibration.json; a CameraError of ``cameras.calibration`` if it is not
    one."""
    where = str(path)
    try:
        data = json.loads(Path(path).read_text())
    except OSError as err:
        raise CameraError(f"cannot read {where} ({err.strerror})", key=KEY) from None
    except json.JSONDecodeError as err:
        raise CameraError(f"{where} is not JSON ({err.msg}, line {err.lineno})",
                          key=KEY) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT \
            or not isinstance(data.get("cameras"), list):
        raise CameraError(f"{where} is not a calibration file (format {FORMAT!r}, written by "
                          "'testbed calibrate')", key=KEY)
    try:
        return tuple(_camera(entry, where) for entry in data["cameras"])
    except CameraError as err:
        if err.key:
            raise
        raise CameraError(f"{where}: {err.reason}", key=KEY) from None


def check_matches(calibrated: tuple[Camera, ...], nominal: tuple[Camera, ...],
                  where: str) -> tuple[Camera, ...]:
    """``calibrated`` in the order of ``nominal``; a CameraError if it calibrates other cameras
    (other names or image sizes) or puts one implausibly far (> 0.5 m, 10 deg) from its nominal
    mounting."""
    have = {c.name: c for c in calibrated}
    want = [f"{c.name} ({c.width} x {c.height})" for c in nominal]
    got = [f"{c.name} ({c.width} x {c.height})" for c in calibrated]
    if sorted(want) != sorted(got):
        raise CameraError(f"{where} calibrates cameras {', '.join(got)}, but the scenario has "
                          f"{', '.join(want)}", key=KEY)
    for c in nominal:
        fit = have[c.name]
        off = math.dist(fit.position, c.position)
        turn = math.degrees(math.acos(np.clip(
            (np.trace(fit.rotation.T @ c.rotation) - 1) / 2, -1, 1)))
        if off > 0.5 or turn > 10:
            raise CameraError(f"{where}: camera {c.name!r} calibrated {off:.2f} m and "
                              f"{turn:.1f} deg from its place in the scenario: a calibration of "
                              "other cameras", key=KEY)
    return tuple(have[c.name] for c in nominal)
