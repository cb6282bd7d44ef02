"""Calibrating the cameras as a lab does (docs/cameras.md "Calibration").

For each camera: the held ChArUco board found in each of its views
(``cv2.aruco.CharucoDetector``), the intrinsics and OpenCV's five-coefficient lens fitted to
them (``cv2.calibrateCamera``, with k3 held at 0: boards held within the central 80% of the
image leave r^6 unconstrained in the corners, where a fitted k3 put the floor 1.4 cm off), then
its pose in the arena from the floor board at surveyed
places (``cv2.solvePnP`` on the board corners' arena positions, through the fitted lens).
The views come from ``CalibrationViews``: rendered through the scenario's true cameras, or read
from a folder of real images (``read_views``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from testbed.cameras.boards import FLOOR, HELD, placement_matrix, rendered_views
from testbed.cameras.calibration_file import FORMAT, camera_entry
from testbed.cameras.model import Camera, mounting_angles
from testbed.errors import InputError

__all__ = ["CalibrationViews", "Fit", "MIN_VIEWS", "MIN_CORNERS", "fit_camera", "read_views",
           "CalibrationError", "parameter_errors", "calibrate_setup", "GOALS"]

MIN_VIEWS = 8
"""Fewest held-board views a camera's fit accepts."""
MIN_CORNERS = 8
"""Fewest board corners a view must show to count."""


class CalibrationError(InputError):
    """Views that cannot calibrate a camera: no board found, too few views."""


@dataclass(frozen=True)
class CalibrationViews:
    """One camera's images: ``held`` (grey, the held board at any pose) and ``floor`` (grey,
    the floor board) with the surveyed ``places`` (x, y, yaw rad) of the latter."""

    name: str
    held: list[np.ndarray]
    floor: list[np.ndarray]
    places: list[tuple[float, float, float]]


@dataclass(frozen=True)
class Fit:
    """A calibrated camera, the reprojection RMS (px) of its intrinsic fit over ``views``."""

    camera: Camera
    rms: float
    views: int


def _corners(detector: cv2.aruco.CharucoDetector, board: cv2.aruco.CharucoBoard,
             image: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(object points (K, 3), image points (K, 2)) of the board corners found, None under
    ``MIN_CORNERS``."""
    corners, ids, _, _ = detector.detectBoard(image)
    if ids is None or len(ids) < MIN_CORNERS:
        return None
    obj, img = board.matchImagePoints(corners, ids)
    return obj.reshape(-1, 3), img.reshape(-1, 2)


def _detector(board: cv2.aruco.CharucoBoard) -> cv2.aruco.CharucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    charuco = cv2.aruco.CharucoParameters()
    charuco.tryRefineMarkers = True
    return cv2.aruco.CharucoDetector(board, charuco, params)


def fit_camera(views: CalibrationViews, nominal: Camera) -> Fit:
    """``views``'s camera calibrated: intrinsics and lens from the held board, pose from the
    floor board; ``nominal`` gives its name, image size and noise (a CalibrationError names
    the camera when its views cannot calibrate it)."""
    held, floor = HELD.board(), FLOOR.board()
    found = [c for c in (_corners(_detector(held), held, im) for im in views.held) if c]
    if not found:
        raise CalibrationError(f"camera {views.name!r}: no board found in any of its "
                               f"{len(views.held)} views")
    if len(found) < MIN_VIEWS:
        raise CalibrationError(f"camera {views.name!r}: the board was found in {len(found)} of "
                               f"{len(views.held)} views, fewer than the {MIN_VIEWS} a fit needs")
    size = (nominal.width, nominal.height)
    rms, k, d, _, _ = cv2.calibrateCamera(
        [o.astype(np.float32) for o, _ in found], [i.astype(np.float32) for _, i in found],
        size, None, None, flags=cv2.CALIB_FIX_K3,
        criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12))
    d = d.ravel()
    world, image = [], []
    detector = _detector(floor)
    for im, place in zip(views.floor, views.places, strict=True):
        hit = _corners(detector, floor, im)
        if hit is None:
            continue
        xy = np.column_stack([hit[0][:, :2], np.ones(len(hit[0]))]) @ placement_matrix(place).T
        world.append(np.column_stack([xy[:, :2], np.zeros(len(xy))]))
        image.append(hit[1])
    if not world:
        raise CalibrationError(f"camera {views.name!r}: no floor board found in any of its "
                               f"{len(views.floor)} floor views")
    world, image = np.concatenate(world), np.concatenate(image)
    ok, rvec, tvec = cv2.solvePnP(world, image, k, d, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise CalibrationError(f"camera {views.name!r}: no pose fits its floor views")
    rvec, tvec = cv2.solvePnPRefineLM(world, image, k, d, rvec, tvec)
    to_camera, _ = cv2.Rodrigues(rvec)
    rotation = to_camera.T
    position = tuple(float(v) for v in -rotation @ tvec.ravel())
    yaw, tilt, lean = mounting_angles(rotation)
    camera = Camera(nominal.name, position, yaw, tilt, nominal.width, nominal.height,
                    float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]),
                    float(d[0]), float(d[1]), p1=float(d[2]), p2=float(d[3]), k3=float(d[4]),
                    lean=lean)
    return Fit(camera, float(rms), len(found))


def parameter_errors(fit: Camera, true: Camera) -> dict[str, float]:
    """How far a calibrated camera is from the true one: relative focal length (worst of fx,
    fy), principal point (px), position (m), rotation (deg)."""
    turn = (np.trace(fit.rotation.T @ true.rotation) - 1) / 2
    return {"focal_error_rel": max(abs(fit.fx / true.fx - 1), abs(fit.fy / true.fy - 1)),
            "principal_error_px": math.hypot(fit.cx - true.cx, fit.cy - true.cy),
            "position_error_m": math.dist(fit.position, true.position),
            "rotation_error_deg": math.degrees(math.acos(float(np.clip(turn, -1, 1))))}


SURVEY = "survey.json"


def read_views(folder: Path, names: list[str]) -> list[CalibrationViews]:
    """The views of real images: ``folder/<camera>/held/*.png`` (the held board),
    ``folder/<camera>/floor/<place>.png`` (the floor board) and ``folder/survey.json``,
    ``{"<camera>": {"<place>": [x, y, yaw_deg]}}``, the surveyed places of the floor board."""
    survey_file = folder / SURVEY
    try:
        survey = json.loads(survey_file.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise CalibrationError(f"{survey_file}: cannot read the floor board's survey "
                               f"({getattr(err, 'strerror', None) or err})") from None
    out = []
    for name in names:
        held = sorted((folder / name / "held").glob("*.png"))
        floor = sorted((folder / name / "floor").glob("*.png"))
        places = survey.get(name, {}) if isinstance(survey, dict) else {}
        missing = [f.stem for f in floor if f.stem not in places]
        if missing:
            raise CalibrationError(f"{survey_file}: no surveyed place for camera {name!r}'s "
                                   f"floor image {missing[0]!r}")
        try:
            place_list = [(float(places[f.stem][0]), float(places[f.stem][1]),
                           math.radians(float(places[f.stem][2]))) for f in floor]
        except (TypeError, ValueError, IndexError):
            raise CalibrationError(f"{survey_file}: camera {name!r}: a place must be "
                                   "[x, y, yaw_deg]") from None
        out.append(CalibrationViews(name, [_read_grey(f) for f in held],
                                    [_read_grey(f) for f in floor], place_list))
    return out


def _read_grey(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise CalibrationError(f"{path}: not an image OpenCV can read")
    return image


GOALS = {"reprojection_rms_px": 0.3, "focal_error_rel": 0.005, "position_error_m": 0.01}
"""docs/cameras.md "Calibration": what a calibration from rendered boards should reach."""


def calibrate_setup(setup, views: int, seed: int, images: Path | None = None) -> tuple[dict, dict]:
    """(calibration.json, summary.json) of ``setup``'s cameras, from ``views`` rendered views per
    camera (seeded by ``seed``) through its true cameras, or from the real ``images``."""
    if images is not None:
        sets = read_views(images, [c.name for c in setup.cameras])
    else:
        rngs = np.random.default_rng(seed).spawn(len(setup.cameras))
        sets = [CalibrationViews(nominal.name, *rendered_views(true, nominal, views, rng))
                for true, nominal, rng in zip(setup.true_cameras, setup.cameras, rngs,
                                              strict=True)]
    fits = [fit_camera(v, nominal) for v, nominal in zip(sets, setup.cameras, strict=True)]
    calibration = {"format": FORMAT,
                   "cameras": [camera_entry(f.camera, f.rms, f.views) for f in fits]}
    summary = {"cameras": len(fits), "source": "images" if images else "rendered",
               "views_per_camera": [f.views for f in fits],
               "reprojection_rms_px": max(f.rms for f in fits)}
    if images is None:
        errors = [parameter_errors(f.camera, true) for f, true in
                  zip(fits, setup.true_cameras, strict=True)]
        for key in ("focal_error_rel", "principal_error_px", "position_error_m",
                    "rotation_error_deg"):
            summary[key] = max(e[key] for e in errors)
        summary["per_camera"] = {f.camera.name: e for f, e in zip(fits, errors, strict=True)}
    summary["goals"] = {key: {"goal": goal, "met": summary[key] <= goal}
                        for key, goal in GOALS.items() if key in summary}
    return calibration, summary
