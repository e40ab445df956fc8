"""TransReal (nnverify.numbers.trans): polynomial form in atoms, lazy balls, exact zero tests, budgets."""

from __future__ import annotations

import contextlib
import io
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.numbers.trans as T
from nnverify.cli.main import main
from nnverify.errors import Undecided
from nnverify.numbers.exact import parse_coordinate
from nnverify.numbers.field import FieldElem
from nnverify.numbers.sign import exact_sign
from nnverify.numbers.trans import TransReal


def P(text: str):
    return parse_coordinate(text, where="t.json: actions[1][0]")


@pytest.mark.parametrize("text", [
    "sin(1/2) - sin(1/2)", "pi - pi", "E*pi - pi*E", "sin(1/2)**2 + cos(1/2)**2 - 1",
    "sin(1) - 2*sin(1/2)*cos(1/2)", "sinh(1) - (E - 1/E)/2", "exp(2) - E^2", "log(6) - log(2) - log(3)",
    "(sqrt(2)*pi)^2 - 2*pi^2", "sqrt(2+sqrt(3))*pi - (sqrt(6)+sqrt(2))/2*pi", "cos(10^400)^2 + sin(10^400)^2 - 1",
    "(sin(1/2) + sqrt(3)/2)*(sin(1/2) - sqrt(3)/2) - sin(1/2)^2 + 3/4",
])
def test_identities_are_exactly_zero(text):
    v = P(text)
    assert exact_sign(v) == 0


@pytest.mark.parametrize("text, sign", [("sin(1/3)", 1), ("pi - 22/7", -1), ("E - sqrt(2+sqrt(3))", 1),
                                        ("cos(10^400)", -1), ("log(2) - cbrt(2)/2", 1)])
def test_signs_of_nonzero_constants(text, sign):
    v = P(text)
    assert isinstance(v, TransReal) and exact_sign(v) == sign


def test_field_and_transcendental_arithmetic_agrees_with_floats():
    a, b, c = P("sin(1/2) + pi"), P("sqrt(2+sqrt(3))"), P("log(2)*E")
    x = (a * b - c) / (a + c)
    ref = ((0.479425538604203 + 3.141592653589793) * 1.9318516525781366 - 0.6931471805599453 * 2.718281828459045) / (
        0.479425538604203 + 3.141592653589793 + 0.6931471805599453 * 2.718281828459045)
    assert abs(float(x) - ref) < 1e-12
    assert isinstance(b, FieldElem)


def test_lazy_dag_is_exact_when_the_ball_cannot_decide():
    x = P("pi + sqrt(2)")
    s = P("sin(1/2)")
    y = x
    for _ in range(6):
        y = y * x + s
    z = y
    for _ in range(6):
        z = (z - s) / x
    assert exact_sign(z - x) == 0
    assert abs(float(z) - float(x)) < 1e-12


_ATOMS = ["pi", "E", "sin(1/2)", "log(2)", "sqrt(2)", "cbrt(2)", "sqrt(3)/2", "cos(10^400)", "sinh(1)", "3/7"]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(_ATOMS), min_size=2, max_size=5), st.lists(st.sampled_from("+-*"), min_size=4, max_size=4))
def test_cancellation_of_a_random_combination_is_exact(names, ops):
    """(v + w) - w = v and (v * w) / w = v for w != 0: an identity of the polynomial form."""
    vals = [P(n) for n in names]
    v = vals[0]
    for op, w in zip(ops, vals[1:]):
        v = v + w if op == "+" else v - w if op == "-" else v * w
    w = vals[-1]
    assert exact_sign((v + w) - w - v) == 0
    assert exact_sign((v * w) / w - v) == 0
    if exact_sign(v) != 0:
        assert exact_sign(v * v) == 1


def test_exact_budget_gives_undecided(monkeypatch):
    x = P("pi + sqrt(2+sqrt(3)) + sin(1/2)")
    y = P("E + cbrt(2) + log(2)")
    big = (x * y + 1) ** 3
    monkeypatch.setattr(T, "EXACT_BUDGET", 10)
    d = big - (x * y + 1) * (x * y + 1) * (x * y + 1)  # a true zero the balls cannot see
    with pytest.raises(Undecided, match="EXACT_BUDGET"):
        exact_sign(d)


def test_generic_atom_identity_is_undecided_with_enclosure():
    import sympy as sp

    u = TransReal(sp.atan(sp.Rational(1, 2)) + sp.atan(sp.Rational(1, 3)) - sp.pi / 4)
    with pytest.raises(Undecided) as exc:
        exact_sign(u)
    enc = exc.value.enclosures[0]
    assert enc["lower"] <= 0 <= enc["upper"]


def test_pickle_round_trip():
    import pickle

    v = P("sin(1/2)*sqrt(2) - pi")
    w = pickle.loads(pickle.dumps(v))
    assert exact_sign(w - v) == 0


# ---- the fuzz benchmark's slowest documents (3-D sets mixing transcendental constants and radicals)

SLOW_DOCUMENTS = [
    # 30 s before (the sympy tree printed for the message dominated); now Undecided by EXACT_BUDGET
    {"actions": [[0, 0, 0], ["((2)-(sqrt(2+sqrt(3))))-((-sqrt(3)/2)*(cos(10^400)))", "-3/7", "(-1)-(pi)"],
                 ["((sin(1/2))+(-3/7))+(1e-3)", "sqrt(2+sqrt(3))", "(2)*(0.25)"],
                 ["((sqrt(2))+(3))+(log(2))", "(1)-((2)-(1))", "pi"], ["cbrt(2)", "(E)-(-1)", "1"],
                 ["(-sqrt(3)/2)-(2)", "sin(1/2)", "-sqrt(3)/2"], ["0.25", "0", "sqrt(2)"]]},
    {"actions": [[0, 0, 0], ["(sqrt(3)/2)*((-1)+(cbrt(2)))", "1", "((-1)-(-sqrt(3)/2))-((sinh(1))-(-sqrt(3)/2))"],
                 ["(sqrt(3)/2)*(sqrt(2))", "((sin(1/2))*(sqrt(2+sqrt(3))))-((1)+(cos(10^400)))", "pi"],
                 ["((2)-(1))-((sqrt(2+sqrt(3)))-(sqrt(2)))", "log(2)", "((-sqrt(3)/2)+(-1))+((0.25)-(-3/7))"],
                 ["(-sqrt(3)/2)-((sqrt(2))+(cbrt(2)))", "((sqrt(2+sqrt(3)))-(1e-3))+(3)", "1e-3"]]},
    {"actions": [[0, 0, 0], ["(sin(1/2))*(1e-3)", "sqrt(2+sqrt(3))", "cbrt(2)"],
                 ["(sinh(1))-((pi)-(sqrt(2)))", "((pi)*(pi))+(sin(1/2))", "((-3/7)*(pi))+((sqrt(3)/2)*(0.25))"],
                 ["sqrt(2+sqrt(3))", "1", "(sqrt(2+sqrt(3)))-((pi)*(sqrt(3)/2))"], ["(-1)-((3)-(-3/7))", "2", "cos(10^400)"],
                 ["sinh(1)", "-sqrt(3)/2", "(sin(1/2))*(sin(1/2))"],
                 ["((sin(1/2))*(sinh(1)))-((log(2))+(3))", "sqrt(3)/2", "cbrt(2)"]]},
    {"actions": [[0, 0, 0], ["(0.25)-(sin(1/2))", "(-sqrt(3)/2)+((1)*(-1))", "2"],
                 ["((1e-3)-(-3/7))-((pi)+(sinh(1)))", "(E)-((sqrt(2))+(cbrt(2)))", "((sqrt(2))*(E))+(cbrt(2))"],
                 ["(cbrt(2))+(2)", "((0)+(cos(10^400)))+((sqrt(3)/2)+(1/2))", "sqrt(3)/2"],
                 ["sqrt(2)", "((3)-(sqrt(2+sqrt(3))))*((pi)+(0.25))", "((sqrt(2))*(sin(1/2)))+(-sqrt(3)/2)"],
                 ["-sqrt(3)/2", "-1", "1/2"], ["sqrt(2+sqrt(3))", "((-1)*(1e-3))-(cbrt(2))", "-sqrt(3)/2"]]},
]


def _check(tmp_path, doc) -> tuple[int, str]:
    f = tmp_path / "doc.json"
    f.write_text(json.dumps(doc))
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(["check", str(f), "--json"])
    return code, err.getvalue()


@pytest.mark.parametrize("k", range(len(SLOW_DOCUMENTS)))
def test_slow_fuzz_documents_end_undecided_by_the_count_budget(tmp_path, k):
    code, err = _check(tmp_path, SLOW_DOCUMENTS[k])
    assert code == 3 and "Traceback" not in err and "undecided" in err


@pytest.mark.parametrize("doc, expected", [
    ({"actions": [[0, 0, 0], ["pi", "sqrt(2)", "0"], ["sin(1/2)", "cbrt(2)", "0"], ["-E", "-sqrt(3)/2", "0"]]}, 1),
    ({"actions": [[0, 0, 0], ["pi", 0, 0], ["-E", 0, 0], [0, "sqrt(2)", 0], [0, "-sin(1/2)", 0], [0, 0, "cbrt(2)"],
                  [0, 0, "-log(2)"]]}, 0),
    ({"actions": [[0, 0, 0], ["sin(1/2)", "1", "0"], ["-sin(1/2)", "1", "0"], ["0", "-1", "pi"], ["0", "-1", "-pi"]]}, 0),
])
def test_three_d_sets_mixing_transcendentals_and_radicals_are_decided(tmp_path, doc, expected):
    code, err = _check(tmp_path, doc)
    assert code == expected, err


def test_delta_of_a_transcendental_set_matches_floats(tmp_path):
    doc = {"actions": [[0, 0, 0], ["sin(1/2)", "1", "0"], ["-sin(1/2)", "1", "0"], ["0", "-1", "pi"], ["0", "-1", "-pi"]]}
    f = tmp_path / "doc.json"
    f.write_text(json.dumps(doc))
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["check", str(f), "--json"]) == 0
    res = json.loads(out.getvalue())
    import itertools

    import numpy as np

    s, p = 0.479425538604203, 3.141592653589793
    U = np.array([[s, 1, 0], [-s, 1, 0], [0, -1, p], [0, -1, -p]])
    h = 0.5 * (U * U).sum(axis=1)
    best = 0.0
    for idx in itertools.combinations(range(4), 3):  # vertices of {x : <x, u> <= |u|^2 / 2}
        A = U[list(idx)]
        if abs(np.linalg.det(A)) < 1e-12:
            continue
        x = np.linalg.solve(A, h[list(idx)])
        if np.all(U @ x <= h + 1e-9):
            best = max(best, float(np.linalg.norm(x)))
    assert abs(res["delta"] - best) < 1e-9 and res["delta_certified"]


#: algebraic-only sets whose fields have no common field within the limits (a 9-gon at 9 pi/10 with
#: one coordinate sqrt(2+sqrt(3)); a 5-gon at pi/11 with one coordinate cbrt(2)): the quotient
#: test for rational values once divided elements of two fields and raised FieldTooLarge (exit 4)
FIELD_CLASH_DOCUMENTS = [{"actions": [[0, 0], ["(1/7)*cos(9*pi/10 + 2*pi*0/9)", "(1/7)*sin(9*pi/10 + 2*pi*0/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*1/9)", "(1/7)*sin(9*pi/10 + 2*pi*1/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*2/9)", "(1/7)*sin(9*pi/10 + 2*pi*2/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*3/9)", "(1/7)*sin(9*pi/10 + 2*pi*3/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*4/9)", "(1/7)*sin(9*pi/10 + 2*pi*4/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*5/9)", "(1/7)*sin(9*pi/10 + 2*pi*5/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*6/9)", "(1/7)*sin(9*pi/10 + 2*pi*6/9)"], ["sqrt(2+sqrt(3))", "(1/7)*sin(9*pi/10 + 2*pi*7/9)"], ["(1/7)*cos(9*pi/10 + 2*pi*8/9)", "(1/7)*sin(9*pi/10 + 2*pi*8/9)"]]}, {"actions": [[0, 0], ["cbrt(2)", "(1)*sin(1*pi/11 + 2*pi*0/5)"], ["(1)*cos(1*pi/11 + 2*pi*1/5)", "(1)*sin(1*pi/11 + 2*pi*1/5)"], ["(1)*cos(1*pi/11 + 2*pi*2/5)", "(1)*sin(1*pi/11 + 2*pi*2/5)"], ["(1)*cos(1*pi/11 + 2*pi*3/5)", "(1)*sin(1*pi/11 + 2*pi*3/5)"], ["(1)*cos(1*pi/11 + 2*pi*4/5)", "(1)*sin(1*pi/11 + 2*pi*4/5)"]]}]


@pytest.mark.parametrize("k", range(len(FIELD_CLASH_DOCUMENTS)))
def test_fields_without_a_common_field_end_undecided_not_internal_error(tmp_path, k):
    code, err = _check(tmp_path, FIELD_CLASH_DOCUMENTS[k])
    assert code == 3 and "Traceback" not in err and "internal error" not in err
