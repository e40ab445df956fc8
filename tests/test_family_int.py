"""Tests of nnverify.certify.family_int (the integer-matrix certificate checks) and of
nnverify.geometry.ppl_lp (PPL's exact phase I), against separately written references."""

from __future__ import annotations

import itertools

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.certify.family_int as fi
from nnverify.geometry.assumption_exact import RATIONAL, phase1
from nnverify.geometry.ppl_lp import phase1 as ppl_phase1


# ---------------------------------------------------------------- rigorous float non-singularity
@st.composite
def int_matrices(draw):
    m = draw(st.integers(2, 6))
    rows = draw(st.lists(st.lists(st.integers(-6, 6), min_size=m, max_size=m), min_size=m, max_size=m))
    M = np.array(rows, dtype=np.int64)
    how = draw(st.sampled_from(["plain", "dup", "combo", "huge"]))
    if how == "dup":  # singular: a repeated row
        M[-1] = M[0]
    elif how == "combo":  # singular: an integer combination of two rows
        M[-1] = 3 * M[0] - 2 * M[1]
    elif how == "huge":  # ill-conditioned but maybe regular: a tiny perturbation of a singular one
        M = M * (1 << 40)
        M[-1] = M[0] + 1
    return M


@settings(max_examples=300, deadline=None)
@given(st.lists(int_matrices(), min_size=1, max_size=6))
def test_float_nonsingularity_never_claims_a_singular_matrix(mats):
    for M in mats:
        ok = fi._nonsingular_float(M[None].astype(float))[0]
        det = flint.fmpz_mat(M.tolist()).det()
        if ok:
            assert det != 0
        if det == 0:
            assert not ok


def test_float_nonsingularity_decides_well_conditioned_stacks():
    rng = np.random.default_rng(1)
    M = rng.integers(-5, 6, size=(200, 8, 8)) + 40 * np.eye(8, dtype=np.int64)  # diagonally dominant
    assert fi._nonsingular_float(M.astype(float)).all()


# ---------------------------------------------------------------- ridge graph
def _brute_components(S, a, b):
    lab = list(range(S))

    def find(x):
        while lab[x] != x:
            x = lab[x]
        return x

    for x, y in zip(a, b):
        rx, ry = find(x), find(y)
        if rx != ry:
            lab[max(rx, ry)] = min(rx, ry)
    return sorted({find(x) for x in range(S)})


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 40), st.lists(st.tuples(st.integers(0, 39), st.integers(0, 39)), max_size=60))
def test_components_match_union_find(S, edges):
    edges = [(x % S, y % S) for x, y in edges]
    a = np.array([x for x, _ in edges], dtype=np.intp)
    b = np.array([y for _, y in edges], dtype=np.intp)
    assert fi._components(S, a, b).tolist() == _brute_components(S, a.tolist(), b.tolist())


@settings(max_examples=100, deadline=None)
@given(st.integers(2, 4), st.data())
def test_ridge_matching_matches_brute_force(m, data):
    n = data.draw(st.integers(m + 1, m + 5))
    sets = data.draw(st.lists(st.sets(st.integers(0, n - 1), min_size=m, max_size=m), min_size=1, max_size=12,
                              unique_by=lambda s: tuple(sorted(s))))
    T = np.array([sorted(s) for s in sets], dtype=np.intp)
    ea, eb, miss = fi._ridge_matching(T, n, m)
    ridges = {}
    for k, row in enumerate(T.tolist()):
        for t in range(m):
            ridges.setdefault(tuple(row[:t] + row[t + 1:]), []).append((k, t))
    want_miss = sorted(k * m + t for occ in ridges.values() if len(occ) == 1 for k, t in occ)
    assert sorted(miss.tolist()) == want_miss
    pairs = {tuple(sorted(p)) for p in zip(ea.tolist(), eb.tolist())}
    want_pairs = {tuple(sorted((x[0], y[0]))) for occ in ridges.values() for x, y in itertools.combinations(occ, 2)}
    assert pairs <= want_pairs
    # every shared ridge connects its facets (the ranks propagate along these edges)
    assert fi._components(len(T), ea, eb).tolist() == _brute_components(
        len(T), [p[0] for p in want_pairs], [p[1] for p in want_pairs])


def test_integer_family_rejects_a_rank_deficient_facet():
    # points q_j = a_j / b_j: the square's corners (+-1, +-1); the claimed "facet" x = 1 of a
    # single point would be tight on one row only (rank 1 < 2)
    R = fi.IntRows([[1, 1], [1, -1], [-1, 1], [-1, -1]], [1, 1, 1, 1], 2)
    keys = np.arange(4, dtype=np.int64)
    N = fi.IntRows([[1, 0], [0, 1], [-1, 0], [0, -1]], [1, 1, 1, 1], 2)
    fi.check_int_family(R, keys, N, [(0, 1), (0, 2), (2, 3), (1, 3)], 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="tight set"):
        fi.check_int_family(R, keys, N, [(0, 1), (0, 2), (2, 3), (1,)], 2, "t", lambda k, T: [])
    N2 = fi.IntRows([[1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]], [1, 1, 1, 1, 2], 2)
    with pytest.raises(fi.CertificateRejected, match="do not span"):
        fi.check_int_family(R, keys, N2, [(0, 1), (0, 2), (2, 3), (1, 3), (0,)], 2, "t", lambda k, T: [])
    with pytest.raises(fi.CertificateRejected, match="no other listed facet"):
        fi.check_int_family(R, keys, fi.IntRows([[1, 0], [0, 1], [-1, 0]], [1, 1, 1], 2),
                            [(0, 1), (0, 2), (2, 3)], 2, "t", lambda k, T: [])


# ---------------------------------------------------------------- PPL's phase I against the field simplex
@settings(max_examples=80, deadline=None)
@given(st.integers(1, 4), st.data())
def test_ppl_phase1_agrees_with_the_field_simplex(m, data):
    k = data.draw(st.integers(1, 7))
    num = st.fractions(min_value=-3, max_value=3, max_denominator=5)
    cols = [[flint.fmpq(x.numerator, x.denominator) for x in data.draw(st.lists(num, min_size=m, max_size=m))]
            for _ in range(k)]
    b = [flint.fmpq(x.numerator, x.denominator) for x in data.draw(st.lists(num, min_size=m, max_size=m))]
    status, sol = ppl_phase1(cols, b)
    field = RATIONAL
    ref_status, _ = _field_phase1(cols, b, field)
    assert status == ref_status
    if status == "feasible":
        assert all(x >= 0 for x in sol)
        assert all(sum((sol[j] * cols[j][i] for j in range(k)), flint.fmpq(0)) == b[i] for i in range(m))
    else:
        assert all(sum((sol[i] * c[i] for i in range(m)), flint.fmpq(0)) <= 0 for c in cols)
        assert sum((sol[i] * b[i] for i in range(m)), flint.fmpq(0)) > 0
    assert phase1(cols, b, field)[0] == status


def _field_phase1(cols, b, field):
    """The field simplex (the algebraic path) on the same rational data: PPL switched off."""
    import nnverify.geometry.ppl as engine

    old = engine.PPL_MAX_ENTRIES
    engine.PPL_MAX_ENTRIES = 0
    try:
        return phase1(cols, b, field)
    finally:
        engine.PPL_MAX_ENTRIES = old


def test_greedy_pick_stays_inside_each_set():
    # a rank-1 set (all rows parallel) and a full set: the pick for the first must not borrow
    # rows of the data outside it, else a singular tight set could be "proven" regular
    Af = np.array([[1.0, 0.0], [2.0, 0.0], [0.0, 1.0], [3.0, 0.0], [np.nan, 0.0]])
    sets = [[1, 3], [0, 1, 2, 3], [2, 4]]  # different lengths: the shorter ones are padded
    sub = fi._greedy_batched(Af, sets, 2)
    for S, pick in zip(sets, sub.tolist()):
        assert set(pick) <= set(S)
    assert not fi._nonsingular_float(Af[sub[:1]])[0]
    R = fi.IntRows([[1, 0], [2, 0], [0, 1], [3, 0]], [1, 1, 1, 1], 2)
    with pytest.raises(fi.CertificateRejected, match="do not span"):
        fi._full_rank(R, [[0, 1, 3]], [0], 2, "t")
