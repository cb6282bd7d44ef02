"""The registries of the pluggable kinds (docs/design.md "Registries"): a name is registered
once, an unknown one is one line with the allowed names, and a truth kind from another package,
found under the entry point group ``lcs_testbed.truths``, is usable from a scenario like a
built-in one (a fake installed package: a ``.dist-info`` folder on ``sys.path``)."""

from __future__ import annotations

import dataclasses

import pytest

from testbed import registry
from testbed.errors import UsageError
from testbed.groundtruth.truths import TRUTHS
from testbed.registry import PluginError, Registry, Spec
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario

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


@pytest.fixture
def rim_plugin(tmp_path, monkeypatch):
    """The package ``rim_truth`` installed on ``sys.path`` with its entry point, and the truth
    registry put back as it was afterwards."""
    info = tmp_path / "rim_truth-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: rim-truth\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[lcs_testbed.truths]\nrim = rim_truth:SPEC\n")
    (tmp_path / "rim_truth.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(TRUTHS, "_specs", dict(TRUTHS._specs))
    monkeypatch.setattr(TRUTHS, "_plugged", set(TRUTHS._plugged))
    registry._entry_points.cache_clear()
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
