"""The loops compiled per flow kernel (``testbed.flows.compiled.cached_jit``) are cached on
disk: a second process loads them instead of compiling, and runs bit for bit the same."""

import hashlib
import json
import os
import shutil
import subprocess
import sys
import types
from pathlib import Path

import numba
import numpy as np

from testbed.flows.compiled import _Cache, _fingerprint
from testbed.flows.gyres import DoubleGyreFlow
from testbed.run.world import build_world
from testbed.sensors.probe import kernel_sampler
from testbed.settings.scenario import build_flow, load_scenario
from testbed.sim.kinematic import _integrator

RUN = """
import hashlib, json
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.sensors.probe import kernel_sampler
from testbed.settings.scenario import load_scenario
from testbed.sim.kinematic import _integrator

with build_world(load_scenario("star", overrides=["duration=2"])) as world:
    record = run_world(world)
    kernel = world.simulator._compiled.kernel
loops = {"integrator": _integrator(kernel), "sampler": kernel_sampler(kernel)}
print(json.dumps({
    "hashes": {k: hashlib.sha256(v.tobytes()).hexdigest() for k, v in record.series.items()},
    "hits": {k: sum(d.stats.cache_hits.values()) for k, d in loops.items()},
    "misses": {k: sum(d.stats.cache_misses.values()) for k, d in loops.items()},
}))
"""


ESCAPE = """
import hashlib, json
import numpy as np
from testbed.flows import make_flow
from testbed.flows.base import Box
from testbed.groundtruth import _kernels
from testbed.groundtruth.integrate import escape_times

flow = make_flow("double-gyre")
times, walls = escape_times(flow, [[0.9, 0.4], [1.1, 0.6], [0.2, 0.5]], 0.0,
                            Box(0.5, 1.5, 0.2, 0.8), 5.0)
loop = _kernels.escape(flow.compiled().kernel, parallel=False)
print(json.dumps({"result": [times.tolist(), walls.tolist()],
                  "hits": sum(loop.stats.cache_hits.values()),
                  "misses": sum(loop.stats.cache_misses.values())}))
"""


SAMPLE = """
import json, sys
import numpy as np
from testbed.sensors.probe import kernel_sampler
from testbed.settings.scenario import build_flow, load_scenario

xy = np.array([[3.75, 2.7], [4.05, 2.7], [1.0, 1.0]])
found = {}
for name in sys.argv[1:]:
    flow = build_flow(load_scenario(name))
    compiled = flow.compiled()
    sampler = kernel_sampler(compiled.kernel)
    right = np.array_equal(sampler(compiled.params, 0.0, xy), flow.velocity(0.0, xy))
    found[name] = {"right": bool(right), "hits": sum(sampler.stats.cache_hits.values())}
print(json.dumps(found))
"""


def _run(code, cache_dir, *args, **env) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), **env)
    out = subprocess.run([sys.executable, "-c", code, *args], env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[-1])


def test_a_second_process_loads_the_run_loops_from_disk_and_runs_the_same(tmp_path):
    first, second = _run(RUN, tmp_path), _run(RUN, tmp_path)
    assert first["misses"] == {"integrator": 1, "sampler": 1}
    assert first["hits"] == {"integrator": 0, "sampler": 0}
    assert second["hits"] == {"integrator": 1, "sampler": 1}
    assert second["misses"] == {"integrator": 0, "sampler": 0}
    assert second["hashes"] == first["hashes"]
    assert any(path.name.startswith("kinematic._integrator") for path in tmp_path.rglob("*.nbc"))


def test_where_no_folder_is_writable_each_process_compiles_and_runs_the_same(tmp_path):
    """numba finds no cache folder (its one locator here is IPython's, which takes no file):
    numba's own cache=True raised at import; these compile, as without a cache."""
    alone = _run(RUN, tmp_path / "none",
                 NUMBA_CACHE_LOCATOR_CLASSES="numba.core.caching.IPythonCacheLocator")
    assert alone["hits"] == {"integrator": 0, "sampler": 0}
    assert alone["hashes"] == _run(RUN, tmp_path / "cache")["hashes"]
    assert not (tmp_path / "none").exists()


def test_a_second_process_loads_the_escape_loop_from_disk_and_finds_the_same(tmp_path):
    first, second = _run(ESCAPE, tmp_path), _run(ESCAPE, tmp_path)
    assert (first["hits"], first["misses"]) == (0, 1)
    assert (second["hits"], second["misses"]) == (1, 0)
    assert second["result"] == first["result"]
    assert first["result"][1] != [-1, -1, -1]  # something escaped: the loop ran


def test_a_loop_loaded_from_disk_beside_one_compiled_here_runs_its_own_kernel(tmp_path):
    """The star's and the sine's kernels are closures of one factory. Before they were named by
    their content, this process compiled the sine's sampler, loaded the star's (compiled by the
    first process) and sampled the sine flow at the star's points (docs/changes.md "A compiled
    loop loaded from the cache ran another flow's kernel")."""
    assert _run(SAMPLE, tmp_path, "star") == {"star": {"right": True, "hits": 0}}
    assert _run(SAMPLE, tmp_path, "sine", "star") == {"sine": {"right": True, "hits": 0},
                                                       "star": {"right": True, "hits": 1}}


def _key(dispatcher) -> str:
    hasher = hashlib.sha256()
    _fingerprint(dispatcher.py_func, hasher, set())
    return hasher.hexdigest()


def test_the_cache_key_tells_kernels_apart_and_is_stable():
    with build_world(load_scenario("star")) as world:
        star_kernel = world.simulator._compiled.kernel
    gyre = DoubleGyreFlow()
    gyre_kernel, lane_kernel = gyre.compiled().kernel, gyre.compiled(inline=True).kernel
    keys = {_key(_integrator(k)) for k in (star_kernel, gyre_kernel, lane_kernel)}
    assert len(keys) == 3  # the lock-step clone of the gyre's formula is another kernel
    assert _key(_integrator(gyre_kernel)) == _key(_integrator(gyre_kernel))
    assert _key(kernel_sampler(gyre_kernel)) != _key(_integrator(gyre_kernel))


XY = np.array([[3.75, 2.7], [4.05, 2.9], [1.0, 0.4]])


def _sampler_under_one_name(flow_name, cache_dir, monkeypatch):
    """The probe's sampler of ``flow_name``'s kernel, cached as ``cached_jit`` caches it but not
    named by its content: every flow's sampler gets one cache file name, as before the loops of
    one factory were named by content. Returns it and the flow's velocity at ``XY``."""
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(cache_dir))
    flow = build_flow(load_scenario(flow_name))
    named = kernel_sampler(flow.compiled().kernel).py_func
    fn = types.FunctionType(named.__code__, named.__globals__, "sample", None, named.__closure__)
    fn.__qualname__ = "kernel_sampler.<locals>.sample"
    dispatcher = numba.njit(fn)
    dispatcher._cache = _Cache(fn, {})
    params = flow.compiled().params
    return (lambda: dispatcher(params, 0.5, XY)), dispatcher, flow.velocity(0.5, XY)


def _entry_path(dispatcher) -> Path:
    cache = dispatcher._cache
    key = cache._index_key(dispatcher.signatures[0], dispatcher.targetctx.codegen())
    return Path(cache.cache_path, cache._cache_file._entry_name(key))


def _hits_misses(dispatcher) -> tuple[int, int]:
    return sum(dispatcher.stats.cache_hits.values()), sum(dispatcher.stats.cache_misses.values())


def test_two_kernels_under_one_name_never_load_each_others_code(tmp_path, monkeypatch):
    """numba numbers the entries of one name in an index that each process reads and writes
    back; two entries of one name saved at once could both take number 1, and the index then
    sent one's key to the other's code. Each entry is now a file of its own key."""
    (sine, sine_jit, sine_uv), (star, star_jit, star_uv) = (
        _sampler_under_one_name(name, tmp_path, monkeypatch) for name in ("sine", "star"))
    assert sine_jit._cache._impl.filename_base == star_jit._cache._impl.filename_base
    assert not np.array_equal(sine_uv, star_uv)
    assert np.array_equal(sine(), sine_uv) and np.array_equal(star(), star_uv)
    assert _hits_misses(star_jit) == (0, 1)  # the sine's entry is not the star's
    assert _entry_path(sine_jit) != _entry_path(star_jit)
    assert not list(tmp_path.rglob("*.nbi"))
    (sine, sine_jit, _), (star, star_jit, _) = (
        _sampler_under_one_name(name, tmp_path, monkeypatch) for name in ("sine", "star"))
    assert np.array_equal(sine(), sine_uv) and np.array_equal(star(), star_uv)
    assert _hits_misses(sine_jit) == _hits_misses(star_jit) == (1, 0)


def test_an_entry_found_under_another_key_is_compiled_anew(tmp_path, monkeypatch):
    (sine, sine_jit, sine_uv), (star, star_jit, _) = (
        _sampler_under_one_name(name, tmp_path, monkeypatch) for name in ("sine", "star"))
    sine(), star()
    shutil.copyfile(_entry_path(star_jit), _entry_path(sine_jit))  # the star's code there
    again, again_jit, _ = _sampler_under_one_name("sine", tmp_path, monkeypatch)
    assert np.array_equal(again(), sine_uv)
    assert _hits_misses(again_jit) == (0, 1)


SHARED = """
import hashlib, json, sys
import numpy as np
from testbed.sensors.probe import kernel_sampler
from testbed.settings.scenario import build_flow, load_scenario
from testbed.sim.kinematic import _integrator

xy = np.array([[3.75, 2.7], [4.05, 2.9], [1.0, 0.4], [0.3, 0.6]])
found = {}
for name in sys.argv[1:]:
    compiled = build_flow(load_scenario(name)).compiled()
    loops = _integrator(compiled.kernel), kernel_sampler(compiled.kernel)
    track = xy.copy()
    rows = np.repeat(compiled.params[None], len(xy), axis=0)
    loops[0](rows, track, np.zeros_like(xy), 0.0, 0.05, np.zeros((20, len(xy), 2)))
    uv = loops[1](compiled.params, 0.5, xy)
    found[name] = {"result": hashlib.sha256(uv.tobytes() + track.tobytes()).hexdigest(),
                   "hits": sum(sum(loop.stats.cache_hits.values()) for loop in loops)}
print(json.dumps(found))
"""

# closures of one factory side by side (sine and star, the scaled and the reversed kernels)
# and a module-level kernel; the first four are compiled in round one, the last two in round two
SHARED_FLOWS = ["sine", "arena-double-gyre", "saddle-unstable", "double-gyre", "star", "saddle"]


def _run_together(cache_dir, flow_lists) -> list[dict]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    processes = [subprocess.Popen([sys.executable, "-c", SHARED, *flows], env=env, text=True,
                                  stdout=subprocess.PIPE) for flows in flow_lists]
    outs = [process.communicate(timeout=240)[0] for process in processes]
    assert [process.returncode for process in processes] == [0] * len(processes)
    return [json.loads(out.splitlines()[-1]) for out in outs]


def test_six_processes_compiling_and_loading_one_fresh_cache_run_their_own_flows(tmp_path):
    """Round one: six processes compile four flows' loops into one fresh cache, each flow in
    three processes at once. Round two: each compiles one of two more flows (of the same
    factories) while loading two that others wrote. Every result is the one of a process
    that compiled alone, without a cache."""
    alone = _run(SHARED, tmp_path / "none", *SHARED_FLOWS,
                 NUMBA_CACHE_LOCATOR_CLASSES="numba.core.caching.IPythonCacheLocator")
    right = {name: found["result"] for name, found in alone.items()}
    assert len(set(right.values())) == len(SHARED_FLOWS)  # a wrong kernel would show
    first = [[SHARED_FLOWS[i % 4], SHARED_FLOWS[(i + 1) % 4]] for i in range(6)]
    second = [[SHARED_FLOWS[4 + i % 2], SHARED_FLOWS[i % 4], SHARED_FLOWS[(i + 2) % 4]]
              for i in range(6)]
    found_first = _run_together(tmp_path / "shared", first)
    found_second = _run_together(tmp_path / "shared", second)
    for found in found_first + found_second:
        assert {name: f["result"] for name, f in found.items()} == {
            name: right[name] for name in found}
    for flows, found in zip(second, found_second, strict=True):
        assert [found[name]["hits"] for name in flows[1:]] == [2, 2]  # loaded, not compiled
