"""Calibration from rendered ChArUco boards, and the localizer that knows only it
(docs/cameras.md "Calibration")."""

import csv
import json
import math
import shutil
import subprocess
from html.parser import HTMLParser

import cv2
import imageio_ffmpeg
import numpy as np
import pytest

from testbed.cameras.boards import rendered_views
from testbed.cameras.calibrate import GOALS, calibrate_setup
from testbed.cameras.calibration_file import read_calibration
from testbed.cameras.calibration_quality import lab_overrides, marker_errors
from testbed.cameras.footage import read_footage
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario
from tests.cli_checks import cli, one_line
from tests.testbed.cameras.cameras_setup import setup_of
from tests.testbed.cameras.test_camera_model import LAB

LAB_SET = lab_overrides()


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """The lab's cameras (LAB), their calibration from 30 rendered views each, its file."""
    setup = setup_of(LAB, "t.toml")
    calibration, summary = calibrate_setup(setup, 30, seed=0)
    path = tmp_path_factory.mktemp("calibration") / "calibration.json"
    path.write_text(json.dumps(calibration))
    return setup, calibration, summary, path


def test_calibration_recovers_the_true_cameras_within_the_goals(lab):
    setup, calibration, summary, path = lab
    assert [c["name"] for c in calibration["cameras"]] == [c.name for c in setup.cameras]
    for key, goal in GOALS.items():
        assert summary[key] <= goal, (key, summary[key])
        assert summary["goals"][key]["met"]
    assert summary["rotation_error_deg"] < 0.2
    for entry, true in zip(calibration["cameras"], setup.true_cameras, strict=True):
        assert (entry["width"], entry["height"]) == (true.width, true.height)
        assert entry["distortion_model"] == "plumb_bob" and len(entry["D"]) == 5
    # lens, intrinsics and pose together: where each pixel looks on the markers' plane
    u, v = np.meshgrid(np.linspace(0, 639, 33), np.linspace(0, 479, 25))
    pixels = np.stack([u, v], -1)
    for fitted, true in zip(read_calibration(path), setup.true_cameras, strict=True):
        off = np.linalg.norm(fitted.to_plane(pixels, setup.marker.height)
                             - true.to_plane(pixels, setup.marker.height), axis=-1)
        # (the extreme corners, where no held board reached, are extrapolated: up to 8 mm)
        assert np.sqrt(np.mean(off**2)) < 1.5e-3 and off.max() < 1e-2, (off.mean(), off.max())


def test_calibrated_markers_are_as_good_as_true_ones_and_uncorrected_ones_worse(lab):
    setup, _, _, path = lab
    calibrated = setup_of({**LAB, "calibration": str(path)}, "t.toml")
    assert calibrated.parameters.startswith("calibration") and calibrated.truth is not None
    true_pos, true_head = marker_errors(setup, setup.true_cameras)
    cal_pos, cal_head = marker_errors(setup, calibrated.cameras)
    nominal_pos, _ = marker_errors(setup, setup.cameras)
    assert true_pos.mean() < 0.5e-3 and true_head.mean() < 0.5
    assert cal_pos.mean() <= 1.5 * true_pos.mean() and cal_head.mean() <= 1.5 * true_head.mean()
    # nominal parameters of a lens and mounting that are off: centimetres, shown not hidden
    assert nominal_pos.mean() > 10 * cal_pos.mean() and nominal_pos.mean() > 0.005


def test_on_the_default_network_calibrated_markers_are_within_1_5x_of_true_ones(tmp_path):
    setup = setup_of({}, "t.toml")
    calibration, summary = calibrate_setup(setup, 30, seed=0)
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(calibration))
    true_pos, true_head = marker_errors(setup, setup.true_cameras, frames=40)
    cal_pos, cal_head = marker_errors(setup, read_calibration(path), frames=40)
    assert true_pos.mean() < 0.2e-3 and true_head.mean() < 0.3
    assert cal_pos.mean() <= 1.5 * true_pos.mean() and cal_head.mean() <= 1.5 * true_head.mean()


def test_a_run_says_which_camera_parameters_its_localizer_knew(lab, tmp_path):
    _, _, _, path = lab
    base = ["duration=2", 'localizer.mode="analytic"', *LAB_SET]
    runs = {}
    for name, extra in (("nominal", []), ("calibrated", [f'cameras.calibration="{path}"'])):
        runs[name] = execute(load_scenario("arena-star-analytic", base + extra),
                             tmp_path / name, figures=False)
        run = np.load(tmp_path / name / "run.npz")
        runs[name]["error"] = np.linalg.norm(run["measured_xy"] - run["true_xy"], axis=-1).mean()
    assert runs["nominal"]["camera_parameters"] == "nominal (no calibration)"
    assert runs["calibrated"]["camera_parameters"] == f"calibration {path}"
    assert runs["calibrated"]["error"] < 2e-3 < runs["nominal"]["error"]


def test_bad_calibration_inputs_are_one_line_and_exit_2(lab, tmp_path, capsys):
    _, calibration, _, path = lab
    code, err = cli(["calibrate", "arena-star-planar", "--out", tmp_path / "few", "--views", 3],
                    capsys)
    assert code == 2 and not (tmp_path / "few").exists()
    one_line(err, "cam0", "found in 3 of 3 views", "fewer than the 8")
    images = tmp_path / "blank"
    for name in ("cam0", "cam1", "cam2", "cam3"):
        for part in ("held", "floor"):
            (images / name / part).mkdir(parents=True)
        for i in range(3):
            cv2.imwrite(str(images / name / "held" / f"{i}.png"), np.full((480, 640), 128,
                                                                          np.uint8))
    (images / "survey.json").write_text("{}")
    code, err = cli(["calibrate", "arena-star-planar", "--out", tmp_path / "none", "--images",
                     images], capsys)
    assert code == 2 and not (tmp_path / "none").exists()
    one_line(err, "cam0", "no board found")
    code, err = cli(["run", "arena-star-analytic", "--set", "duration=0.5", "--set",
                     "cameras.grid=[3,2]", "--set", f'cameras.calibration="{path}"', "--out",
                     tmp_path / "other", "--quiet"], capsys)
    assert code == 2 and not (tmp_path / "other").exists()
    one_line(err, "cameras.calibration", "calibrates cameras cam0", "the scenario has")
    shifted = json.loads(json.dumps(calibration))
    shifted["cameras"][0]["translation"][0] += 1.0
    (tmp_path / "moved.json").write_text(json.dumps(shifted))
    code, err = cli(["run", "arena-star-analytic", "--set", "duration=0.5", "--set",
                     f'cameras.calibration="{tmp_path / "moved.json"}"', "--out",
                     tmp_path / "moved", "--quiet"], capsys)
    assert code == 2 and not (tmp_path / "moved").exists()
    one_line(err, "cameras.calibration", "from its place in the scenario")


def test_localize_on_a_runs_own_footage_reproduces_its_measured_poses(lab, tmp_path, capsys):
    _, _, _, path = lab
    run, out = tmp_path / "run", tmp_path / "poses"
    code, err = cli(["run", "arena-star-planar", "--set", "duration=1.5", *sum(
        (["--set", s] for s in [*LAB_SET, f'cameras.calibration="{path}"']), []), "--footage",
        "--out", run, "--quiet", "--no-report"], capsys)
    assert code == 0, err
    code, err = cli(["localize", run / "footage.mkv", "--calibration", path, "--out", out,
                     "--quiet"], capsys)
    assert code == 0, err
    measured, poses = np.load(run / "run.npz"), np.load(out / "poses.npz")
    np.testing.assert_allclose(poses["t"], measured["t"], atol=1e-9)  # capture = control times
    np.testing.assert_array_equal(poses["fresh"], measured["localizer_fresh"])
    np.testing.assert_array_equal(poses["xy"], measured["measured_xy"])
    threads = cv2.getNumThreads()
    code, err = cli(["localize", run, "--calibration", path, "--out", tmp_path / "dir",
                     "--quiet"], capsys)  # the run directory names its video
    assert code == 0, err
    assert cv2.getNumThreads() == threads  # one thread while it localized, then as it was
    np.testing.assert_array_equal(np.load(tmp_path / "dir" / "poses.npz")["xy"], poses["xy"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cpu_seconds"] > 0 and summary["wall_seconds"] > 0
    assert summary["realtime_factor"] == summary["footage_seconds"] / summary["wall_seconds"]
    # footage in FFV1, the codec of earlier versions, is read as well
    ffv1 = tmp_path / "ffv1"
    ffv1.mkdir()
    shutil.copy(run / "footage.json", ffv1 / "footage.json")
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(run / "footage.mkv"),
                    "-c:v", "ffv1", "-pix_fmt", "gray", str(ffv1 / "footage.mkv")], check=True)
    code, err = cli(["localize", ffv1, "--calibration", path, "--out", tmp_path / "from-ffv1",
                     "--quiet"], capsys)
    assert code == 0, err
    np.testing.assert_array_equal(np.load(tmp_path / "from-ffv1" / "poses.npz")["xy"],
                                  poses["xy"])
    # a colour video (as a real camera's) is read converted to grey by ffmpeg: the same frames
    # within the rounding of grey -> YUV -> grey
    colour = tmp_path / "colour"
    colour.mkdir()
    shutil.copy(run / "footage.json", colour / "footage.json")
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(run / "footage.mkv"),
                    "-c:v", "ffv1", "-pix_fmt", "yuv444p", str(colour / "footage.mkv")], check=True)
    grey, from_colour = read_footage(run), read_footage(colour)
    for (t, a), (t_colour, b) in zip(grey.frames(), from_colour.frames(), strict=True):
        assert t == t_colour and a.keys() == b.keys()
        for k in a:
            assert a[k].shape == b[k].shape
            assert np.abs(a[k].astype(int) - b[k]).max() <= 2
    header = (out / "poses.csv").read_text().splitlines()[0]
    assert header == "t_s,robot,x_m,y_m,heading_rad,fresh,views"
    # the same footage as a folder of images with footage.json
    folder = tmp_path / "images"
    folder.mkdir()
    sidecar = json.loads((run / "footage.json").read_text())
    footage = read_footage(run / "footage.mkv")
    frames = []
    for k, (t, images) in enumerate(footage.frames()):
        files = {}
        for index, image in images.items():
            name = f"{k:04d}-{footage.names[index]}.png"
            cv2.imwrite(str(folder / name), image)
            files[footage.names[index]] = name
        frames.append({"t": t, "images": files})
    (folder / "footage.json").write_text(json.dumps({**sidecar, "video": None,
                                                     "frames": frames}))
    code, err = cli(["localize", folder, "--calibration", path, "--out", tmp_path / "again",
                     "--quiet"], capsys)
    assert code == 0, err
    np.testing.assert_array_equal(np.load(tmp_path / "again" / "poses.npz")["xy"], poses["xy"])


def test_bad_footage_is_one_line_and_exit_2(lab, tmp_path, capsys):
    _, calibration, _, path = lab
    run = tmp_path / "run"
    assert cli(["run", "arena-star-planar", "--set", "duration=0.3", "--footage", "--out", run,
                "--quiet", "--no-report"], capsys)[0] == 0
    stamped = run / "footage.json"
    stamped.rename(tmp_path / "kept.json")
    code, err = cli(["localize", run / "footage.mkv", "--calibration", path, "--out",
                     tmp_path / "a", "--quiet"], capsys)
    assert code == 2 and not (tmp_path / "a").exists()
    one_line(err, "footage.mkv", "without time stamps")
    (tmp_path / "kept.json").rename(stamped)
    other = {**calibration, "cameras": calibration["cameras"][:2]}
    (tmp_path / "two.json").write_text(json.dumps(other))
    code, err = cli(["localize", run / "footage.mkv", "--calibration", tmp_path / "two.json",
                     "--out", tmp_path / "b", "--quiet"], capsys)
    assert code == 2 and not (tmp_path / "b").exists()
    one_line(err, "--calibration", "calibrates cameras cam0 (640 x 480), cam1", "cam3")
    code, err = cli(["run", "arena-star-analytic", "--set", "duration=0.3", "--footage",
                     "--out", tmp_path / "c", "--quiet"], capsys)
    assert code == 2 and not (tmp_path / "c").exists()
    one_line(err, "--footage", "rendered localizer mode", "'analytic'")


def test_the_calibration_study_shows_what_each_part_of_the_calibration_is_worth(tmp_path,
                                                                                 capsys):
    code, err = cli(["calibration-study", "--duration", "1", "--views", "8", "--out",
                     tmp_path / "study", "--quiet"], capsys)
    assert code == 0, err
    with open(tmp_path / "study" / "study.csv") as fh:
        rows = {r["case"]: r for r in csv.DictReader(fh)}
    error = {case: float(r["position_error_mean"]) for case, r in rows.items()}
    assert list(error) == ["true parameters", "calibrated, 8 views",
                           "8 views, distortion uncorrected", "8 views, mounting uncalibrated",
                           "nominal (no calibration)"]
    assert error["true parameters"] < error["calibrated, 8 views"] < 2e-3
    assert 5 * error["calibrated, 8 views"] < error["8 views, distortion uncorrected"]
    assert error["8 views, distortion uncorrected"] < error["nominal (no calibration)"]
    assert float(rows["calibrated, 8 views"]["views"]) == 8
    assert (tmp_path / "study" / "study.png").stat().st_size > 0
    assert (tmp_path / "study" / "calibration-8.json").is_file()
    page = _Page()
    page.feed((tmp_path / "study" / "report.html").read_text())
    assert page.th[:2] == ["parameters", "views"] and "RMS (px)" in page.th
    assert "marker position error mean / p95 (mm)" in page.th and "straddle (%)" in page.th
    assert [row[0][0] for row in page.rows] == list(rows), "a row per case, in order"
    marker = page.th.index("marker position error mean / p95 (mm)")
    for (case, r), row in zip(rows.items(), page.rows, strict=True):
        text, kind = row[marker]
        assert kind == "num", (case, "right-aligned")
        assert float(text.split(" / ")[0]) == pytest.approx(
            1e3 * float(r["position_error_mean"]), abs=0.005), case
    assert page.images == ["study.png"]
    assert "calibration-study" in page.provenance
    code, err = cli(["report", tmp_path / "study", "--figures"], capsys)
    assert code == 2
    one_line(err, "--figures", "study")
    code, err = cli(["calibration-study", "--views", "eight"], capsys)
    assert code == 2
    one_line(err, "--views", "comma-separated")


class _Page(HTMLParser):
    """A report page's table (headings, rows of (text, class) cells), its images' sources and
    its provenance block's text."""

    def __init__(self):
        super().__init__()
        self.th, self.rows, self.images, self.provenance, self._in = [], [], [], "", None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr":
            self._row = []
        elif tag in ("th", "td"):
            self._in = tag
            self._cell = ["", attrs.get("class")]
        elif tag == "img":
            self.images.append(attrs["src"])
        elif tag == "dl" and attrs.get("id") == "provenance":
            self._in = "dl"

    def handle_endtag(self, tag):
        if tag == "th":
            self.th.append(self._cell[0])
        elif tag == "td":
            self._row.append(tuple(self._cell))
        elif tag == "tr" and self._row:
            self.rows.append(self._row)
        if tag in ("th", "td", "dl"):
            self._in = None

    def handle_data(self, data):
        if self._in in ("th", "td"):
            self._cell[0] += data
        elif self._in == "dl":
            self.provenance += data


def test_calibrate_reads_real_images_as_it_renders_them(tmp_path, capsys):
    setup = setup_of(LAB, "t.toml")
    folder, survey = tmp_path / "images", {}
    rngs = np.random.default_rng(0).spawn(len(setup.cameras))
    for true, nominal, rng in zip(setup.true_cameras, setup.cameras, rngs, strict=True):
        held, floor, places = rendered_views(true, nominal, 10, rng)
        for part, images in (("held", held), ("floor", floor)):
            (folder / nominal.name / part).mkdir(parents=True)
            for k, image in enumerate(images):
                cv2.imwrite(str(folder / nominal.name / part / f"{k:02d}.png"), image)
        survey[nominal.name] = {f"{k:02d}": [x, y, math.degrees(yaw)]
                                for k, (x, y, yaw) in enumerate(places)}
    (folder / "survey.json").write_text(json.dumps(survey))
    code, err = cli(["calibrate", "arena-star-planar", "--images", folder, "--out",
                     tmp_path / "real", *sum((["--set", s] for s in LAB_SET), [])], capsys)
    assert code == 0, err
    real = json.loads((tmp_path / "real" / "calibration.json").read_text())
    rendered, _ = calibrate_setup(setup, 10, seed=0)
    for a, b in zip(real["cameras"], rendered["cameras"], strict=True):
        np.testing.assert_allclose(a["K"], b["K"], rtol=1e-9)
        np.testing.assert_allclose(a["translation"], b["translation"], atol=1e-6)
    summary = json.loads((tmp_path / "real" / "summary.json").read_text())
    assert summary["source"] == "images" and "focal_error_rel" not in summary
