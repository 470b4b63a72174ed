"""The wire contract seen from Python: a client in another language can read the JSON Schemas that
`hemocosim schema` writes, they are valid JSON Schema (draft 2020-12), and they accept the
messages a Python participant would write and refuse malformed ones."""
import json
import os
import subprocess

import jsonschema
import pytest

BIN = os.environ.get("HEMOCOSIM_BIN", "target/debug/hemocosim")


@pytest.fixture(scope="module")
def schemas(tmp_path_factory):
    out = tmp_path_factory.mktemp("schemas")
    subprocess.run([BIN, "schema", "--out", str(out)], check=True)
    return {p.name: json.loads(p.read_text()) for p in out.iterdir()}


@pytest.fixture(scope="module")
def document():
    text = subprocess.run([BIN, "schema"], check=True, capture_output=True, text=True).stdout
    return json.loads(text)


def test_every_schema_is_valid_draft_2020_12(schemas):
    assert len(schemas) == 7
    for name, schema in schemas.items():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$schema"].endswith("2020-12/schema"), name


def test_document_names_topics_and_version(document):
    assert document["schema_version"] == 2
    topics = {v["topic"] for v in document["types"].values()}
    assert topics == {"interface", "response", "header", "iteration", "timing", "heart_load",
                      "heart_output"}


def test_python_written_messages_validate(schemas):
    state = {
        "step": 3, "time_s": 0.003, "dt_s": 1e-3, "q_in_m3_s": 1.2e-6,
        "p_proximal_pa": 12000.0, "p_distal_pa": 11000.0, "iteration": 0, "flags": 1,
    }
    jsonschema.validate(state, schemas["hemocosim.InterfaceState.schema.json"])
    header = {
        "wall_clock_unix_ns": 1, "beat": 0, "schema_version": 2, "pid": 42,
        "participant": "heart", "run_id": "my-run_1",
    }
    jsonschema.validate(header, schemas["hemocosim.RunHeader.schema.json"])


@pytest.mark.parametrize("patch", [
    {"step": -1},                 # unsigned
    {"q_in_m3_s": "fast"},        # number
    {"extra": 1},                 # unknown field
])
def test_malformed_messages_are_refused(schemas, patch):
    state = {
        "step": 3, "time_s": 0.003, "dt_s": 1e-3, "q_in_m3_s": 1.2e-6,
        "p_proximal_pa": 12000.0, "p_distal_pa": 11000.0, "iteration": 0, "flags": 1,
    }
    state.update(patch)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(state, schemas["hemocosim.InterfaceState.schema.json"])


def test_bad_run_id_and_participant_are_refused(schemas):
    header = {
        "wall_clock_unix_ns": 1, "beat": 0, "schema_version": 2, "pid": 42,
        "participant": "lungs", "run_id": "my run",
    }
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(header, schemas["hemocosim.RunHeader.schema.json"])
