"""The registries of the pluggable kinds (docs/design.md "Registries"): a name is registered
once, an unknown one is one line with the allowed names, and a truth kind or a backend with its
own settings table from another package, found under the entry point group of its kind, is
usable from a scenario like a built-in one (a fake installed package: a ``.dist-info`` folder on
``sys.path``)."""

from __future__ import annotations

import dataclasses

import pytest

from testbed import registry
from testbed.errors import UsageError
from testbed.groundtruth.truths import TRUTHS
from testbed.registry import PluginError, Registry, Spec
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario, resolved_table, shipped_scenarios
from testbed.sim.backends import BACKENDS

PLUGIN = '''
from dataclasses import dataclass

from testbed.groundtruth.truth import AnalyticTruth, TruthSpec
from testbed.groundtruth.truth_analytic import CurveTruth


@dataclass(frozen=True)
class RimTruth(AnalyticTruth):
    kind: str = "rim"
    samples: int = 501


class Rim(CurveTruth):
    """The flow's own curve, sampled as coarsely as ``samples`` says."""


def build(settings, context):
    return Rim(context.flow.analytic_boundary(stable=True), context.flow.domain,
               settings.samples)


SPEC = TruthSpec("rim", RimTruth, build)
'''


TOY_BACKEND = '''
from dataclasses import dataclass, field

from testbed.sim.backends import BackendSpec
from testbed.sim.settings import KinematicSettings


@dataclass(frozen=True)
class ToySettings:
    step: float = field(default=0.05, metadata={"gt": 0})

    def period_problem(self, control_period):
        return None


def build(settings, flow, n_robots, control_period, environmental, rng):
    from testbed.sim.kinematic import KinematicSimulator

    return KinematicSimulator(flow, KinematicSettings(settings.step),
                              control_period=control_period, environmental_sigma=environmental,
                              rng=rng)


SPEC = BackendSpec("toy", ToySettings, build, table="toy")
'''


def _install(tmp_path, monkeypatch, kinds: Registry, name: str, module: str, text: str) -> None:
    """The package ``module`` installed on ``sys.path`` with its entry point ``name`` in the
    group of ``kinds``, whose registry is put back as it was afterwards."""
    info = tmp_path / f"{module}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{kinds.group}]\n{name} = {module}:SPEC\n")
    (tmp_path / f"{module}.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(kinds, "_specs", dict(kinds._specs))
    monkeypatch.setattr(kinds, "_plugged", set(kinds._plugged))
    registry._entry_points.cache_clear()


@pytest.fixture
def rim_plugin(tmp_path, monkeypatch):
    """The truth kind ``rim`` of the installed package ``rim_truth``."""
    _install(tmp_path, monkeypatch, TRUTHS, "rim", "rim_truth", PLUGIN)
    yield
    registry._entry_points.cache_clear()


@pytest.fixture
def toy_backend(tmp_path, monkeypatch):
    """The backend ``toy`` of the installed package ``toy_backend``, with its table ``[toy]``."""
    _install(tmp_path, monkeypatch, BACKENDS, "toy", "toy_backend", TOY_BACKEND)
    yield
    registry._entry_points.cache_clear()


def _spec(name: str) -> Spec:
    return Spec(name, dict, dict)


def test_a_name_is_registered_once():
    kinds = Registry("widget", "lcs_testbed.widgets")
    kinds.register(_spec("round"))
    with pytest.raises(PluginError, match="widget 'round' is registered already"):
        kinds.register(_spec("round"))
    with pytest.raises(PluginError, match="must be registered as a Spec"):
        kinds.register("square")
    assert kinds.names() == ("round",)


def test_an_unknown_name_is_one_line_with_the_allowed_names():
    kinds = Registry("widget", "lcs_testbed.widgets")
    for name in ("round", "square"):
        kinds.register(_spec(name))
    with pytest.raises(UsageError) as err:
        kinds.get("oval")
    assert str(err.value) == "unknown widget 'oval'; allowed: round, square"
    with pytest.raises(UsageError, match="allowed: analytic, pim, curve, levelset, ftle-ridge"):
        TRUTHS.get("oval")


def test_a_plugin_truth_kind_is_named_not_imported_and_runs_from_a_scenario(rim_plugin):
    import sys

    assert TRUTHS.names()[-1] == "rim" and "rim_truth" not in sys.modules
    scn = load_scenario("star", ['truth.kind="rim"', "truth.samples=301", "duration=1"])
    assert type(scn.truth).__name__ == "RimTruth" and scn.truth.samples == 301
    with build_world(scn) as world:
        assert type(world.truth).__name__ == "Rim" and len(world.truth.line) == 301
    with pytest.raises(UsageError, match="'truth.levels' is not a setting"):
        load_scenario("star", ['truth.kind="rim"', "truth.levels=3"])


def test_a_plugin_that_takes_a_built_in_name_is_refused(rim_plugin, tmp_path):
    info = tmp_path / "rim_truth-0.1.dist-info"
    (info / "entry_points.txt").write_text("[lcs_testbed.truths]\npim = rim_truth:SPEC\n")
    registry._entry_points.cache_clear()
    with pytest.raises(PluginError, match="truth kind 'pim' of entry point 'rim_truth:SPEC'"):
        TRUTHS.get("pim")


def test_a_spec_is_what_its_kind_needs_and_nothing_else():
    spec = TRUTHS.get("pim")
    assert spec.shared and not TRUTHS.get("analytic").shared
    assert {f.name for f in dataclasses.fields(spec)} == {"name", "settings", "build", "shared"}


def test_a_plugin_backend_reads_its_own_table_and_runs(toy_backend, tmp_path):
    import sys

    load_scenario("star")
    assert BACKENDS.names()[-1] == "toy" and "toy_backend" not in sys.modules
    star = shipped_scenarios()["star"].read_text()
    toy = (star.replace('backend = "kinematic"', 'backend = "toy"')
           .replace("duration = 120.0", "duration = 1.0")
           .replace("[kinematic]\nrk4_step = 0.02", "[toy]\nstep = 0.025"))
    path = tmp_path / "toy.toml"
    path.write_text(toy)
    scn = load_scenario(str(path))
    assert type(scn.backend_settings).__name__ == "ToySettings"
    assert resolved_table(scn, {})["toy"] == {"step": 0.025}
    assert "kinematic" not in resolved_table(scn, {})
    with pytest.raises(UsageError) as bad:
        load_scenario(str(path), ["toy.stepp=0.05"])
    assert "'toy.stepp' is not a setting" in str(bad.value) and "\n" not in str(bad.value)
    with pytest.raises(UsageError, match=r"\[toy\] is read only by backend 'toy'"):
        load_scenario(str(path), ['backend="kinematic"', "toy.step=0.05"])
    with build_world(scn) as world:
        record = run_world(world)
    assert record.series["true_xy"].shape[:2] == (10, 3) and not record.faults
