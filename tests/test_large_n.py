"""Tests of nnverify.bounds.large_n: the certified large-N worst case of ||z|| over Psi."""

from __future__ import annotations

import dataclasses

import flint
import numpy as np
import pytest

from nnverify.bounds.consensus import consensus_bounds, corrected_bound
from nnverify.bounds.large_n import large_n_applies, large_n_worst_case, verify_large_n
from nnverify.bounds.worst_case import psi_worst_case
from nnverify.errors import InvalidInput, NotCertified
from nnverify.loop.graphs import cycle_graph, path_graph, triangle_strip_graph
from nnverify.loop.system import in_psi, make_system
from nnverify.study.design import triangle_actions

CROSS = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]


def strip(N, delta=None):
    return make_system(triangle_strip_graph(N), triangle_actions(1.0 / N if delta is None else delta, 0.0))


@pytest.fixture(scope="module")
def strip40():
    S = strip(40)
    return S, large_n_worst_case(S)


@pytest.mark.parametrize("S", [pytest.param(strip(6), marks=pytest.mark.slow),
                               pytest.param(make_system(path_graph(6), CROSS), marks=pytest.mark.slow),
                               make_system(cycle_graph(5), CROSS)])
def test_encloses_exact_vertex_maximum(S):
    """lower <= max ||z||^2 over Psi (exact vertex enumeration) <= upper, for K = 0, 1, 2."""
    exact = psi_worst_case(S, mode="exact")
    assert exact.lower_sq_exact == exact.upper_sq_exact
    for K in (0, 1, 2):
        r = large_n_worst_case(S, modes=K)
        assert r.lower_sq_exact <= exact.upper_sq_exact <= r.upper_sq_exact
        assert r.upper_sq_exact <= r.corrected_sq_exact


def test_witness_in_psi_and_value_exact(strip40):
    S, r = strip40
    assert in_psi(S, [list(row) for row in r.witness_exact], closed=True, exact=True)
    x = r.witness_exact
    z2 = sum(((x[i][c] - x[j][c]) ** 2 for i, j in S.graph.edges for c in range(2)), flint.fmpq(0))
    assert z2 == r.lower_sq_exact
    assert r.lower ** 2 <= float(r.lower_sq_exact) * (1 + 1e-15)
    assert r.upper ** 2 >= float(r.upper_sq_exact) * (1 - 1e-15)


def test_bounds_beat_closed_form_and_agree_with_dense_engine(strip40):
    """Gap well below the closed form's 1.35; the dense engine's own enclosure overlaps ours."""
    S, r = strip40
    assert r.gap < 1.1
    assert abs(float(r.corrected_sq_exact) ** 0.5 - corrected_bound(S)) < 1e-4 * corrected_bound(S)
    dense = psi_worst_case(S)
    assert r.lower_sq_exact <= dense.upper_sq_exact and dense.lower_sq_exact <= r.upper_sq_exact


def test_verify_large_n_rechecks(strip40):
    S, r = strip40
    assert verify_large_n(S, r) == r.upper_sq_exact
    c = r.certificate
    smaller = dataclasses.replace(c, d=tuple(x / 2 for x in c.d))
    with pytest.raises(NotCertified):
        verify_large_n(S, dataclasses.replace(r, certificate=smaller))
    lower_tau = dataclasses.replace(c, tau=c.tau / 2)
    with pytest.raises(NotCertified):
        verify_large_n(S, dataclasses.replace(r, certificate=lower_tau))
    x = [list(row) for row in r.witness_exact]
    x[0][0] += 1
    with pytest.raises(NotCertified):
        verify_large_n(S, dataclasses.replace(r, witness_exact=tuple(tuple(row) for row in x)))
    with pytest.raises(NotCertified):
        verify_large_n(S, dataclasses.replace(r, upper_sq_exact=r.upper_sq_exact / 2))


def test_more_modes_tighten(strip40):
    S, r1 = strip40
    r2 = large_n_worst_case(S, modes=2)
    assert r2.upper_sq_exact < r1.upper_sq_exact * flint.fmpq(1001, 1000)
    assert large_n_worst_case(S, modes=0).upper_sq_exact == r1.corrected_sq_exact


def test_deterministic():
    S = strip(25)
    a, b = large_n_worst_case(S), large_n_worst_case(S)
    assert a.upper_sq_exact == b.upper_sq_exact and a.lower_sq_exact == b.lower_sq_exact and a.nodes == b.nodes


@pytest.mark.parametrize("kw", [{"modes": -1}, {"modes": 1.5}, {"modes": True}, {"max_nodes": 2}, {"max_nodes": "9"}])
def test_bad_arguments(kw):
    with pytest.raises(InvalidInput):
        large_n_worst_case(strip(10), **kw)


def test_not_a_system():
    with pytest.raises(InvalidInput):
        large_n_worst_case("strip")


def test_consensus_bounds_uses_large_n_above_threshold():
    S = strip(80)
    assert large_n_applies(S) and not large_n_applies(strip(20))
    rep = consensus_bounds(S)
    j = rep.as_json()
    assert j["worst_case_method"] == "modal (K = 1)"
    assert j["worst_case"]["lower"] <= j["worst_case"]["upper"] < j["corrected_bound"]
    assert j["worst_case_gap"] < 1.2
    paper = j["paper_bound"]
    expect = False if j["worst_case"]["lower"] > paper * (1 + 1e-9) else (
        True if j["worst_case"]["upper"] < paper * (1 - 1e-9) else j["paper_bound_holds"])
    assert j["paper_bound_holds"] is expect
    assert in_psi(S, np.array(j["witness"]), closed=True, exact=False)


@pytest.mark.slow
def test_strip_1000_gap():
    r = large_n_worst_case(strip(1000))
    assert r.gap <= 1.2
    assert r.upper < 0.8 * float(r.corrected_sq_exact) ** 0.5


def test_witness_hint(strip40):
    S, r = strip40
    again = large_n_worst_case(S, witness_hint=r.witness)
    assert again.lower_sq_exact >= r.lower_sq_exact * flint.fmpq(999_999, 1_000_000)
    with pytest.raises(InvalidInput):
        large_n_worst_case(S, witness_hint=[[0.0, 0.0]])
    with pytest.raises(InvalidInput):
        large_n_worst_case(S, witness_hint=np.full((40, 2), np.nan))
