"""Tests of nnverify.geometry.actionset: loading (SPEC section 2), merging, the API constructor, bad input."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import flint
import numpy as np
import pytest
import sympy as sp
from _bad_action_files import BAD_FILES
from hypothesis import given
from hypothesis import strategies as st

from nnverify import ActionSet, InvalidInput, action_set, load_action_set
from nnverify.geometry.actionset import parse_action_set, read_json_file

REPO = Path(__file__).resolve().parents[1]


def write(tmp_path, name, content) -> Path:
    p = tmp_path / f"{name}.json"
    if content is not None:
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
    return p


# ---------------------------------------------------------------- loading
def test_triangle_example():
    U = load_action_set(REPO / "examples" / "triangle.json")
    assert (U.size, U.dimension, U.arithmetic, U.name) == (4, 2, "algebraic", "triangle")
    assert U.exact_points[2][0] == sp.sqrt(3) / 2
    assert np.allclose(U.points[2], [np.sqrt(3) / 2, -0.5])
    assert U.source == str(REPO / "examples" / "triangle.json")


def test_json_numbers_exact_and_duplicates_merge(tmp_path):
    p = write(tmp_path, "dup", '{"actions": [[0.1, 0.2], [0, 0], [0.10, "1/5"], ["2/20", 0.2], [1, 0], [1.0, 0e5]],'
                                ' "extra": 1}')
    U = load_action_set(p)
    assert U.size == 3 and U.arithmetic == "rational"
    assert U.exact_points[0] == (0, 0)
    assert U.input_indices == ((1,), (0, 2, 3), (4, 5))
    assert U.exact_points[1] == (flint.fmpq(1, 10), flint.fmpq(1, 5))
    assert U.name is None and U.label == str(p)


def test_algebraic_duplicates_merge():
    U = action_set([[0, 0], ["sqrt(2)", 1], ["2/sqrt(2)", "1"], ["sqrt(8)/2", "sin(pi/2)"], ["sqrt(2)", 2]])
    assert U.size == 3 and U.input_indices == ((0,), (1, 2, 3), (4,))


def test_near_duplicates_stay_distinct():
    U = action_set([[0, 0], [1, 0], ["1 + 10**-30", 0]])
    assert U.size == 3
    # the float images coincide; the exact points differ
    assert U.points[1, 0] == U.points[2, 0]


def test_zero_moves_to_row_zero():
    U = action_set([[1, 2], [3, 4], [0, 0], [0, 0]])
    assert U.input_indices[0] == (2, 3) and np.all(U.points[0] == 0)
    assert U.nonzero_points.shape == (2, 2)


def test_array_constructors():
    Uf = action_set(np.array([[0.0, 0.0], [0.1, 0.0]]))
    assert Uf.arithmetic == "float" and Uf.exact_points is None and not Uf.is_exact
    assert Uf.exact_rational_points()[1][0] == flint.fmpq(*(0.1).as_integer_ratio())
    Ue = action_set(np.array([[0.0, 0.0], [0.1, 0.0]]), exact=True)
    assert Ue.arithmetic == "rational" and Ue.exact_points[1][0] != flint.fmpq(1, 10)
    Ui = action_set(np.array([[0, 0], [3, -1]]))
    assert Ui.arithmetic == "rational" and Ui.exact_points[1] == (3, -1)
    Um = action_set([[0, 0], [Fraction(1, 3), flint.fmpq(1, 7)], [sp.Rational(1, 2), "0.25"]])
    assert Um.arithmetic == "rational" and Um.exact_points[1] == (flint.fmpq(1, 3), flint.fmpq(1, 7))
    assert action_set(Um) is Um
    with pytest.raises(ValueError):  # float view is read-only
        Um.points[0, 0] = 1.0


def test_scaled_is_exact():
    U = action_set([[0, 0], [1, "1/3"]])
    V = U.scaled(flint.fmpq(3, 2))
    assert V.exact_points[1] == (flint.fmpq(3, 2), flint.fmpq(1, 2))
    W = action_set([[0, 0], ["sqrt(2)", 0]]).scaled(2)
    assert W.exact_points[1][0] == 2 * sp.sqrt(2)


def test_parse_action_set_from_object():
    U = parse_action_set(json.loads("[[0], [2], [-1]]"), where="inline")
    assert U.size == 3 and U.dimension == 1
    with pytest.raises(InvalidInput, match="inline: 'actions' is empty"):
        parse_action_set([], where="inline")


@given(st.lists(st.lists(st.integers(-3, 3), min_size=2, max_size=2), min_size=0, max_size=12), st.data())
def test_merge_property(rows, data):
    pos = data.draw(st.integers(0, len(rows)))
    rows = rows[:pos] + [[0, 0]] + rows[pos:]
    U = action_set(rows)
    distinct = {tuple(r) for r in rows}
    assert U.size == len(distinct)
    assert all(c == 0 for c in U.exact_points[0])
    seen = sorted(i for ix in U.input_indices for i in ix)
    assert seen == list(range(len(rows)))
    for k, ix in enumerate(U.input_indices):
        for i in ix:
            assert tuple(flint.fmpq(c) for c in rows[i]) == tuple(U.exact_points[k])
            assert np.array_equal(U.points[k], np.array(rows[i], dtype=float))


# ---------------------------------------------------------------- bad input (issue 2, point 2)
@pytest.mark.parametrize("name,content,needle", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_files_api(tmp_path, name, content, needle):
    p = write(tmp_path, name, content)
    with pytest.raises(InvalidInput) as exc:
        load_action_set(p)
    msg = str(exc.value)
    assert str(p) in msg, msg
    assert needle in msg, msg


def test_directory_is_not_a_file(tmp_path):
    with pytest.raises(InvalidInput, match="is a directory"):
        load_action_set(tmp_path)
    with pytest.raises(InvalidInput, match="no such file"):
        read_json_file(tmp_path / "nope.json")


BAD_ARRAYS = [
    ([], "empty"),
    ([[0, 0], [1]], "coordinates"),
    ([[1, 0], [0, 1]], "zero action"),
    (np.zeros((2, 2, 2)), "shape"),
    (np.zeros(3), "shape"),
    (np.array([[0.0, 0.0], [np.nan, 1.0]]), "finite"),
    (np.array([[0.0, 0.0], [np.inf, 1.0]]), "finite"),
    (np.array([[0, 0], [1j, 0]]), "complex"),
    ([[0.0, 0.0], [float("nan"), 1.0]], "finite"),
    ([[0, 0], ["one", 1]], "actions[1][0]"),
    ([[0, 0], [True, 1]], "actions[1][0]"),
    ([[0, 0], [None, 1]], "actions[1][0]"),
    ([[0.0, 0.0], ["1", 1.0]], "actions[1][0]"),
    ([[0, 0], 5], "actions[1]"),
    ("0,0", "list of points"),
    (7, "list of points"),
    ([[]], "dimension"),
]


@pytest.mark.parametrize("arr,needle", BAD_ARRAYS)
def test_bad_arrays_api(arr, needle):
    with pytest.raises(InvalidInput) as exc:
        action_set(arr, name="myset")
    assert "myset" in str(exc.value) and needle in str(exc.value)


def test_actionset_repr_and_type():
    U = action_set([[0], [1]])
    assert isinstance(U, ActionSet) and "size=2" in repr(U)


def test_memo_builds_once_and_peeks_without_building():
    from nnverify.geometry.actionset import action_set

    U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    calls = []
    assert U.memo("test.key") is None
    assert U.memo("test.key", lambda: calls.append(1) or "value") == "value"
    assert U.memo("test.key", lambda: calls.append(1) or "other") == "value"
    assert U.memo("test.key") == "value" and calls == [1]
