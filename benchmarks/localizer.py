"""Cost and accuracy of the camera localizer's modes (docs/cameras.md "Speed").

Figures:
- per camera frame (640 x 480, 12 robots in view): render time of the planar
  renderer and of PyBullet's TinyRenderer,
  ArUco detection time of the whole frame; per robot: an analytic
  localization (projection, noise, pose recovery, fusion) of 30 robots;
- accuracy over many random poses in camera 0's view (robots 0.35 m apart,
  random headings): position and heading error of analytic (no noise),
  planar and pybullet frames, and how many markers the whole-frame
  detection finds before the localizer's magnified second look;
- real-time factor of ``arena-star`` with each localizer mode at 30 Hz
  (frames that cannot change a reading are skipped, cameras with no marker
  in view are not drawn), and for comparison the rate at which every frame
  of every camera could be drawn and searched.
"""

from __future__ import annotations

import time

import numpy as np

from testbed.cameras import AnalyticSource, CameraLocalizer, camera_setup, make_renderer
from testbed.cameras.detect import MarkerDetector, recover
from testbed.cameras.localizer import RenderedSource
from testbed.cameras.markers import marker_corners
from testbed.cameras.settings import CameraSettings
from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.sensors.localizer import CameraLocalizerSettings
from testbed.settings.scenario import load_scenario

ANCHOR = ("anchor: TinyRenderer 640 x 480 frame ~45 ms, detection a few ms, analytic "
          "localization ~45 us per robot")
SETUP = camera_setup(CameraSettings())


def jittered_poses(rng: np.random.Generator, spacing: float = 0.35) -> np.ndarray:
    """Robots on a grid over camera 0's quadrant, jittered by up to 6 cm, any heading."""
    xs, ys = np.meshgrid(np.arange(0.3, 2.3, spacing), np.arange(0.3, 2.6, spacing))
    xy = np.column_stack([xs.ravel(), ys.ravel()]) + rng.uniform(-0.06, 0.06, (xs.size, 2))
    return np.column_stack([xy, rng.uniform(-np.pi, np.pi, xs.size)])


def frame_costs(mode: str, frames: int) -> tuple[float, float]:
    """(render ms, detect ms) per frame of camera 0."""
    rng = np.random.default_rng(0)
    poses = jittered_poses(rng)[:12]
    renderer = make_renderer(mode, SETUP, len(poses), np.random.default_rng(1))
    detector = MarkerDetector(len(poses))
    renderer.render(0, poses)
    render = detect = 0.0
    for k in range(frames):
        moved = poses + [0.001 * k, 0, 0]
        t0 = time.perf_counter()
        image = renderer.render(0, moved)
        t1 = time.perf_counter()
        detector.detect(image, 0)
        t2 = time.perf_counter()
        render, detect = render + t1 - t0, detect + t2 - t1
    renderer.close()
    return 1e3 * render / frames, 1e3 * detect / frames


def analytic_cost(n_robots: int = 30, calls: int = 300) -> float:
    """Microseconds per robot of one analytic localization of ``n_robots``."""
    rng = np.random.default_rng(2)
    setup = camera_setup(CameraSettings(pixel_noise=0.3))
    loc = CameraLocalizer(AnalyticSource(setup, rng), n_robots, CameraLocalizerSettings(), rng)
    poses = np.column_stack([rng.uniform(0.2, 4.6, n_robots), rng.uniform(0.2, 5.2, n_robots),
                             rng.uniform(-np.pi, np.pi, n_robots)])
    loc.observe(0.0, poses)
    t0 = time.perf_counter()
    for k in range(1, calls + 1):
        loc.observe(k / 30, poses)
    return 1e6 * (time.perf_counter() - t0) / calls / n_robots


def accuracy(mode: str, frames: int) -> dict:
    """Errors over random poses in camera 0's view, and the whole-frame detection rate."""
    rng = np.random.default_rng(4)
    cam, marker = SETUP.cameras[0], SETUP.marker
    n = len(jittered_poses(rng))
    if mode == "analytic":
        source = AnalyticSource(SETUP, rng)
    else:
        source = RenderedSource(SETUP, make_renderer(mode, SETUP, n, np.random.default_rng(5)), n)
    pos, head, in_view, first_pass, found_total = [], [], 0, 0, 0
    for _ in range(frames):
        poses = jittered_poses(rng)
        prior = poses + np.column_stack([rng.normal(0, 0.03, (n, 2)), np.zeros(n)])
        found = source.sightings(poses, [0], prior, np.ones(n, dtype=bool))
        visible = {i for i in range(n)
                   if cam.sees(marker_corners(poses[i:i + 1], marker)[0], 1).all()}
        in_view += len(visible)
        found_total += len(visible & set(found.ids.tolist()))
        if mode != "analytic":
            first_pass += len(visible & set(source.detector.detect(source.frames[0]).ids
                                            .tolist()))
        est, _ = recover(cam, found.corners, marker.height)
        pos += list(np.linalg.norm(est[:, :2] - poses[found.ids, :2], axis=1))
        head += list(np.abs((est[:, 2] - poses[found.ids, 2] + np.pi) % (2 * np.pi) - np.pi))
    source.close()
    pos, head = 1e3 * np.array(pos), np.degrees(head)
    return {"poses": in_view, "found": found_total,
            "first_pass": first_pass if mode != "analytic" else in_view,
            "pos": (pos.mean(), np.percentile(pos, 95), pos.max()),
            "head": (head.mean(), np.percentile(head, 95), head.max())}


def realtime_factor(mode: str, duration: float, repeats: int) -> tuple[float, float, float]:
    """(real-time factor, best of ``repeats``; straddle fraction; mean localizer error in mm)
    of arena-star."""
    name = "arena-star" if mode == "truth" else f"arena-star-{mode}"
    walls = []
    for _ in range(repeats):
        with build_world(load_scenario(name, [f"duration={duration}"])) as world:
            record = run_world(world)
            metrics = summarize(world, record)["metrics"]  # the run's own scoring
        walls.append(record.wall_seconds)
    s = record.series
    error = np.linalg.norm(s["measured_xy"] - s["true_xy"], axis=-1).mean()
    return duration / min(walls), metrics["straddle_fraction"], 1e3 * error


def main() -> None:
    print("camera localizer benchmark (640 x 480 frames, 2 x 2 cameras at 3 m, 30 Hz)")
    print(ANCHOR)
    per_frame = {}
    for mode, frames in (("planar", 60), ("pybullet", 15)):
        per_frame[mode] = frame_costs(mode, frames)
        print(f"  {mode:9s} render {per_frame[mode][0]:7.2f} ms/frame   detect "
              f"{per_frame[mode][1]:5.2f} ms/frame (12 markers in view)")
    print(f"  analytic  {analytic_cost():7.1f} us per robot localization (30 robots, 4 cameras)")

    print("accuracy over random poses in camera 0 (15.6 px markers, 0.35 m apart, any heading)")
    for mode, frames in (("analytic", 10), ("planar", 30), ("pybullet", 10)):
        a = accuracy(mode, frames)
        print(f"  {mode:9s} {a['found']}/{a['poses']} found ({a['first_pass']} in the whole "
              f"frame), position mean/p95/max {a['pos'][0]:.3f}/{a['pos'][1]:.3f}/"
              f"{a['pos'][2]:.3f} mm, heading {a['head'][0]:.2f}/{a['head'][1]:.2f}/"
              f"{a['head'][2]:.2f} deg")

    print("arena-star real-time factor (PyBullet physics, 30 Hz cameras)")
    for mode, duration, repeats in (("truth", 30.0, 2), ("analytic", 30.0, 2),
                                    ("planar", 30.0, 2), ("pybullet", 10.0, 1)):
        rtf, straddle, error = realtime_factor(mode, duration, repeats)
        print(f"  {mode:9s} {rtf:6.1f}x real time over {duration:g} s (best of {repeats}), "
              f"straddle {100 * straddle:.0f}%, localizer error mean {error:.3f} mm")
    for mode, (render, detect) in per_frame.items():
        full = 1.0 / (30 * 4 * (render + detect) / 1e3)
        print(f"  {mode:9s} every frame of all 4 cameras drawn and searched: at most "
              f"{full:.2f}x real time (rendering and detection alone)")


if __name__ == "__main__":
    main()
