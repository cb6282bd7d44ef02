"""The console script: help, version, the demo, and one-line errors with exit code 2."""

import json
import subprocess
import sys

from testbed import __version__
from testbed.cli import main


def test_module_entry_point_prints_version_and_help():
    out = subprocess.run([sys.executable, "-m", "testbed", "--version"], capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == f"lcs-testbed {__version__}"
    out = subprocess.run([sys.executable, "-m", "testbed", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for command in ("flows", "ftle", "pim", "scenarios", "run", "reproduce", "demo"):
        assert command in out


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "usage: testbed" in capsys.readouterr().out


def test_demo_runs_the_arena_star(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert str(out) in printed and "summary.json" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "arena-star" and summary["backend"] == "pybullet"
    assert summary["status"] == "completed"


def test_scenarios_lists_every_shipped_scenario(capsys):
    assert main(["scenarios"]) == 0
    listed = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"star", "arena-star", "double-gyre", "saddle-unstable"} <= listed
