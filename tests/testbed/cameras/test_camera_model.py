"""The full camera model: OpenCV's lens, the mounting and the tolerances (docs/cameras.md)."""

import math

import cv2
import numpy as np
import pytest

from testbed.cameras import Camera, CameraError, model
from testbed.cameras.model import mounting_angles
from tests.testbed.cameras.cameras_setup import setup_of

LAB = {"distortion": [-0.12, 0.03, 0.001, -0.0008, -0.004],
       "tolerance": {"focal": 0.02, "principal": 4.0, "distortion": [0.02, 0.005, 5e-4, 5e-4, 0],
                     "position": 0.02, "angle": 1.0, "gain": 0.1, "seed": 3}}


def _camera(**kw):
    base = dict(name="c", position=(1.0, 2.0, 3.0), yaw=0.3, tilt=0.05, width=640, height=480,
                fx=500.0, fy=505.0, cx=322.0, cy=236.0, k1=-0.12, k2=0.03, p1=0.001,
                p2=-0.0008, k3=-0.004, lean=-0.03)
    return Camera(**{**base, **kw})


def test_projection_is_opencvs_and_the_plane_inverts_it():
    cam = _camera()
    rng = np.random.default_rng(1)
    world = np.column_stack([rng.uniform(0, 2, 300), rng.uniform(1, 3, 300),
                             rng.uniform(0, 0.3, 300)])
    px, front = cam.project(world)
    assert front.all()
    rvec, _ = cv2.Rodrigues(cam.rotation.T)
    tvec = -cam.rotation.T @ np.asarray(cam.position)
    ref, _ = cv2.projectPoints(world, rvec, tvec, cam.intrinsics, cam.distortion)
    np.testing.assert_allclose(px, ref.reshape(-1, 2), atol=1e-9)
    flat = world.copy()
    flat[:, 2] = 0.04
    np.testing.assert_allclose(cam.to_plane(cam.project(flat)[0], 0.04), flat[:, :2], atol=1e-9)


def test_a_few_points_undistort_in_python_floats_to_the_bit_of_the_arrays(monkeypatch):
    rng = np.random.default_rng(4)
    cameras = [_camera(), _camera(k1=0.2, k2=-0.05, p1=-0.003, p2=0.002, k3=0.01)]
    sets = [rng.uniform(-0.7, 0.7, shape) for shape in [(1, 2), (4, 2), (3, 4, 2), (16, 4, 2)]]
    few = [[cam.undistort(points) for points in sets] for cam in cameras]
    monkeypatch.setattr(model, "FEW_POINTS", 0)
    arrays = [[cam.undistort(points) for points in sets] for cam in cameras]
    for by_floats, by_arrays in zip(few, arrays, strict=True):
        for a, b in zip(by_floats, by_arrays, strict=True):
            assert a.shape == b.shape and np.array_equal(a, b)
    assert not np.array_equal(few[0][1], sets[1])


def test_mounting_angles_invert_the_rotation():
    cam = _camera()
    np.testing.assert_allclose(mounting_angles(cam.rotation), (cam.yaw, cam.tilt, cam.lean),
                               atol=1e-12)


def test_default_tolerances_leave_the_true_cameras_the_nominal_ones():
    setup = setup_of({}, "t.toml")
    assert setup.true_cameras == setup.cameras
    assert setup.parameters == "nominal"


def test_true_cameras_lie_within_the_tolerances_and_repeat_with_the_seed():
    setup = setup_of(LAB, "t.toml")
    again = setup_of(LAB, "t.toml")
    other = setup_of({**LAB, "tolerance": {**LAB["tolerance"], "seed": 4}}, "t.toml")
    assert setup.true_cameras == again.true_cameras != other.true_cameras
    for true, nominal in zip(setup.true_cameras, setup.cameras, strict=True):
        assert true != nominal
        assert abs(true.fx / nominal.fx - 1) <= 0.02
        assert abs(true.cx - nominal.cx) <= 4 and abs(true.cy - nominal.cy) <= 4
        assert np.all(np.abs(true.distortion - nominal.distortion)
                      <= [0.02, 0.005, 5e-4, 5e-4, 0])
        assert max(abs(a - b) for a, b in zip(true.position, nominal.position, strict=True)) <= 0.02
        for key in ("yaw", "tilt", "lean"):
            assert abs(getattr(true, key) - getattr(nominal, key)) <= math.radians(1.0)
        assert 0.9 <= true.gain <= 1.1


@pytest.mark.parametrize(("table", "words"), [
    ({"distortion": [0.1, 0.0, 0.0]}, "needs 2, 4 or 5 values"),
    ({"tolerance": {"focal": 0.9}}, "cameras.tolerance.focal"),
    ({"tolerance": {"angle": -1.0}}, "cameras.tolerance.angle"),
])
def test_bad_lens_and_tolerance_settings_are_rejected_at_load(table, words):
    with pytest.raises(Exception, match=words.replace(".", r"\.")):
        setup_of(table, "t.toml")


def test_a_folding_lens_is_an_error():
    with pytest.raises(CameraError, match="folds"):
        _camera(k3=-3.0)
