"""A setting is chosen on the tuning split alone (testbed.studies.tune, docs/trackers.md "The
held-out protocol")."""

from __future__ import annotations

import pytest

from testbed.settings.scenario import toml_literal
from testbed.studies.case_generator import load_suite
from testbed.studies.tune import SPLIT, tuning_suite


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LCS_TESTBED_CACHE", str(tmp_path / "cache"))


def test_the_tuning_suite_is_the_tuning_split_once_per_value_and_nothing_else():
    assert SPLIT == "tuning"
    tuning = {case.label: case for case in load_suite("tuning").cases}
    heldout = {case.overrides for case in load_suite("heldout").cases}
    suite = tuning_suite("zero_noise", [0.3, 1.0])
    assert len(suite.cases) == 2 * len(tuning)
    for case in suite.cases:
        label, setting = case.label.split("@")
        source = tuning[label]
        assert case.scenario == source.scenario
        assert case.overrides[:-1] == source.overrides, "the split's case, unchanged"
        key, value = setting.split("=")
        assert case.overrides[-1] == f"strategy.{key}={toml_literal(float(value))}", \
            "and the one setting"
        assert case.overrides[:-1] not in heldout
    assert {c.overrides[-1] for c in suite.cases} == {"strategy.zero_noise=0.3",
                                                      "strategy.zero_noise=1.0"}
