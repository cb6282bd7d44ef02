"""Cameras, markers, renderers and detection (docs/cameras.md)."""

import math

import cv2
import numpy as np
import pytest

from testbed.cameras import (
    Camera,
    CameraError,
    CameraNetwork,
    CameraSetup,
    make_renderer,
)
from testbed.cameras.detect import MarkerDetector, fuse, recover
from testbed.cameras.localizer import RenderedSource
from testbed.cameras.markers import (
    MarkerSpec,
    marker_corners,
    plate_texture,
    pose_from_corners,
    write_marker_assets,
)
from testbed.errors import UsageError
from tests.testbed.cameras.cameras_setup import setup_of

DEFAULT = setup_of({}, "test.toml")


def _camera(**kw):
    base = dict(name="c", position=(1.0, 2.0, 3.0), yaw=0.0, tilt=0.0, width=640, height=480,
                fx=500.0, fy=500.0, cx=319.5, cy=239.5)
    return Camera(**{**base, **kw})


def spread_poses(rng, n, box, gap=0.17):
    """n poses in box (xmin, xmax, ymin, ymax), centres at least ``gap`` apart (robots
    cannot overlap)."""
    out = []
    while len(out) < n:
        p = np.array([rng.uniform(box[0], box[1]), rng.uniform(box[2], box[3])])
        if all(np.linalg.norm(p - q) > gap for q in out):
            out.append(p)
    return np.column_stack([out, rng.uniform(-np.pi, np.pi, n)])


def heading_error(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


# -- the camera model ------------------------------------------------------------------------

def test_a_nadir_camera_projects_like_a_map():
    cam = _camera()
    points = np.array([[1.0, 2.0, 0.0], [1.5, 2.0, 1.0], [1.0, 1.4, 0.0]])
    px, front = cam.project(points)
    assert front.all()
    np.testing.assert_allclose(px, [[319.5, 239.5], [319.5 + 500 * 0.5 / 2, 239.5],
                                    [319.5, 239.5 + 500 * 0.6 / 3]], atol=1e-12)
    turned = _camera(yaw=math.pi / 2)
    px, _ = turned.project(np.array([[1.0, 2.6, 0.0]]))
    np.testing.assert_allclose(px, [[319.5 + 100.0, 239.5]], atol=1e-12)


def test_the_plane_homography_inverts_the_projection_with_tilt_and_distortion():
    cam = _camera(tilt=math.radians(20), yaw=0.7, k1=-0.12, k2=0.02)
    rng = np.random.default_rng(0)
    world = np.column_stack([rng.uniform(0, 2, 200), rng.uniform(1, 3, 200),
                             np.full(200, 0.0425)])
    px, front = cam.project(world)
    assert front.all()
    np.testing.assert_allclose(cam.to_plane(px, 0.0425), world[:, :2], atol=1e-9)
    plain = _camera()
    h = plain.intrinsics @ plain.plane_homography(0.0425)
    q = np.column_stack([world[:, :2], np.ones(200)]) @ h.T
    np.testing.assert_allclose(q[:, :2] / q[:, 2:], plain.project(world)[0], atol=1e-9)


def test_the_default_grid_covers_the_arena_with_overlap_and_big_enough_markers():
    assert len(DEFAULT.cameras) == 4
    assert all((c.width, c.height, c.position[2]) == (640, 480, 3.0) for c in DEFAULT.cameras)
    r = 0.08
    cover = DEFAULT.network.coverage((r, 4.8 - r, r, 5.4 - r), DEFAULT.marker.height,
                                     DEFAULT.marker.half_diagonal)
    assert cover.views.min() >= 1 and cover.views.max() == 4
    assert (cover.views >= 2).mean() > 0.05
    assert (cover.scale * DEFAULT.marker.marker_size).min() >= 15.0
    assert 0.08 <= DEFAULT.marker.marker_size <= 0.09


@pytest.mark.parametrize("table, words", [
    ({"grid": [1, 1]}, "spans only"),
    ({"units": [{"position": [1.2, 1.35, 3.0], "fov": 50.0}]}, "(100% blind)"),
    ({"units": [{"position": [2.4, 2.7, 0.02], "fov": 50.0}]}, "no camera sees"),
    ({"units": [{"position": [2.4, 2.7, 3.0], "fov": 200.0}]}, "cameras.units[0].fov"),
    ({"units": [{"position": [2.4, 2.7, 3.0], "distortion": [-2.0, 0.0]}]}, "folds"),
    ({"units": [{"position": [2.4, 2.7, 3.0], "zoom": 2}]}, "cameras.units[0].zoom"),
    ({"units": [{"position": [2.4, 2.7]}]}, "cameras.units[0].position"),
    ({"units": [{"position": [2.4, 2.7, 3.0]}], "grid": [2, 2]}, "key 'cameras.grid' belongs "
                                                                  "to the grid layout"),
    ({"units": []}, "key 'cameras.units' needs at least one camera table"),
    ({"marker_size": 0.12}, "cameras.marker_size"),
    ({"renderer": "egl"}, "key 'cameras.renderer' is not a setting"),
    ({"rate": 0.0}, "cameras.rate"),
    ({"resolution": [640]}, "cameras.resolution"),
])
def test_bad_camera_sets_are_rejected_with_the_file_and_key(table, words):
    with pytest.raises(UsageError) as err:
        setup_of(table, "lab.toml")
    assert "lab.toml" in str(err.value) and words in str(err.value)


def test_the_coverage_error_says_which_part_no_camera_sees():
    left_half = {"units": [{"position": [1.2, 1.35, 3.0], "yaw": 90.0, "fov": 47.9},
                           {"position": [1.2, 4.05, 3.0], "yaw": 90.0, "fov": 47.9}]}
    with pytest.raises(UsageError) as err:
        setup_of(left_half, "lab.toml")
    text = str(err.value)
    assert "of the floor the robots can reach" in text
    tiles = [part.split(" m (")[0] for part in text.split(": ")[-1].split(", ")]
    # every blind part named lies in the right half, which no camera sees
    assert tiles and all(float(t.split()[1].split("-")[0]) >= 1.6 for t in tiles)


def test_impossible_cameras_are_errors():
    with pytest.raises(CameraError, match="resolution"):
        _camera(width=8)
    with pytest.raises(CameraError, match="tilt"):
        _camera(tilt=math.radians(80))


# -- markers ---------------------------------------------------------------------------------

def test_marker_corners_give_the_pose_back_exactly():
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(0, 4, 50), rng.uniform(0, 5, 50),
                             rng.uniform(-np.pi, np.pi, 50)])
    corners = marker_corners(poses, DEFAULT.marker)
    assert corners.shape == (50, 4, 3)
    np.testing.assert_allclose(corners[..., 2], DEFAULT.marker.height)
    back = pose_from_corners(corners[..., :2])
    np.testing.assert_allclose(back[:, :2], poses[:, :2], atol=1e-12)
    assert heading_error(back[:, 2], poses[:, 2]).max() < 1e-12


def test_plate_textures_decode_to_their_id_with_the_top_edge_forward():
    detector = MarkerDetector(50)
    for i in (0, 7, 49):
        texture = plate_texture(i, DEFAULT.marker, 200)
        found = detector.detect(texture)
        assert found.ids.tolist() == [i]
        top_left, top_right = found.corners[0, 0], found.corners[0, 1]
        assert top_left[1] < 50 and top_right[1] < 50 and top_left[0] < top_right[0]
    with pytest.raises(ValueError, match="DICT_4X4_50"):
        plate_texture(50, DEFAULT.marker)


def test_the_obj_quad_maps_the_whole_texture_onto_the_plate(tmp_path):
    quad, textures = write_marker_assets(tmp_path, 3, DEFAULT.marker)
    lines = quad.read_text().splitlines()
    v = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("v ")])
    vt = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("vt ")])
    half = DEFAULT.marker.plate_size / 2
    np.testing.assert_allclose(np.abs(v[:, :2]), half)
    assert sorted(map(tuple, vt)) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    forward = v[:, 0] > 0
    np.testing.assert_allclose(vt[forward, 1], 1.0)  # the texture's top row faces +x
    assert [cv2.imread(str(t), cv2.IMREAD_GRAYSCALE).shape for t in textures] == [(400, 400)] * 3


def test_fusion_is_the_weighted_mean_with_headings_on_the_circle():
    ids = np.array([1, 1, 0])
    poses = np.array([[1.0, 2.0, np.pi - 0.1], [1.3, 2.3, -np.pi + 0.1], [5.0, 5.0, 0.5]])
    fused, views = fuse(3, ids, poses, np.array([1.0, 2.0, 1.0]))
    assert views.tolist() == [1, 2, 0]
    np.testing.assert_allclose(fused[1, :2], [1.2, 2.2])
    # the direction of the weighted sum of unit vectors, across the +-pi cut
    assert heading_error(fused[1, 2], np.pi + np.arctan(np.tan(0.1) / 3)) < 1e-12
    np.testing.assert_allclose(fused[0], poses[2])


# -- rendered frames -------------------------------------------------------------------------

def _rendered_errors(mode, setup, frames, n, seed=3):
    """Per-robot errors of the rendered source over random frames in camera 0's view; the
    localizer's prior is off by a few cm, as when it tracks a moving robot."""
    rng = np.random.default_rng(seed)
    source = RenderedSource(setup, make_renderer(mode, setup, n, np.random.default_rng(1)), n)
    cam = setup.cameras[0]
    pos, head, missed, seen = [], [], 0, 0
    for _ in range(frames):
        poses = spread_poses(rng, n, (0.15, 2.35, 0.15, 2.65))
        prior = poses + np.column_stack([rng.normal(0, 0.03, (n, 2)), np.zeros(n)])
        found = source.sightings(poses, [0], prior, np.ones(n, dtype=bool))
        image = source.frames[0]
        assert image.dtype == np.uint8 and image.shape[:2] == (cam.height, cam.width)
        in_view = [i for i in range(n) if cam.sees(marker_corners(poses[i:i + 1],
                                                                    setup.marker)[0], 1).all()]
        seen += len(in_view)
        missed += len(set(in_view) - set(found.ids.tolist()))
        est, _ = recover(cam, found.corners, setup.marker.height)
        pos += list(np.linalg.norm(est[:, :2] - poses[found.ids, :2], axis=1))
        head += list(heading_error(est[:, 2], poses[found.ids, 2]))
    source.close()
    return np.array(pos), np.degrees(head), missed, seen


def test_planar_frames_locate_every_robot_in_view_to_millimetres():
    pos, head, missed, seen = _rendered_errors("planar", DEFAULT, 25, 12)
    assert seen > 200 and missed == 0
    assert pos.max() < 0.005 and head.max() < 3.0
    assert pos.mean() < 0.001


def test_pybullet_frames_locate_every_robot_in_view_to_millimetres():
    pos, head, missed, seen = _rendered_errors("pybullet", DEFAULT, 8, 12)
    assert seen > 70 and missed == 0
    assert pos.max() < 0.005 and head.max() < 3.0


def test_planar_frames_through_a_distorted_tilted_lens():
    cam = Camera("lens", (1.2, 1.35, 2.6), math.pi / 2, math.radians(4), 640, 480, 470.0, 470.0,
                 319.5, 239.5, k1=-0.08, k2=0.01, noise=2.0)
    setup = CameraSetup(CameraNetwork((cam,), 30.0), DEFAULT.marker)
    pos, head, missed, seen = _rendered_errors("planar", setup, 10, 12)
    assert seen > 60 and missed == 0
    assert pos.max() < 0.005 and head.max() < 3.0


def test_frames_show_the_floor_walls_and_robots():
    renderer = make_renderer("planar", DEFAULT, 1, np.random.default_rng(0))
    empty = renderer.render(0, np.array([[-5.0, -5.0, 0.0]]))
    assert empty.shape == (480, 640)
    # camera 0's corner beyond the arena's edge shows the wall, its centre the floor
    assert empty[240, 320] > 180 and empty[5, 5] < 140
    with pytest.raises(ValueError, match="marker_size"):
        MarkerSpec(0.11, 0.10, DEFAULT.marker.height)
