"""``fastplan schema``: a valid JSON Schema that accepts every bundled example request."""

import json
import re
from pathlib import Path

import jsonschema
import pytest
import yaml
from click.testing import CliRunner

from fastplan_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "configs" / "requests").glob("*.y*ml"))


class EditorLoader(yaml.SafeLoader):
    """A YAML loader with YAML 1.2's core rules, as editors (yaml-language-server) use:
    timestamps stay strings (PyYAML's 1.1 rules would turn ``start:`` into a datetime) and only
    true/false are booleans (1.1 reads the on/off mode's ``off:`` key as False)."""


EditorLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:timestamp"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
for _first in list(EditorLoader.yaml_implicit_resolvers):
    EditorLoader.yaml_implicit_resolvers[_first] = [
        (tag, rx) for tag, rx in EditorLoader.yaml_implicit_resolvers[_first]
        if tag != "tag:yaml.org,2002:bool"]
EditorLoader.add_implicit_resolver("tag:yaml.org,2002:bool",
                                   re.compile(r"^(?:true|false)$"), list("tf"))


@pytest.fixture(scope="module")
def schema():
    r = CliRunner().invoke(main, ["schema"])
    assert r.exit_code == 0 and r.stderr == ""
    doc = json.loads(r.stdout)
    jsonschema.Draft202012Validator.check_schema(doc)
    return doc


def test_schema_header(schema):
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["title"] == "fastplan observation request, version 1"
    assert schema["type"] == "object" and "observations" in schema["required"]


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_bundled_examples_validate(schema, path):
    assert EXAMPLES
    doc = yaml.load(path.read_text(), Loader=EditorLoader)
    jsonschema.validate(doc, schema, cls=jsonschema.Draft202012Validator)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("observations"), "'observations' is a required property"),
    (lambda d: d["observations"][0].update(duration=20), "20 is not of type 'string'"),
    (lambda d: d["observations"][0].update(start="2026-12-13T16:00:00"), "does not match"),
    (lambda d: d.update(rat="10 Hz"), "Additional properties are not allowed"),
])
def test_schema_rejects_what_the_parser_rejects(schema, edit, message):
    doc = yaml.load(EXAMPLES[0].read_text(), Loader=EditorLoader)
    edit(doc)
    errors = [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(doc)]
    errors += [c.message for e in jsonschema.Draft202012Validator(schema).iter_errors(doc)
               for c in (e.context or [])]
    assert any(message in m for m in errors), errors
