"""PPL (pplpy) as engine and as oracle for the rational geometry.

The oracle here calls PPL directly (its own constraint translation, not nnverify.geometry.ppl)
and is compared field by field with nnverify: the vertex set of V_U(0), delta^2 exactly, the
(A1) verdict, the margin polar; and the old exact path (float-guided gift-wrapping, forced by
a zero PPL budget) must agree with the PPL path.  The certificate checker's batched rational
path is tampered with to show that it rejects.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import flint
import ppl as pplpy
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.geometry.ppl as engine
import nnverify.geometry.ppl_lp as ppl_lp
from nnverify.certify.delta import verify_delta_certificate, verify_polar_certificate
from nnverify.errors import NotCertified
from nnverify.geometry.actionset import action_set, load_action_set
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.geometry.polar import max_norm_polar
from nnverify.geometry.voronoi import (
    UnboundedCell,
    cell_halfspaces,
    cell_vertices,
    delta,
)
from nnverify.strategies import action_sets


# ---------------------------------------------------------------- the oracle (PPL directly)
def _ints(row):
    fr = [Fraction(int(c.p), int(c.q)) for c in row]
    den = math.lcm(*(f.denominator for f in fr))
    return [int(f * den) for f in fr]


def oracle_polar(rows, rhs):
    """Vertices of {x : <r_j, x> <= rhs_j} as a set of Fraction tuples, or None if unbounded."""
    cs = pplpy.Constraint_System()
    for r, b in zip(rows, rhs):
        a = _ints(list(r) + [b])
        cs.insert(pplpy.Linear_Expression(a[:-1], -a[-1]) <= 0)
    out = set()
    for g in pplpy.C_Polyhedron(cs).minimized_generators():
        if not g.is_point():
            return None
        d = int(g.divisor())
        out.add(tuple(Fraction(int(c), d) for c in g.coefficients()))
    return out


def oracle_a1(U):
    """(A1) by PPL: the cone {c : <u_j, c> <= 0} is {0}."""
    cs = pplpy.Constraint_System()
    rows = [_ints(r) for r in U.exact_rational_points()[1:]]
    for a in rows:
        if any(a):
            cs.insert(pplpy.Linear_Expression(a, 0) <= 0)
    if not any(any(a) for a in rows):
        return False
    return all(g.is_point() for g in pplpy.C_Polyhedron(cs).minimized_generators())


def oracle_cell(U):
    rows = [r for r in U.exact_rational_points()[1:]]
    return oracle_polar(rows, [sum((c * c for c in r), flint.fmpq(0)) / 2 for r in rows])


def _fr(v):
    return tuple(Fraction(int(c.p), int(c.q)) for c in v)


def check_against_oracle(U, *, old_path: bool = False, monkeypatch=None):
    """Every field nnverify reports for a rational set, against the PPL oracle."""
    holds = oracle_a1(U)
    a1 = check_a1(U, exact=True)
    assert a1.holds is holds, U.label
    assert verify_a1(U, a1, raise_on_failure=True)
    if not holds:
        if U.size * U.dimension <= 200:  # an unbounded cell with many vertices costs PPL seconds
            assert oracle_cell(U) is None
            with pytest.raises(UnboundedCell):
                delta(U, exact=True)
        return
    want = oracle_cell(U)
    d = delta(U, exact=True)
    got = {_fr(v) for v in d.vertices_exact}
    assert got == want
    assert len(d.vertices_exact) == len(want)
    best = max(sum(c * c for c in v) for v in want)
    assert Fraction(int(d.value_sq_exact.p), int(d.value_sq_exact.q)) == best
    assert verify_delta_certificate(U, d.certificate) == d.value_sq_exact
    assert {_fr(v) for v in cell_vertices(U, exact=True)} == want
    # the irredundant H-representation: exactly the rows whose constraint is tight on a facet
    hrep = cell_halfspaces(U, exact=True)
    assert oracle_polar(hrep.A_exact, hrep.b_exact) == want
    # the margin polar {x : <u_j, x> <= 1}
    rows = [r for r in U.exact_rational_points()[1:]]
    mp = oracle_polar(rows, [flint.fmpq(1)] * len(rows))
    r = max_norm_polar(rows, exact=True)
    assert {_fr(v) for v in r.vertices_exact} == mp
    assert Fraction(int(r.value_sq_exact.p), int(r.value_sq_exact.q)) == max(sum(c * c for c in v) for v in mp)
    assert verify_polar_certificate(rows, r.certificate) == r.value_sq_exact
    if old_path:  # the pre-PPL exact path (float-guided gift-wrapping) on the same data
        monkeypatch.setattr(engine, "PPL_MAX_ENTRIES", 0)
        U2 = action_set([list(r) for r in U.exact_rational_points()])
        d2 = delta(U2, exact=True)
        monkeypatch.undo()
        assert {_fr(v) for v in d2.vertices_exact} == want
        assert d2.value_sq_exact == d.value_sq_exact
        assert "PPL" not in d2.method


def cross(m, a=1):
    return [[0] * m] + [[s * a if k == i else 0 for k in range(m)] for i in range(m) for s in (1, -1)]


def cube(m, a=1):
    import itertools

    return [[0] * m] + [list(p) for p in itertools.product((-a, a), repeat=m)]


FIXED = {
    "cross1": cross(1), "cross2": cross(2, 3), "cross3": cross(3), "cross4": cross(4, 2), "cross6": cross(6),
    "cube3": cube(3), "cube4": cube(4), "cube5": cube(5, 2),
    "triangle": [[0, 0], [1, 0], ["-1/2", "1/2"], ["-1/2", "-1/2"]],
    "simplex3": [[0, 0, 0], [1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]],
    "lattice3": [[0, 0, 0]] + [[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)],
    "half_space": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0]],
    "flat": [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]],
    "float": [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [-0.3, 0.2, 0.0], [0.0, -0.7, 0.1], [0.0, 0.0, -1.0 / 3], [0.2, 0.2, 0.2]],
}


@pytest.mark.parametrize("name", sorted(FIXED))
def test_fixed_cases_against_oracle(name, monkeypatch):
    check_against_oracle(action_set(FIXED[name]), old_path=True, monkeypatch=monkeypatch)


def test_methods_say_ppl():
    U = action_set(cube(4))
    assert "PPL" in delta(U, exact=True).method
    assert check_a1(action_set(cross(3))).certificate.method == "PPL"


# ---------------------------------------------------------------- Hypothesis-drawn rational sets
@st.composite
def framed_sets(draw):
    """The inputs of tests/test_certificates.py and tests/test_voronoi.py: a cross frame plus points."""
    m = draw(st.integers(2, 4))
    n = draw(st.integers(0, 10))
    extra = draw(st.lists(st.tuples(*[st.integers(-5, 5)] * m), min_size=n, max_size=n))
    frame = [[flint.fmpq(draw(st.integers(3, 9)), draw(st.integers(1, 3))) * s if k == i else 0
              for k in range(m)] for i in range(m) for s in (1, -1)]
    return [[0] * m] + frame + [list(p) for p in extra]


@settings(max_examples=40)
@given(framed_sets())
def test_framed_sets_against_oracle(pts):
    check_against_oracle(action_set(pts))


@settings(max_examples=40)
@given(action_sets(dimension=st.integers(1, 4), max_size=12, satisfies_a1=None, exact=st.booleans()))
def test_strategy_sets_against_oracle(U):
    check_against_oracle(U)


@settings(max_examples=15)
@given(action_sets(dimension=st.integers(3, 5), min_size=8, max_size=30, satisfies_a1=True))
def test_old_path_agrees_with_ppl(U):
    import _pytest.monkeypatch

    mp = _pytest.monkeypatch.MonkeyPatch()
    try:
        check_against_oracle(U, old_path=True, monkeypatch=mp)
    finally:
        mp.undo()


# ---------------------------------------------------------------- peer cases (cddlib)
SLOW_PEERS = {"cdd_cube12", "cdd_cross12", "cdd_cross10", "cdd_cube10"}


def _peers(peer_cases, slow: bool):
    return [p for p in sorted(peer_cases.glob("*.json")) if (p.stem in SLOW_PEERS) is slow]


QUICK_PEERS = ("cdd_cube6", "cdd_cubocta", "cdd_dodeca", "cdd_fail_ex1", "cdd_fail_cube6_drop", "cdd_kkd18_4",
               "cdd_reg24", "cdd_rhomtria", "cdd_project1res", "cdd_icododeca")


@pytest.mark.parametrize("name", QUICK_PEERS)
def test_quick_peer_cases_against_oracle(peer_cases, name):
    check_against_oracle(load_action_set(peer_cases / f"{name}.json"))


@pytest.mark.slow
def test_peer_cases_against_oracle(peer_cases):
    files = _peers(peer_cases, False)
    assert len(files) >= 20
    for p in files:
        check_against_oracle(load_action_set(p))


@pytest.mark.slow
def test_big_peer_cases_against_oracle(peer_cases):
    for p in _peers(peer_cases, True):
        check_against_oracle(load_action_set(p))


# ---------------------------------------------------------------- guards and budgets
def test_budget_is_a_count():
    assert engine.within_budget(10, 3)
    assert not engine.within_budget(0, 3)  # never an empty constraint system
    assert not engine.within_budget(10, engine.PPL_MAX_DIM + 1)
    assert not engine.within_budget(engine.PPL_MAX_ENTRIES // 4 + 1, 4)
    rows = [tuple(flint.fmpq(c) for c in r) for r in cross(2)[1:]]
    with pytest.raises(engine.PplBudget):
        engine.polar(rows * (engine.PPL_MAX_ENTRIES // 4), [flint.fmpq(1)] * (len(rows) * (engine.PPL_MAX_ENTRIES // 4)))
    with pytest.raises(engine.PplBudget):
        ppl_lp.cone_direction([], 2)


def test_zero_rows_give_a_direction_without_calling_ppl():
    c = ppl_lp.cone_direction([(flint.fmpq(0), flint.fmpq(0))], 2)
    assert c == (flint.fmpq(1), flint.fmpq(0))


def test_unbounded_cell_gives_a_ray():
    rows = [tuple(flint.fmpq(c) for c in r) for r in ([1, 0], [0, 1], [-1, 0])]
    kind, c = engine.polar(rows, [flint.fmpq(1)] * 3)
    assert kind == "ray" and all(sum(a * b for a, b in zip(r, c)) <= 0 for r in rows)
    with pytest.raises(UnboundedCell, match=r"\(A1\) fails"):
        delta([[0, 0], [1, 0], [0, 1], [-1, 0]], exact=True)


def test_beyond_budget_falls_back(monkeypatch):
    U = action_set(cube(3))
    monkeypatch.setattr(engine, "PPL_MAX_ENTRIES", 5)
    d = delta(U, exact=True)
    assert "PPL" not in d.method and d.value_sq_exact == oracle_max(U) == flint.fmpq(9, 4)
    monkeypatch.setattr(engine, "PPL_MAX_FACES", 0)
    monkeypatch.setattr(engine, "PPL_MAX_ENTRIES", 10 ** 6)
    # both conv(Q) and conv(vertices) non-simplicial -> face lists needed -> over the face budget
    U = load_rows_reg24()
    d = delta(U, exact=True)
    assert "PPL" not in d.method
    assert verify_delta_certificate(U, d.certificate) == d.value_sq_exact


def load_rows_reg24():
    # the 24-cell: vertices are the permutations of (+-1, +-1, 0, 0)
    import itertools

    pts = {p for a in itertools.permutations([1, 1, 0, 0]) for s in itertools.product((1, -1), repeat=4)
           for p in [tuple(x * y for x, y in zip(a, s))]}
    return action_set([[0, 0, 0, 0]] + [list(p) for p in sorted(pts)])


def test_face_lists_certificate():
    U = load_rows_reg24()
    d = delta(U, exact=True)
    assert "face lists" in d.method
    assert d.certificate.faces or d.certificate.dual_faces
    assert verify_delta_certificate(U, d.certificate) == d.value_sq_exact == oracle_max(U)


def oracle_max(U):
    best = max(sum(c * c for c in v) for v in oracle_cell(U))
    return flint.fmpq(best.numerator, best.denominator)


# ---------------------------------------------------------------- the batched checker rejects
def _cube_cert():
    U = action_set(cross(6, 2))  # V_U(0) = [-1, 1]^6: 64 vertices, simplicial conv(Q)
    d = delta(U, exact=True)
    assert len(d.certificate.facets) == 64 and d.certificate.dual is None
    return U, d.certificate


def _reject(U, cert, match):
    with pytest.raises(NotCertified, match=match):
        verify_delta_certificate(U, cert)


def test_batched_checker_rejects_tampering():
    U, c = _cube_cert()
    assert verify_delta_certificate(U, c) == 6
    F = list(c.facets)
    _reject(U, dataclasses.replace(c, facets=tuple(F[1:]), argmax=0), "lies in no other listed facet")
    _reject(U, dataclasses.replace(c, facets=tuple(F + [F[0]])), "repeats")
    a, T = F[3]
    bigger = tuple(x * flint.fmpq(11, 10) for x in a)
    _reject(U, dataclasses.replace(c, facets=tuple(F[:3] + [(bigger, T)] + F[4:])), "outside|tight set")
    smaller = tuple(x * flint.fmpq(9, 10) for x in a)
    _reject(U, dataclasses.replace(c, facets=tuple(F[:3] + [(smaller, T)] + F[4:])), "tight set")
    _reject(U, dataclasses.replace(c, facets=tuple(F[:3] + [(a, T[:-1])] + F[4:])), "tight set")
    _reject(U, dataclasses.replace(c, value_sq=flint.fmpq(5)), "value")


def test_batched_checker_rejects_a_rank_deficient_facet():
    # q = the 8 points (+-1, +-1, +-1) plus the 2 points (0, 0, +-2): a fake "facet" normal
    # (0, 0, 1/2) touches only (0, 0, 2): tight set of rank 1
    pts = [[0, 0, 0]] + cube(3)[1:] + [[0, 0, 2], [0, 0, -2]]
    res = max_norm_polar(pts[1:], exact=True)
    F = list(res.certificate.facets)
    fake = ((flint.fmpq(0), flint.fmpq(0), flint.fmpq(1, 2)), (8,))
    with pytest.raises(NotCertified):
        verify_polar_certificate(pts[1:], dataclasses.replace(res.certificate, facets=tuple(F + [fake])))


def test_dual_certificate_checked_and_tampering_rejected():
    U = action_set(cube(6))  # V_U(0) = cross polytope: 12 vertices, dual list of 64 facets
    d = delta(U, exact=True)
    c = d.certificate
    assert c.dual is not None and len(c.dual) == 64
    assert verify_delta_certificate(U, c) == d.value_sq_exact == oracle_max(U)
    _reject(U, dataclasses.replace(c, dual=c.dual[1:]), "lies in no other listed facet")
    j, S = c.dual[0]
    _reject(U, dataclasses.replace(c, dual=((j, S[:-1]),) + c.dual[1:]), "tight set")
