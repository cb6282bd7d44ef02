"""Golden results: every shipped scenario at seed 0, recorded once for every x86-64 machine and
compared within stated tolerances (docs/changes.md "Golden results").

A run repeats bit for bit on one machine. Across machines it need not: numpy evaluates float64
transcendentals (sin, cos, arctan2, exp, ...) with other SIMD routines where it dispatches
AVX-512 than where it does not, a few ulps apart, and those ulps grow along a run. So the record
(``tests/golden.json``, trajectories in ``tests/golden_trajectories.npz``) holds, per scenario:

- ``true_xy`` up to ``horizon``, every ``TRAJECTORY_EVERY``-th sample, to be met within ``bound``;
- every scalar metric of ``summary.json`` (timings aside), within ``rel`` and ``abs`` or a
  per-metric tolerance;
- the status, whether the team held and how many samples the run recorded, exactly, and the time
  it lost the straddle (within ``loss_t``).

Both numeric paths run on one machine with AVX-512: ``OTHER_PATH`` is the environment that turns
numpy's AVX-512 dispatch off (its feature names before numpy 2.4 and after).

``python -m tests.golden [NAME ...]`` prints this machine's results as JSON; ``--update`` writes
them into the record (a change that moves one says why in docs/changes.md; the tolerances are
kept, and a scenario new to the record gets the defaults of its backend over its whole run).
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

RECORD = Path(__file__).with_name("golden.json")
TRAJECTORIES = RECORD.with_name("golden_trajectories.npz")
TRAJECTORY_EVERY = 10
"""One recorded trajectory sample in this many (1 s at the shipped 0.1 s control period)."""

NO_AVX512 = ("AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR "
             "X86_V4")
"""``NPY_DISABLE_CPU_FEATURES`` that turns numpy's AVX-512 dispatch off: numpy 2.4 groups it as
X86_V4 and ignores the older names, which earlier versions need."""

OTHER_PATH = {"NPY_DISABLE_CPU_FEATURES": NO_AVX512}

UNTIMED = ("wall_seconds", "realtime_factor", "simulated_seconds")
"""Summary figures that measure the machine, not the run."""


def numeric_path() -> str:
    """"avx512" where numpy dispatches its AVX-512 routines in this process, else "no-avx512"."""
    from numpy._core._multiarray_umath import __cpu_features__ as features

    on = features.get("X86_V4", features.get("AVX512_SKX", False))
    return "avx512" if on else "no-avx512"


def results(name: str) -> tuple[dict, np.ndarray, np.ndarray]:
    """Run shipped scenario ``name`` at seed 0 into a temporary directory: its recorded results
    (status, held, lost_at_t, metrics), ``t`` (T) and ``true_xy`` (T, N, 2)."""
    from testbed.run.rundir import execute
    from testbed.settings.scenario import load_scenario

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        execute(load_scenario(name, seed=0), out, figures=False)
        summary = json.loads((out / "summary.json").read_text())
        with np.load(out / "run.npz") as run:
            t, xy = run["t"], run["true_xy"]
    verdict = summary["verdict"]
    scored = {"status": summary["status"], "held": verdict["held"],
              "lost_at_t": verdict["lost_at_t"],
              "metrics": {k: v for k, v in summary["metrics"].items() if k not in UNTIMED},
              "samples": len(t)}
    return scored, t, xy


def recorded() -> dict:
    """The record: {"scenarios": {name: {..., "tolerance": {...}}}, "defaults": {backend: ...}}."""
    return json.loads(RECORD.read_text())


def recorded_trajectories() -> dict[str, np.ndarray]:
    """``{NAME/t: (K,), NAME/true_xy: (K, N, 2)}``, every ``TRAJECTORY_EVERY``-th sample."""
    if not TRAJECTORIES.exists():
        return {}
    with np.load(TRAJECTORIES) as data:
        return {key: data[key] for key in data.files}


def _close(value, expected, rel: float, abs_: float) -> bool:
    if value is None or expected is None:
        return value is expected
    if isinstance(expected, str | bool):
        return value == expected
    if math.isnan(expected):
        return math.isnan(value)
    return abs(value - expected) <= abs_ + rel * abs(expected)


def differences(name: str, scored: dict, xy: np.ndarray) -> list[str]:
    """What of ``name``'s results lies outside its recorded tolerances, one line each."""
    record = recorded()["scenarios"][name]
    tol = record["tolerance"]
    found = []
    for key in ("status", "held", "samples"):
        if scored[key] != record[key]:
            found.append(f"{key}: {scored[key]!r}, recorded {record[key]!r}")
    if not _close(scored["lost_at_t"], record["lost_at_t"], 0.0, tol["loss_t"]):
        found.append(f"lost_at_t: {scored['lost_at_t']}, recorded {record['lost_at_t']} "
                     f"(within {tol['loss_t']})")
    per_metric = tol.get("metrics", {})
    if set(scored["metrics"]) != set(record["metrics"]):
        found.append(f"metrics: {sorted(set(scored['metrics']) ^ set(record['metrics']))} "
                     "added or missing")
    for key, expected in record["metrics"].items():
        rel, abs_ = per_metric.get(key, (tol["rel"], tol["abs"]))
        value = scored["metrics"].get(key)
        if not _close(value, expected, rel, abs_):
            found.append(f"metrics.{key}: {value!r}, recorded {expected!r} (within {abs_} + "
                         f"{rel} x |recorded|)")
    trajectories = recorded_trajectories()
    t, want = trajectories[f"{name}/t"], trajectories[f"{name}/true_xy"]
    keep = t <= tol["horizon"]
    got = xy[::TRAJECTORY_EVERY][: len(want)]
    if len(got) < keep.sum():
        found.append(f"true_xy: {len(got)} samples, recorded {keep.sum()} up to the horizon")
    else:
        gap = np.abs(got[keep] - want[keep]).max(initial=0.0)
        if not gap <= tol["bound"]:
            found.append(f"true_xy: {gap:.3g} from the record up to t = {tol['horizon']} "
                         f"(bound {tol['bound']})")
    return found


def _update(names: list[str]) -> None:
    record = recorded()
    trajectories = recorded_trajectories()
    from testbed.settings.scenario import load_scenario

    for name in names:
        scored, t, xy = results(name)
        previous = record["scenarios"].get(name, {})
        backend = load_scenario(name).backend
        tolerance = previous.get("tolerance") or {**record["defaults"][backend],
                                                   "horizon": float(t[-1])}
        record["scenarios"][name] = {**scored, "tolerance": tolerance}
        trajectories[f"{name}/t"] = t[::TRAJECTORY_EVERY]
        trajectories[f"{name}/true_xy"] = xy[::TRAJECTORY_EVERY]
    _write(RECORD, (json.dumps(record, indent=1, sort_keys=True) + "\n").encode())
    with tempfile.NamedTemporaryFile(dir=TRAJECTORIES.parent, suffix=".npz",
                                     delete=False) as tmp:
        np.savez_compressed(tmp, **dict(sorted(trajectories.items())))
    os.replace(tmp.name, TRAJECTORIES)


def _write(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def main(args: list[str]) -> None:
    from testbed.settings.scenario import shipped_scenarios

    update = "--update" in args
    names = [a for a in args if not a.startswith("--")] or sorted(shipped_scenarios())
    if update:
        _update(names)
        return
    out = {}
    for name in names:
        scored, _, xy = results(name)
        out[name] = {**scored, "numeric_path": numeric_path(),
                     "differences": differences(name, scored, xy)}
    print(json.dumps(out, indent=1, sort_keys=True))


if __name__ == "__main__":
    main(sys.argv[1:])
