"""sweeps/schema.json: the committed output of `slung schema` (not stale), a valid
draft 2020-12 schema that every shipped spec and scenario satisfies and that
rejects what the tool rejects (editors complete keys from it)."""
import glob
import json
import os
import subprocess

import jsonschema
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SCHEMA_FILE = os.path.join(SOURCE, "sweeps", "schema.json")


@pytest.fixture(scope="module")
def schema():
    with open(SCHEMA_FILE) as f:
        return json.load(f)


def test_committed_schema_is_what_slung_schema_writes(schema):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    p = subprocess.run([SLUNG, "schema"], capture_output=True, text=True, timeout=60, check=True)
    assert json.loads(p.stdout) == schema, "sweeps/schema.json is stale: run `slung schema -o sweeps/schema.json`"


def test_is_a_draft_2020_12_schema(schema):
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


SPECS = sorted(p for p in glob.glob(os.path.join(SOURCE, "sweeps", "*.json")) if not p.endswith("schema.json"))
SCENARIOS = sorted(glob.glob(os.path.join(SOURCE, "sweeps", "scenarios", "*.json")))


@pytest.mark.parametrize("path", SPECS, ids=os.path.basename)
def test_every_shipped_spec_validates(schema, path):
    with open(path) as f:
        errors = [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(json.load(f))]
    assert not errors, errors


@pytest.mark.parametrize("path", SCENARIOS, ids=os.path.basename)
def test_every_shipped_scenario_validates_as_a_scenario(schema, path):
    scenario_schema = {"$ref": "#/$defs/scenario", "$defs": schema["$defs"]}
    with open(path) as f:
        errors = [e.message for e in jsonschema.Draft202012Validator(scenario_schema).iter_errors(json.load(f))]
    assert not errors, errors


def test_shipped_lists_are_not_empty():
    assert len(SPECS) >= 8 and len(SCENARIOS) >= 2


BAD = [
    ({"base": {"plant": {"load": {"mas": 0.2}}}}, "'mas' was unexpected"),
    ({"base": {"plant": {"load": {"mass": "heavy"}}}}, "is not of type 'number'"),
    ({"base": {"plant": {"load": {"mass": -1}}}}, "minimum"),
    ({"base": {"control": {"rbf": {"neurons": 2.5}}}}, "is not of type 'integer'"),
    ({"grdi": {"plant.load.mass": [0.1]}}, "'grdi' was unexpected"),
    ({"expect": [{"metric": "tracking_rms", "statistic": "quantile", "max": 1}]}, "'q' is a required property"),
    ({"expect": [{"metric": "tracking_rms", "statistic": "mean"}]}, "is not valid under any of the given schemas"),
    ({"expect": [{"metric": "tracking_rms", "statistic": "avg", "max": 1}]}, "'avg' is not one of"),
    ({"expect": [{"metric": "tracking_rms", "max": 1}]}, "'statistic' is a required property"),
    ({"expect": [{"metric": "tracking_rms", "statistic": "max", "max": 1, "where": {"plant.load.mass": {"below": 1}}}]},
     "'below' was unexpected"),
    ({"random": {"method": "morris", "samples": 4, "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}}},
     "should not be valid"),
    ({"random": {"method": "lhs", "samples": 4, "levels": 4, "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}}},
     "should not be valid"),
    ({"random": {"method": "lhs", "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}}},
     "'samples' is a required property"),
    ({"random": {"method": "morris", "levels": 5, "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}}},
     "is not a multiple of 2"),
]


@pytest.mark.parametrize("spec,message", BAD)
def test_rejects_what_the_tool_rejects(schema, spec, message):
    messages = [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(spec)]
    assert any(message in m for m in messages), messages


def test_keys_carry_units_and_descriptions(schema):
    mass = schema["$defs"]["scenario"]["properties"]["plant"]["properties"]["load"]["properties"]["mass"]
    assert "kg" in json.dumps(mass) and mass.get("description")
