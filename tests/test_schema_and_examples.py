"""The committed JSON Schema matches the models; every example is valid and at thesis settings."""

from __future__ import annotations

import json

import jsonschema
import pytest
import yaml

from roachevo.spec.loader import load_spec
from roachevo.spec.schema import SCHEMA_FILE, schema_text

from .conftest import EXAMPLES, ROOT

THESIS = ["flat-straight", "flat-curved", "hilly-straight", "hilly-curved"]


def test_committed_schema_has_not_drifted() -> None:
    committed = (ROOT / SCHEMA_FILE).read_text(encoding="utf-8")
    assert committed == schema_text(), (
        "schemas/ is stale: run `roachevo schema > schemas/roachevo-spec.schema.json`"
    )


def test_examples_exist_for_every_thesis_scenario() -> None:
    names = {p.stem for p in EXAMPLES}
    assert {"quickstart", *THESIS} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_is_valid_for_models_and_json_schema(path) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json")
    loaded = load_spec(path)
    assert loaded.spec.name == path.stem
    schema = json.loads((ROOT / SCHEMA_FILE).read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(schema).validate(yaml.safe_load(text))


@pytest.mark.parametrize("name", THESIS)
def test_thesis_examples_use_the_report_settings(name: str) -> None:
    spec = load_spec(ROOT / "examples" / f"{name}.yaml").spec
    assert spec.episode.steps == 800
    assert spec.episode.control_timestep == pytest.approx(0.003)
    assert spec.evolution.generations == 50
    assert {t.metric: t.weight for t in spec.objective.terms} == {
        "cost_of_transport": 0.025,
        "deviation": 1.0,
    }
    assert spec.terrain.kind == ("hills" if name.startswith("hilly") else "flat")
    assert spec.path.kind == ("straight" if name.endswith("straight") else "arc")
    assert spec.design_space.initial == "random"


def test_schema_rejects_what_the_models_reject() -> None:
    schema = json.loads((ROOT / SCHEMA_FILE).read_text(encoding="utf-8"))
    validator = jsonschema.Draft202012Validator(schema)
    assert not validator.is_valid({"optimiser": {"kind": "reinforce", "parents": 2}})
    assert not validator.is_valid({"robot": {"body": {"mass": -1}}})
    assert not validator.is_valid({"typo": 1})
    assert validator.is_valid({"optimiser": {"kind": "genetic", "parents": 2}})
