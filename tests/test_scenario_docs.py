"""docs/scenario.md is generated from the Scenario dataclass: the two must not drift."""

import dataclasses
from pathlib import Path

from abm.scenario import FAULT_KEYS, SCENARIO_KEYS, Faults, Scenario
from abm.scenario_docs import scenario_reference

DOC = Path(__file__).resolve().parent.parent / "docs" / "scenario.md"


def test_docs_scenario_md_matches_the_dataclass():
    assert DOC.read_text(encoding="utf-8") == scenario_reference(), (
        "docs/scenario.md is out of date: python -m abm.scenario_docs > docs/scenario.md"
    )


def test_every_key_is_documented_with_type_and_meaning():
    text = scenario_reference()
    for key in SCENARIO_KEYS | FAULT_KEYS:
        assert f"| `{key}` |" in text, key
    for cls in (Scenario, Faults):
        for f in dataclasses.fields(cls):
            assert f.metadata["toml"] and f.metadata["doc"], f.name
