"""Fuzzing the number parser and the action-set loader with documents near the formats.

10,100 generated documents over the four properties (three are marked slow).
Every generated document must end in success, InvalidInput or Undecided — never another
exception (a traceback in the CLI) — and valid documents (drawn from a grammar of admissible
coordinates) must never be rejected.
"""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput, Undecided
from nnverify.geometry.actionset import parse_action_set
from nnverify.numbers.exact import parse_coordinate

_VALID_ATOMS = ["1", "2", "3", "1/2", "sqrt(2)", "sqrt(3)", "cos(pi/5)", "sin(2*pi/3)", "cos(pi/7)",
                "sin(1/2)", "log(2)", "pi", "E", "0.25", "cbrt(2)", "cos(2*pi/5)"]
_JUNK = ["", "(", ")", "^", "**", "e", "x", "9^9^9", "1e999", "nan", "--", "/0", "sqrt(-1)", "oo", ",", "1 2",
         "exp(exp(9))", "10^400", "2^(2^40)", "'", "\\", "[]", "{}", "null", "I", "zoo"]


@st.composite
def valid_expr(draw, depth=0):
    if depth > 2 or draw(st.booleans()):
        return draw(st.sampled_from(_VALID_ATOMS))
    op = draw(st.sampled_from(["+", "-", "*"]))
    return f"({draw(valid_expr(depth + 1))}){op}({draw(valid_expr(depth + 1))})"


@st.composite
def junk_expr(draw):
    parts = draw(st.lists(st.sampled_from(_VALID_ATOMS + _JUNK + ["+", "-", "*", "/", "(", ")"]), max_size=8))
    return "".join(parts)


def _classify(fn, *args, **kw):
    try:
        fn(*args, **kw)
        return "ok"
    except InvalidInput as exc:
        assert len(str(exc)) <= 400
        return "invalid"
    except Undecided:
        return "undecided"


@settings(max_examples=2500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(junk_expr())
def test_junk_strings_never_raise_other_errors(text):
    _classify(parse_coordinate, text, where="fuzz.json: actions[1][0]")


@pytest.mark.slow
@settings(max_examples=2500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_expr())
def test_valid_strings_are_never_rejected(text):
    assert _classify(parse_coordinate, text, where="fuzz.json: actions[1][0]") in ("ok", "undecided")


_json_leaf = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True),
                       st.sampled_from(_VALID_ATOMS + _JUNK), st.text(max_size=6))


@pytest.mark.slow
@settings(max_examples=2500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.recursive(_json_leaf, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=3), c, max_size=3),
                    max_leaves=12))
def test_action_documents_near_the_format(doc):
    _classify(parse_action_set, doc, where="fuzz.json")


@pytest.mark.slow
@settings(max_examples=2600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(valid_expr(), valid_expr()), min_size=1, max_size=2))
def test_valid_action_sets_are_never_rejected(rows):
    doc = [[0, 0]] + [list(r) for r in rows]
    assert _classify(parse_action_set, json.loads(json.dumps(doc)), where="fuzz.json") in ("ok", "undecided")
