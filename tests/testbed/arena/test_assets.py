"""The shipped assets/ folder (assets/README.md): its files are what the parameters give, the
URDF has the robot's dimensions, worlds load it for the defaults and their own files otherwise,
and ``testbed assets --check`` tells when it is out of date."""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pybullet as p
import pytest

from robots.drive.msrv1 import MSRV1
from testbed.arena.assets import URDF_FILE, ScratchDir, robot_urdf_file, shipped_assets
from testbed.cameras.bullet import SHIPPED_MARKER, PyBulletRenderer, marker_files
from testbed.cameras.layout import CameraSetup
from testbed.cameras.markers import MAX_MARKERS, QUAD_FILE, MarkerSpec, dictionary, texture_file
from testbed.cameras.model import Camera, CameraNetwork
from testbed.cli import main
from testbed.commands.assets import README, write_assets
from testbed.flows import SaddleFlow
from testbed.sim.pybullet_sim import PyBulletSimulator

SHIPPED = shipped_assets()


@pytest.fixture
def tmp_root(tmp_path, monkeypatch):
    """Temporary folders of the code under test are made in ``tmp_path``, to be counted."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path


def test_the_shipped_files_are_byte_for_byte_what_the_parameters_give(tmp_path):
    written = write_assets(tmp_path)
    shipped = sorted(path.name for path in SHIPPED.iterdir() if path.name != README)
    assert shipped == sorted(path.name for path in written)
    assert len(written) == 2 + MAX_MARKERS  # the URDF, the quad, a texture per dictionary id
    for path in written:
        assert (SHIPPED / path.name).read_bytes() == path.read_bytes(), path.name


def test_the_shipped_urdf_has_the_msrv1_dimensions():
    robot = MSRV1()
    root = ET.parse(SHIPPED / URDF_FILE).getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    joints = {joint.get("name"): joint for joint in root.iter("joint")}
    for side in ("left", "right"):
        sphere = links[f"{side}_wheel"].find("collision/geometry/sphere")
        assert float(sphere.get("radius")) == robot.wheel_radius == 0.02
    left, right = (float(joints[f"{side}_wheel_joint"].find("origin").get("xyz").split()[1])
                   for side in ("left", "right"))
    assert left == -right and left - right == pytest.approx(robot.track, abs=1e-12)
    box = [float(v) for v in links["chassis"].find("collision/geometry/box").get("size").split()]
    assert box == [robot.chassis_length, robot.chassis_width, robot.chassis_height]
    assert box[:2] == [0.12, 0.10]
    # the plate's top face stands plate_top_height above the floor, the axle axle_height above it
    plate_z = float(joints["top_plate_joint"].find("origin").get("xyz").split()[2])
    assert plate_z + robot.plate_thickness / 2 + robot.axle_height == pytest.approx(
        robot.plate_top_height, abs=1e-9)


def test_the_shipped_quad_is_the_plate_and_each_texture_is_its_own_marker():
    vertices = np.array([[float(v) for v in line.split()[1:]]
                         for line in (SHIPPED / QUAD_FILE).read_text().splitlines()
                         if line.startswith("v ")])
    half = MSRV1().plate_size / 2
    assert np.allclose(np.abs(vertices[:, :2]), half, atol=1e-12) and np.all(vertices[:, 2] == 0)
    detector = cv2.aruco.ArucoDetector(dictionary())
    for i in range(MAX_MARKERS):
        texture = cv2.imread(str(SHIPPED / texture_file(i)), cv2.IMREAD_GRAYSCALE)
        assert texture.shape == (50, 50)
        _, ids, _ = detector.detectMarkers(cv2.copyMakeBorder(
            texture, 20, 20, 20, 20, cv2.BORDER_CONSTANT, value=255))
        assert ids is not None and ids.ravel().tolist() == [i]


def test_the_default_robot_loads_the_shipped_urdf_and_another_one_its_own(tmp_root):
    flow = SaddleFlow()
    shipped = PyBulletSimulator(flow, 1)
    assert list(tmp_root.iterdir()) == []
    bigger = PyBulletSimulator(flow, 1, robot=MSRV1(wheel_radius=0.025))
    (scratch,) = tmp_root.iterdir()
    for sim, radius in ((shipped, 0.02), (bigger, 0.025)):
        sim.reset(np.array([[2.4, 2.7, 0.0]]), 0.0)
        wheel = p.getCollisionShapeData(sim.bodies[0], 0, physicsClientId=sim.client)[0]
        assert wheel[3][0] == pytest.approx(radius)  # a sphere's dimensions start with its radius
        sim.close()
    assert not scratch.exists()


def test_the_default_marker_loads_the_shipped_files_and_another_size_its_own(tmp_root):
    scratch = ScratchDir()
    quad, textures = marker_files(MarkerSpec.on(MSRV1(), SHIPPED_MARKER.marker_size), 3, scratch)
    assert quad == SHIPPED / QUAD_FILE and textures == [SHIPPED / texture_file(i) for i in range(3)]
    assert list(tmp_root.iterdir()) == []
    quad, textures = marker_files(MarkerSpec.on(MSRV1(), 0.07), 3, scratch)
    assert {path.parent for path in (quad, *textures)} == {scratch.path}
    assert (quad.read_bytes() == (SHIPPED / QUAD_FILE).read_bytes()  # the plate is the same
            and textures[0].read_bytes() != (SHIPPED / texture_file(0)).read_bytes())
    scratch.close()
    assert list(tmp_root.iterdir()) == []


def _marker_side(marker_size: float) -> float:
    """Mean side (px) of marker 0 found in a PyBullet frame of one robot seen from 1 m above."""
    camera = Camera("top", (2.4, 2.7, 1.0), 0.0, 0.0, 640, 480, 800.0, 800.0, 319.5, 239.5)
    setup = CameraSetup(CameraNetwork((camera,), 30.0), MarkerSpec.on(MSRV1(), marker_size))
    renderer = PyBulletRenderer(setup, 1, np.random.default_rng(0))
    frame = renderer.render(0, np.array([[2.4, 2.7, 0.3]]))
    renderer.close()
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary()).detectMarkers(
        cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [0]
    return float(np.linalg.norm(np.diff(corners[0][0], axis=0, append=corners[0][0][:1]),
                                axis=1).mean())


def test_rendered_frames_draw_the_shipped_marker_and_a_written_one_at_their_sizes(tmp_root):
    shipped, smaller = _marker_side(SHIPPED_MARKER.marker_size), _marker_side(0.07)
    # pinhole: 800 px focal length over the depth from the camera to the marker face
    depth = 1.0 - SHIPPED_MARKER.height
    assert shipped == pytest.approx(800 * SHIPPED_MARKER.marker_size / depth, rel=0.02)
    assert smaller == pytest.approx(800 * 0.07 / depth, rel=0.02)
    assert list(tmp_root.iterdir()) == []  # the written textures went with their renderer


def test_robot_urdf_file_writes_other_robots_into_the_scratch_folder(tmp_root):
    scratch = ScratchDir()
    assert robot_urdf_file(MSRV1(), scratch) == SHIPPED / URDF_FILE
    urdf = robot_urdf_file(MSRV1(track=0.1), scratch)
    assert urdf.parent == scratch.path and 'xyz="0 0.05 0"' in urdf.read_text()
    scratch.close()
    assert list(tmp_root.iterdir()) == []


def test_check_passes_on_the_shipped_folder_and_names_every_file_out_of_date(tmp_path, capsys):
    assert main(["assets", "--check"]) == 0
    assert main(["assets", "--dir", str(tmp_path)]) == 0
    assert main(["assets", "--check", "--dir", str(tmp_path)]) == 0
    (tmp_path / texture_file(7)).write_bytes(b"not a png")
    (tmp_path / QUAD_FILE).unlink()
    (tmp_path / "marker_50.png").write_bytes(b"")
    capsys.readouterr()
    assert main(["assets", "--check", "--dir", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert f"{texture_file(7)}: differs" in out and f"{QUAD_FILE}: missing" in out
    assert "marker_50.png: not written" in out and "3 file(s)" in out
    assert main(["assets", "--dir", str(tmp_path)]) == 0  # rewrites the two, names the third
    assert "marker_50.png: not written" in capsys.readouterr().out
    assert (tmp_path / QUAD_FILE).read_bytes() == (SHIPPED / QUAD_FILE).read_bytes()


def test_a_wheel_carries_the_folder_and_the_package_installed_from_it_loads_it(tmp_path):
    root = Path(__file__).resolve().parents[3]
    source = tmp_path / "source"
    shutil.copytree(root, source, ignore=shutil.ignore_patterns(
        ".venv", ".git", "runs", "build", "*.egg-info", "__pycache__", ".*_cache"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                    str(tmp_path / "dist"), str(source)], check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        carried = {name.rsplit("/", 1)[1]: archive.read(name) for name in names
                   if ".data/data/share/lcs-testbed/assets/" in name}
    assert carried == {path.name: path.read_bytes() for path in SHIPPED.iterdir()}
    assert not any(name.startswith("assets/") for name in names)  # no top-level name taken
    # installed into an environment of its own (never with --prefix from this one: pip would
    # uninstall this environment's copy), which borrows only the dependencies of this one
    env = tmp_path / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True)
    python = env / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q",
                    "--no-deps", str(wheel)], check=True, capture_output=True)
    (site,) = env.glob("lib/python*/site-packages")
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    script = ("import numpy as np; from testbed.arena.assets import shipped_assets; "
              "from testbed.flows import SaddleFlow; "
              "from testbed.sim.pybullet_sim import PyBulletSimulator; "
              "sim = PyBulletSimulator(SaddleFlow(), 1); "
              "sim.reset(np.array([[2.4, 2.7, 0.0]]), 0.0); sim.close(); print(shipped_assets())")
    done = subprocess.run([str(python), "-c", script], cwd=tmp_path, check=True,
                          capture_output=True, text=True)
    installed = (env / "share" / "lcs-testbed" / "assets").resolve()
    assert Path(done.stdout.splitlines()[-1]) == installed
