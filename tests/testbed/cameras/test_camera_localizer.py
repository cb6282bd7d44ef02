"""The camera localizer: exact recovery, fusion, loss, latency, drops; runs, CLI and video
(docs/cameras.md)."""

import math

import cv2
import numpy as np
import pytest

from testbed.cameras import (
    AnalyticSource,
    Camera,
    CameraLocalizer,
    CameraNetwork,
    CameraSetup,
)
from testbed.cli import main
from testbed.errors import UsageError
from testbed.run.rundir import execute
from testbed.sensors.localizer import CameraLocalizerSettings
from testbed.settings.scenario import load_scenario
from testbed.studies.localization_study import StudyCase, run_case
from tests.testbed.cameras.cameras_setup import setup_of

DEFAULT = setup_of({}, "test.toml")


def _localizer(setup=DEFAULT, n=3, latency=0.0, dropout=0.0, lost_after=1.0, seed=0):
    rng = np.random.default_rng(seed)
    return CameraLocalizer(AnalyticSource(setup, rng), n,
                           CameraLocalizerSettings(latency=latency, dropout=dropout,
                                                   lost_after=lost_after),
                           np.random.default_rng(seed + 1))


def _random_poses(rng, n):
    return np.column_stack([rng.uniform(0.1, 4.7, n), rng.uniform(0.1, 5.3, n),
                            rng.uniform(-np.pi, np.pi, n)])


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_analytic_mode_without_pixel_noise_recovers_poses_to_a_micrometre():
    lens = Camera("lens", (2.4, 2.7, 4.0), 0.3, math.radians(10), 800, 600, 420.0, 425.0,
                  410.0, 290.0, k1=-0.1, k2=0.015)
    for setup in (DEFAULT, CameraSetup(CameraNetwork((lens,), 30.0), DEFAULT.marker)):
        loc = _localizer(setup, n=20)
        rng = np.random.default_rng(2)
        for k in range(30):
            poses = _random_poses(rng, 20)
            reading = loc.observe(k / 30, poses)
            seen = reading.fresh
            assert seen.sum() >= (20 if setup is DEFAULT else 5)
            assert np.abs(reading.pose[seen, :2] - poses[seen, :2]).max() < 1e-6
            assert np.abs(_wrap(reading.pose[seen, 2] - poses[seen, 2])).max() < 1e-6


def test_a_robot_seen_by_two_cameras_is_fused_from_both():
    setup = setup_of({"pixel_noise": 0.5}, "test.toml")
    overlap = np.array([[2.4, 2.0, 0.4], [1.0, 1.0, 0.0]])
    loc = _localizer(setup, n=2)
    errors = {1: [], 2: []}
    for k in range(200):
        reading = loc.observe(k / 30, overlap)
        assert loc.views.tolist() == [2, 1]
        for i, views in ((0, 2), (1, 1)):
            errors[views].append(reading.pose[i, :2] - overlap[i, :2])
    # two views of about equal weight halve the variance of one
    var = {v: np.mean(np.sum(np.square(e), axis=1)) for v, e in errors.items()}
    assert 0.3 < var[2] / var[1] < 0.75


def test_a_robot_outside_every_view_is_flagged_lost_and_holds_its_start_pose():
    poses = np.array([[1.0, 1.0, 0.0], [-1.0, -1.0, 0.5]])
    loc = _localizer(n=2, lost_after=0.5)
    for k in range(8):
        t = 0.1 * k
        reading = loc.observe(t, poses)
        assert reading.fresh.tolist() == [True, False]
        np.testing.assert_array_equal(reading.pose[1], poses[1])
        assert reading.stamp[1] == 0.0
        assert reading.lost.tolist() == [False, t > 0.5]


@pytest.mark.parametrize("latency", [0.2, 0.05])
def test_latency_shifts_the_estimate_by_exactly_the_delay(latency):
    loc = _localizer(n=1, latency=latency)
    velocity = np.array([0.2, -0.1, 0.3])

    def true(t):
        return np.array([[2.0, 3.0, 0.1]]) + t * velocity

    for k in range(30):
        t = 0.1 * k
        reading = loc.observe(t, true(t))
        if t < latency:
            assert not reading.fresh[0]
            continue
        stamp = reading.stamp[0]
        assert latency - 1e-9 <= t - stamp < latency + 1 / 30
        if latency == 0.2:
            assert abs(t - stamp - latency) < 1e-9
        np.testing.assert_allclose(reading.pose, true(stamp), atol=1e-7)


def test_frame_drops_hold_the_last_fix_and_repeat_with_the_seed():
    poses = np.array([[1.0, 1.0, 0.0], [3.5, 4.0, 1.0]])
    runs = []
    for _ in range(2):
        loc = _localizer(n=2, dropout=0.8)
        runs.append([loc.observe(0.1 * k, poses + [0.01 * k, 0, 0]) for k in range(60)])
    fresh = np.array([r.fresh for r in runs[0]])
    assert 0.05 < fresh.mean() < 0.95
    for k in range(1, 60):
        a = runs[0][k]
        np.testing.assert_array_equal(a.pose, runs[1][k].pose)
        held = ~a.fresh
        np.testing.assert_array_equal(a.pose[held], runs[0][k - 1].pose[held])
        assert np.all(a.stamp[held] == runs[0][k - 1].stamp[held])


def test_camera_modes_reject_truth_noise_keys_at_load():
    with pytest.raises(UsageError, match=r"^--set localizer.position_sigma=0.01: key "
                       r"'localizer.position_sigma' is not a setting of localizer.mode "
                       r"'analytic' \(it is read by mode 'truth'\)"):
        load_scenario("arena-star-analytic", ["localizer.position_sigma=0.01"])


def test_arena_star_runs_with_each_camera_mode(tmp_path):
    results = {}
    for mode, duration in (("analytic", 4.0), ("planar", 2.0), ("pybullet", 0.5)):
        summary = execute(load_scenario(f"arena-star-{mode}", [f"duration={duration}"]),
                          tmp_path / mode, figures=False, video=mode == "planar")
        assert summary["status"] == "completed" and summary["faults"] == []
        run = np.load(tmp_path / mode / "run.npz")
        error = np.linalg.norm(run["measured_xy"] - run["true_xy"], axis=-1)
        assert run["localizer_fresh"].all() and error.max() < 0.005
        results[mode] = summary
    assert results["analytic"]["metrics"]["straddle_fraction"] == 1.0
    video = cv2.VideoCapture(str(tmp_path / "planar" / "video.mp4"))
    assert video.get(cv2.CAP_PROP_FRAME_COUNT) == 20
    ok, frame = video.read()
    assert ok and frame.shape == (480, 640, 3)


def test_cli_frames_video_and_study(tmp_path, capsys):
    assert main(["frames", "arena-star-planar", "--t", "0.5", "--out",
                 str(tmp_path / "frames")]) == 0
    pngs = sorted((tmp_path / "frames").glob("*.png"))
    assert [p.name for p in pngs] == ["cam0.png", "cam1.png", "cam2.png", "cam3.png"]
    assert cv2.imread(str(pngs[0])).shape == (480, 640, 3)
    assert main(["run", "arena-star", "--set", "duration=1", "--out", str(tmp_path / "run"),
                 "--quiet"]) == 0
    assert main(["video", str(tmp_path / "run"), "--view", "topdown", "--quiet"]) == 0
    assert cv2.VideoCapture(str(tmp_path / "run" / "video.mp4")).get(
        cv2.CAP_PROP_FRAME_COUNT) == 10
    assert main(["video", str(tmp_path / "run"), "--view", "sideways"]) == 2
    assert main(["localization-study", "--modes", "truth", "--duration", "0.5", "--out",
                 str(tmp_path / "study"), "--quiet"]) == 0
    assert "| truth |" in (tmp_path / "study" / "study.md").read_text()
    assert (tmp_path / "study" / "study.png").stat().st_size > 0
    page = (tmp_path / "study" / "report.html").read_text()
    assert "<th>straddle (%)</th>" in page and "<td>truth</td>" in page
    assert '<img src="study.png"' in page
    assert main(["localization-study", "--modes", "sonar"]) == 2


def test_the_study_measures_what_latency_costs():
    fast = run_case("arena-star", StudyCase("a", "analytic", 0.0, 0.0), duration=3.0)
    late = run_case("arena-star", StudyCase("b", "analytic", 0.0, 0.5), duration=3.0)
    assert fast["position_error_mean"] < 1e-6
    # the robots move at ~0.1 m/s: half a second late is ~5 cm behind
    assert 0.03 < late["position_error_mean"] < 0.08
