"""The CLI's conventions: ``-v``/``-vv`` and diagnostics through ``logging`` (testbed.logs),
defaults that argparse shows once, and Dask's distributed scheduler as the ``sweep`` extra (a
clear line without it; xarray's lazy reads do not need it)."""

from __future__ import annotations

import logging
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from testbed.cli import COMMAND_MODULES, build_parser, main
from testbed.logs import configure

ROOT = Path(__file__).resolve().parents[2]


def test_verbose_before_or_after_the_command_adds_debug_lines_and_leaves_the_output(tmp_path,
                                                                                   capsys):
    argv = ["run", "gyre-netcdf", "--set", "duration=1", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "plain")]) == 0
    plain = capsys.readouterr()
    assert "debug:" not in plain.err
    assert main(["-v", *argv, "--out", str(tmp_path / "before")]) == 0
    before = capsys.readouterr()
    assert main([*argv, "-v", "--out", str(tmp_path / "after")]) == 0
    after = capsys.readouterr()
    for verbose in (before, after):
        lines = verbose.err.splitlines()
        assert any(re.fullmatch(r"debug: testbed\.flows\.data\.netcdf: .*gyre\.nc: signature "
                                r".*, read by xarray's h5netcdf engine", line) for line in lines)
        assert any(line.startswith("debug: testbed.run.rundir: gyre-netcdf seed 0: 100 samples "
                                   "written") for line in lines)
        # the command's own output lines are the same, on stdout
        assert [line.split()[0] for line in verbose.out.splitlines()] == \
            [line.split()[0] for line in plain.out.splitlines()]
    configure(0)


def test_vv_lets_every_librarys_debug_messages_through_and_v_only_the_testbeds(capsys):
    library = logging.getLogger("some.library")
    ours = logging.getLogger("testbed.some.module")
    try:
        configure(2)
        library.debug("tick")
        ours.debug("tock")
        assert capsys.readouterr().err.splitlines() == ["debug: some.library: tick",
                                                        "debug: testbed.some.module: tock"]
        configure(1)
        library.debug("tick")
        ours.debug("tock")
        ours.info("said")
        assert capsys.readouterr().err.splitlines() == ["debug: testbed.some.module: tock",
                                                        "said"]
        configure(0)
        ours.debug("tock")
        ours.warning("warned")
        assert capsys.readouterr().err.splitlines() == ["warned"]
    finally:
        configure(0)
        logging.getLogger().setLevel(logging.WARNING)


def _options(help_text: str) -> list[str]:
    """The help of each option of an ``--help`` text, its lines joined."""
    blocks, block = [], None
    for line in help_text.splitlines():
        if re.match(r"  -", line):
            block = [line.strip()]
            blocks.append(block)
        elif block is not None and line.startswith("   "):
            block.append(line.strip())
        else:
            block = None
    return [" ".join(b) for b in blocks]


def test_every_command_shows_each_default_once_and_never_none_or_false():
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices
    assert len(commands) > len(COMMAND_MODULES)
    shown = 0
    for name, sub in commands.items():
        for option in _options(sub.format_help()):
            assert option.count("(default") <= 1, (name, option)
            assert "(default: None)" not in option and "(default: False)" not in option, name
            shown += "(default: " in option
    assert shown >= 10
    compare = " ".join(_options(commands["compare"].format_help()))
    assert "(default: 3)" in compare and "(default: png)" in compare
    assert "(default:paper,drifter,normal,affine,local-pim,hybrid)" in compare.replace(" ", "")
    assert "(default runs/compare-SUITE)" in compare  # written by hand: a pattern, not a value


BLOCK_DISTRIBUTED = textwrap.dedent("""
    import importlib.abc, sys

    class NoDistributed(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name.split(".")[0] == "distributed" or name == "dask.distributed":
                raise ModuleNotFoundError(f"No module named {name!r}")

    sys.meta_path.insert(0, NoDistributed())
""")
"""Run before the code of a child process: Dask's distributed scheduler is not installed."""


def _without_distributed(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK_DISTRIBUTED + textwrap.dedent(code)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


def test_a_sweep_on_a_cluster_without_the_sweep_extra_is_one_line_and_exit_2(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text('name = "tiny"\nseeds = 1\nmetrics = ["straddle_fraction"]\n'
                    'scenario = "star"\nset = ["duration=1"]\n[grid]\n'
                    '"strategy.d_min" = [0.3, 0.25]\n')
    done = _without_distributed(f"""
        from testbed.cli import main
        codes = [main(["sweep", {str(spec)!r}, "--workers", "2", "--out", {str(tmp_path / 'a')!r},
                       "--quiet"]),
                 main(["sweep", {str(spec)!r}, "--workers", "1", "--out", {str(tmp_path / 'b')!r},
                       "--quiet"])]
        assert "distributed" not in sys.modules
        print(codes)
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "[2, 0]"  # a cluster refused; --workers 1 runs
    errors = [line for line in done.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith("testbed sweep: error: Dask's distributed "
                                                     "scheduler is not installed")
    assert "pip install 'lcs-testbed[sweep]'" in errors[0]
    assert not (tmp_path / "a").exists() and (tmp_path / "b" / "results.csv").is_file()


def test_lazy_netcdf_reads_need_dask_but_not_its_distributed_scheduler():
    done = _without_distributed("""
        import dask.array
        from testbed.flows.data import open_netcdf
        from testbed.settings.scenario import load_scenario

        params = load_scenario("gyre-netcdf").flow.params
        cut = open_netcdf(params.path, origin_lon=params.origin_lon, origin_lat=params.origin_lat)
        assert isinstance(cut.u.data, dask.array.Array)  # lazy: nothing read yet
        grid = cut.load()
        cut.dataset.close()
        assert "distributed" not in sys.modules
        print(grid.u.shape)
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(61, 26, 51)"


@pytest.mark.parametrize("extra, wanted", [("sweep", "dask[distributed]"),
                                            ("test", "dask[distributed]"),
                                            ("test", "cma")])
def test_the_sweep_extra_holds_distributed_and_the_core_does_not(extra, wanted):
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert any(d.startswith(wanted) for d in project["optional-dependencies"][extra])
    assert not any(d.startswith("dask[distributed]") for d in project["dependencies"])
    assert any(d.startswith("dask>=") for d in project["dependencies"])
