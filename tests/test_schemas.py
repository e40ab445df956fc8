"""The shipped JSON Schemas: printed by ``nnverify schema``, agree with the loaders."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nnverify.cli.main import main
from nnverify.errors import InvalidInput
from nnverify.geometry.actionset import _action_file, load_action_set, loads_json
from nnverify.loop.system import load_system
from nnverify.schemas import check_structure, schema, schema_errors

EX = Path(__file__).resolve().parents[1] / "examples"
SYSTEM_EXAMPLES = sorted(p for p in EX.glob("*.json") if "agents" in json.loads(p.read_text()))
ACTION_EXAMPLES = sorted(p for p in EX.glob("*.json") if p not in SYSTEM_EXAMPLES)


@pytest.mark.parametrize("name", ["actions", "system"])
def test_schema_command_prints_a_valid_draft_2020_12_schema(name, capsys):
    assert main(["schema", name]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == schema(name)
    jsonschema.Draft202012Validator.check_schema(printed)


def test_unknown_schema_is_usage_error(capsys):
    assert main(["schema", "graph"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_system_schema_is_self_contained_with_the_same_definitions():
    assert schema("system")["$defs"] == schema("actions")["$defs"]


@pytest.mark.parametrize("path", ACTION_EXAMPLES, ids=lambda p: p.name)
def test_action_examples_match_the_schema(path):
    assert schema_errors(json.loads(path.read_text()), "actions") == []
    load_action_set(path)


@pytest.mark.parametrize("path", SYSTEM_EXAMPLES, ids=lambda p: p.name)
def test_system_examples_match_the_schema(path):
    assert schema_errors(json.loads(path.read_text()), "system") == []
    load_system(path)


def test_schema_message_names_file_and_entry_when_the_loader_has_none():
    doc = {"actions": [[0, 0], [1, True]]}
    with pytest.raises(InvalidInput, match=r"f\.json: actions\[1\]\[1\]: .*nnverify schema actions"):
        check_structure(doc, "actions", where="f.json")


def test_loader_message_preferred(tmp_path):
    p = tmp_path / "s.json"
    p.write_text(json.dumps({"agents": 3, "edges": [[0, 1], [1, 2], [1, 1]], "actions": [[0, 0], [1, 0]]}))
    assert schema_errors(json.loads(p.read_text()), "system") == []  # the schema cannot see a self-loop
    p.write_text(json.dumps({"agents": 3, "edges": [[0, 1], [1, "2"]], "actions": [[0, 0], [1, 0]]}))
    assert schema_errors(json.loads(p.read_text()), "system")
    with pytest.raises(InvalidInput, match=r"edges\[1\]\[1\]"):
        load_system(p)


coord = st.one_of(st.integers(-5, 5), st.sampled_from(["1/2", "sqrt(2)", "-1/3"]), st.booleans(), st.none(),
                  st.just([1]), st.text(max_size=3))
point = st.lists(coord, min_size=0, max_size=3)
doc = st.one_of(st.fixed_dictionaries({"actions": st.lists(point, max_size=4)}),
                st.dictionaries(st.sampled_from(["actions", "name", "x"]), st.one_of(coord, point), max_size=3),
                st.lists(point, max_size=2))


@given(doc)
def test_schema_valid_whenever_the_exact_parser_accepts(d):
    """Soundness of the schema: it never rejects a document the exact parser (alone) accepts."""
    parsed = loads_json(json.dumps(d), where="h.json")  # numbers as their literal text, as the loader sees them
    try:
        _action_file(parsed, "h.json")
    except InvalidInput:
        return
    assert schema_errors(parsed, "actions") == []


def _doc_examples() -> list[dict]:
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "formats.md").read_text()
    return [json.loads(b) for b in re.findall(r"```json\n(.*?)```", text, flags=re.DOTALL)]


def test_every_example_of_the_format_docs_loads(tmp_path):
    docs = _doc_examples()
    assert len(docs) == 3
    for k, d in enumerate(docs):
        p = tmp_path / f"ex{k}.json"
        p.write_text(json.dumps(d))
        kind = "system" if "agents" in d else "actions"
        assert schema_errors(d, kind) == []
        (load_system if kind == "system" else load_action_set)(p)


LEAF = st.one_of(st.integers(-3, 3), st.floats(allow_nan=False), st.sampled_from(["", "s", "1/2", "x" * 1001]),
                 st.booleans(), st.none(), st.just([]), st.just({}), st.just([1]))
PT = st.one_of(st.lists(LEAF, max_size=3), LEAF)
PTS = st.one_of(st.lists(PT, max_size=4), LEAF)
SYS = st.fixed_dictionaries(
    {},
    optional={"agents": LEAF, "dimension": LEAF, "name": LEAF, "edges": st.one_of(st.lists(PT, max_size=4), LEAF),
              "actions": PTS, "agent_actions": st.one_of(st.lists(st.one_of(PTS, st.fixed_dictionaries(
                  {"actions": PTS}, optional={"name": LEAF})), max_size=3), LEAF),
              "distances": st.one_of(st.lists(LEAF, max_size=4), LEAF), "x0": st.one_of(st.lists(PT, max_size=4), LEAF)})


@given(SYS, st.sampled_from(["actions", "system"]))
def test_the_reduction_keeps_the_schema_verdict(doc, name):
    """schema_errors decides on reduced(doc); the full validator must agree on every document."""
    from nnverify.schemas import _validator, reduced

    v = _validator(name)
    assert v.is_valid(reduced(doc)) == v.is_valid(doc)
    assert (schema_errors(doc, name) == []) == v.is_valid(doc)


@given(SYS, st.one_of(st.none(), LEAF))
def test_plain_action_files_are_schema_valid(doc, name):
    """The fast acceptance of action-set files (no jsonschema import) only accepts documents
    the schema accepts, and accepts the plain ones."""
    from nnverify.schemas import _plain_action_file, _validator

    if name is not None:
        doc = {**doc, "name": name}
    if _plain_action_file(doc):
        assert _validator("actions").is_valid(doc)
    plain = {"name": "n", "actions": [[0, 0.5, "1/3"], [1, -2, "x" * 1000]], "other": None}
    assert _plain_action_file(plain) and _validator("actions").is_valid(plain)
