"""``testbed run --transport ros2`` and ``testbed node`` from the command line: the usual run
directory, one-line errors, and Ctrl-C stops every process the run started and leaves nothing
half-written (docs/hardware.md)."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import psutil

from tests.cli_checks import cli, one_line, tree


def _domain() -> int:
    return 100 + (os.getpid() + 7) % 120


def _nodes_of(domain: int) -> list[psutil.Process]:
    """The node processes of domain ``domain`` still running, whoever their parent."""
    found = []
    for p in psutil.process_iter(["cmdline"]):
        cmd = p.info["cmdline"] or []
        if "node" in cmd and "--domain" in cmd and cmd[cmd.index("--domain") + 1] == str(domain):
            found.append(p)
    return found


def test_ros2_options_need_the_ros2_transport(tmp_path, capsys):
    code, err = cli(["run", "star", "--clock", "realtime", "--out", tmp_path / "r"], capsys)
    assert code == 2
    one_line(err, "--clock", "--transport ros2")
    code, err = cli(["run", "star", "--transport", "carrier-pigeon", "--out", tmp_path / "r"],
                    capsys)
    assert code == 2
    one_line(err, "carrier-pigeon", "inprocess", "ros2")
    code, err = cli(["node", "7", "star", "--domain", "3"], capsys)
    assert code == 2
    one_line(err, "robot 7", "0 ... 2")
    code, err = cli(["run", "star", "--transport", "ros2", "--domain", "999", "--out",
                     tmp_path / "r"], capsys)
    assert code == 2
    one_line(err, "0 ... 232")
    code, err = cli(["run", "star", "--mcap", "--out", tmp_path / "r"], capsys)
    assert code == 2
    one_line(err, "--mcap", "--transport ros2")
    code, err = cli(["run", "star", "--priority", "10", "--out", tmp_path / "r"], capsys)
    assert code == 2
    one_line(err, "--priority", "--transport ros2")
    code, err = cli(["run", "star", "--transport", "ros2", "--priority", "0", "--out",
                     tmp_path / "r"], capsys)
    assert code == 2
    one_line(err, "1 ... 99")
    code, err = cli(["run", "star", "--transport", "ros2", "--seeds", "0:2", "--out",
                     tmp_path / "r"], capsys)
    assert code == 2
    one_line(err, "one seed", "--seeds")
    assert not (tmp_path / "r").exists()


def test_score_refuses_a_file_that_is_not_a_bag(tmp_path, capsys):
    (tmp_path / "notes.mcap").write_text("not a bag\n")
    code, err = cli(["score", tmp_path / "notes.mcap", "--scenario", "star", "--out",
                     tmp_path / "scored"], capsys)
    assert code == 2
    one_line(err, "notes.mcap", "not a readable MCAP bag")
    assert tree(tmp_path) == {"notes.mcap"}


def test_a_run_over_ros2_writes_the_usual_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    code, err = cli(["run", "star", "--set", "duration=2", "--transport", "ros2", "--domain",
                     _domain(), "--out", out, "--quiet", "--no-report"], capsys)
    assert code == 0, err
    assert {"run.npz", "summary.json", "scenario.toml", "run.csv", "truth.npz"} <= tree(out)
    with np.load(out / "run.npz") as data:
        assert data["command_latency"].shape == (20, 3)
    assert not _nodes_of(_domain())


def test_ctrl_c_stops_every_node_and_leaves_no_run_directory(tmp_path):
    domain, out = _domain() + 1, tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    world = subprocess.Popen([sys.executable, "-m", "testbed", "run", "star", "--set",
                              "duration=3000", "--transport", "ros2", "--domain", str(domain),
                              "--out", str(out), "--quiet", "--no-report"],
                             stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 120
        while len(_nodes_of(domain)) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(_nodes_of(domain)) == 3
        time.sleep(8)  # the nodes start and the periods run
        world.send_signal(signal.SIGINT)
        _, err = world.communicate(timeout=60)
    finally:
        if world.poll() is None:
            world.kill()
            world.wait()
    assert world.returncode == 130, err
    assert err.strip().splitlines()[-1] == "testbed run: interrupted (SIGINT)", err
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.iterdir())
    assert not _nodes_of(domain)
