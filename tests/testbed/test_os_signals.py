"""SIGINT and SIGTERM: exit 130 / 143 with one line, no traceback, no temporary folder or partial
file (testbed.os_signals, the recorder's clean-up); the compiled loops in batches, bit for bit."""

import ctypes
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from testbed import os_signals
from testbed.errors import UsageError
from testbed.flows import Box, make_flow
from testbed.groundtruth import Grid, escape_times, ftle, integrate
from testbed.os_signals import Interrupted, held, interruptible
from testbed.run.recorder import atomic_directory, atomic_file, unique_directory

SIGNALS = [signal.SIGINT, signal.SIGTERM]

# --- the compiled loops, batched ---------------------------------------------------------------


def test_batched_ftle_and_escape_times_are_the_one_shot_results_bit_for_bit(monkeypatch):
    flow = make_flow("double-gyre")
    grid = Grid(flow.domain, 41, 21)
    region = Box(0.1, 1.9, 0.1, 0.9)
    one_shot = ftle(flow, grid, 0.0, 5.0), escape_times(flow, grid.points(), 0.0, region, 10.0)
    n = integrate.rk4_steps(flow, 0.0, 5.0, 1e-4, integrate.integration_box(flow))[0]
    assert len(integrate._batches(grid.nx * grid.ny, n)) == 1
    monkeypatch.setattr(integrate, "_BATCH_STEPS", 50 * n)  # 50 particles a call: 18 calls
    assert len(integrate._batches(grid.nx * grid.ny, n)) == 18
    batched = ftle(flow, grid, 0.0, 5.0), escape_times(flow, grid.points(), 0.0, region, 10.0)
    assert np.array_equal(batched[0], one_shot[0])
    assert np.array_equal(batched[1][0], one_shot[1][0])
    assert np.array_equal(batched[1][1], one_shot[1][1])
    assert np.all(np.isfinite(one_shot[0][1:-1, 1:-1])) and (one_shot[1][1] >= 0).any()


def test_batches_cover_every_particle_once_in_order():
    rows = integrate._batches(10, integrate._BATCH_STEPS // 3)
    assert [(s.start, s.stop) for s in rows] == [(0, 3), (3, 6), (6, 9), (9, 10)]
    assert integrate._batches(0, 10) == []


# --- testbed.os_signals in this process --------------------------------------------------------


@pytest.mark.parametrize("sig", SIGNALS)
def test_a_held_signal_arrives_as_interrupted_when_the_block_ends(sig):
    reached = []
    with interruptible(), pytest.raises(Interrupted) as caught:
        with held():
            os.kill(os.getpid(), sig)
            reached.append("after the signal, inside held")
        reached.append("after held")
    assert reached == ["after the signal, inside held"]
    assert caught.value.signum == sig and caught.value.exit_code == 128 + sig


def test_nested_held_blocks_deliver_the_signal_when_the_outermost_ends():
    reached = []
    with interruptible(), pytest.raises(Interrupted) as caught:
        with held():
            with held():
                os.kill(os.getpid(), signal.SIGTERM)
            reached.append("after the inner block")
        reached.append("after the outer block")
    assert reached == ["after the inner block"] and caught.value.signum == signal.SIGTERM


def test_held_without_interruptible_delivers_to_the_handler_in_place():
    reached = []
    with pytest.raises(KeyboardInterrupt) as caught:  # Python's own SIGINT handler
        with held():
            os.kill(os.getpid(), signal.SIGINT)
            reached.append("inside held")
    assert reached == ["inside held"] and not isinstance(caught.value, Interrupted)


def test_interruptible_ignores_a_second_signal_and_restores_the_handlers():
    before = signal.getsignal(signal.SIGTERM)
    with interruptible(), pytest.raises(Interrupted):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
        finally:
            os.kill(os.getpid(), signal.SIGINT)  # ignored: the clean-up goes on
            cleaned = True
    assert cleaned and signal.getsignal(signal.SIGTERM) is before


def test_a_signal_ignored_at_start_stays_ignored():
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with interruptible():
            os.kill(os.getpid(), signal.SIGINT)
            with held():
                os.kill(os.getpid(), signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_signal_inside_the_jit_compilers_ctypes_callback_comes_again(capfd):
    # numba's compiler runs llvmlite's Python inside ctypes callbacks (its object cache), where a
    # raised Interrupted is printed and dropped: the run went on as if never interrupted
    namespace = {"__name__": "llvmlite.binding.executionengine", "os": os, "signal": signal}
    exec("def notify():\n    os.kill(os.getpid(), signal.SIGTERM)\n"
         "    for _ in range(10000):\n        pass\n", namespace)
    callback = ctypes.CFUNCTYPE(None)(namespace["notify"])
    reached = []
    with interruptible(), pytest.raises(Interrupted) as caught:
        callback()
        reached.append("after the callback")
        time.sleep(20 * os_signals.REDELIVERY_DELAY)
        reached.append("after the wait")
    assert reached == ["after the callback"] and caught.value.signum == signal.SIGTERM
    assert capfd.readouterr().err == ""  # nothing dropped by ctypes


# --- the recorder on any exception ---------------------------------------------------------------


@pytest.mark.parametrize("error", [KeyboardInterrupt(), Interrupted(signal.SIGTERM), SystemExit(1)])
def test_the_recorder_leaves_nothing_when_the_block_is_interrupted(tmp_path, error):
    with pytest.raises(type(error)):
        with unique_directory(tmp_path / "runs" / "star") as name:
            with atomic_directory(name) as tmp:
                (tmp / "run.npz").write_bytes(b"partial")
                raise error
    with pytest.raises(type(error)):
        with atomic_file(tmp_path / "video.mp4") as tmp:
            tmp.write_bytes(b"partial")
            raise error
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_force_keeps_the_directory_it_was_to_replace(tmp_path):
    out = tmp_path / "run"
    with atomic_directory(out) as tmp:
        (tmp / "summary.json").write_text("first")
    with pytest.raises(KeyboardInterrupt), atomic_directory(out, force=True) as tmp:
        (tmp / "summary.json").write_text("second")
        raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    assert (out / "summary.json").read_text() == "first"


def test_a_refusal_is_still_one_usage_error(tmp_path):
    (tmp_path / "taken").mkdir()
    with pytest.raises(UsageError, match="already exists"), atomic_directory(tmp_path / "taken"):
        pass
    assert [p.name for p in tmp_path.iterdir()] == ["taken"]


# --- real commands, interrupted ----------------------------------------------------------------


def _interrupt(args: list[str], cwd: Path, working: str, sig: int, settle: float) -> str:
    """Start ``python -m testbed ARGS`` in ``cwd``, wait until the glob ``working`` matches (its
    temporary output exists), then ``settle`` s more, send ``sig``; its stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "testbed", *args], cwd=cwd, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while not list(cwd.glob(working)):
            assert proc.poll() is None, f"{args} ended before it was interrupted"
            assert time.monotonic() < deadline, f"{args}: no {working} within 30 s"
            time.sleep(0.02)
        time.sleep(settle)
        assert proc.poll() is None, f"{args} ended before it was interrupted"
        proc.send_signal(sig)
        err = proc.communicate(timeout=30)[1]
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 128 + sig, err
    return err


def _one_line(err: str, command: str, sig: int) -> None:
    assert err == f"testbed {command}: interrupted ({signal.Signals(sig).name})\n"


@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupted_run_exits_cleanly(tmp_path, sig):
    # the star over 3000 s takes several seconds; its temporary folder appears at the start
    err = _interrupt(["run", "star", "--set", "duration=3000", "--out", "R", "--quiet"],
                     tmp_path, ".R.*", sig, settle=0.5)
    _one_line(err, "run", sig)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupted_ftle_exits_cleanly_inside_the_compiled_loop(tmp_path, sig):
    # 1601 x 801 takes about 15 s with the compiled loop cached on disk; after 2 s it is in the
    # compiled loop (it crashed there, 139)
    err = _interrupt(["ftle", "double-gyre", "--grid", "1601x801", "--out", "F"], tmp_path,
                     ".F.*", sig, settle=2.0)
    _one_line(err, "ftle", sig)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A run of the star over 200 s: 2000 frames, about 30 s of video."""
    where = tmp_path_factory.mktemp("video")
    subprocess.run([sys.executable, "-m", "testbed", "run", "star", "--set", "duration=200",
                    "--out", "R", "--quiet"], cwd=where, check=True, capture_output=True)
    return where / "R"


@pytest.mark.parametrize("sig", SIGNALS)
def test_an_interrupted_video_leaves_no_partial_file(run_dir, sig):
    before = sorted(p.name for p in run_dir.iterdir())
    err = _interrupt(["video", "R", "--quiet"], run_dir.parent, "R/.video.mp4.*", sig,
                     settle=1.0)
    _one_line(err, "video", sig)
    assert sorted(p.name for p in run_dir.iterdir()) == before
    assert "video.mp4" not in before


@pytest.mark.parametrize("module", ["importlib.metadata", "numpy", "scipy.linalg", "numba",
                                    "pydantic"])
def test_a_ctrl_c_while_the_commands_still_import_is_one_line_and_130(tmp_path, module):
    # Python reports each import as it completes (PYTHONPROFILEIMPORTTIME): the real SIGINT is
    # sent right after ``module`` has imported, while the start-up goes on importing the rest
    env = {**os.environ, "PYTHONPROFILEIMPORTTIME": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "testbed", "run", "star", "--set",
                             "duration=3000", "--out", "R", "--quiet"], cwd=tmp_path, env=env,
                            text=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        for line in proc.stderr:
            if line.rsplit("|", 1)[-1].strip() == module:
                proc.send_signal(signal.SIGINT)
                break
        else:
            pytest.fail(f"the start-up never imported {module}")
        err = proc.communicate(timeout=30)[1]
    finally:
        proc.kill()
        proc.wait()
    said = [line for line in err.splitlines() if not line.startswith("import time:")]
    assert said == ["testbed: interrupted (SIGINT)"] and proc.returncode == 130, err[-2000:]
    assert list(tmp_path.iterdir()) == []
