"""Tests of the consensus proof obligations and their search machinery (proofs/)."""

from __future__ import annotations

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from proofs import _search, lemma3, prop1, prop1_steps
from proofs._framework import Context


@pytest.mark.parametrize("family", _search.FAMILIES)
@pytest.mark.parametrize("n", [2, 3, 7])
def test_graph_families_are_connected(family, n):
    G = _search.graph_family(family, n, seed=1)
    assert G.is_connected and G.n_agents >= n


@settings(max_examples=30)
@given(st.integers(1, 5), st.integers(0, 10**6))
def test_is_psd_rational_agrees_with_eigenvalues(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.integers(-3, 4, (n, n))
    M = A @ A.T if seed % 2 else A + A.T
    ev = np.linalg.eigvalsh(M.astype(float))
    got = _search.is_psd_rational([[flint.fmpq(int(v)) for v in row] for row in M])
    if ev.min() > 1e-9:
        assert got
    if ev.min() < -1e-9:
        assert not got


def test_poly_nonneg_by_coefficients():
    a, b = sp.symbols("a b", nonnegative=True)
    assert _search.poly_nonneg_by_coefficients((a + b) ** 2 - a ** 2 - b ** 2, [a, b])
    assert not _search.poly_nonneg_by_coefficients(a - b, [a, b])


def test_hypothesis_find_shrinks_and_returns_none():
    got = _search.hypothesis_find(st.integers(0, 1000), lambda k: k >= 17, seed=0, max_examples=200)
    assert got == 17
    assert _search.hypothesis_find(st.integers(0, 10), lambda k: k > 10, seed=0, max_examples=20) is None


def test_lemma3_counterexample_rechecks_independently():
    v = lemma3.decide_lemma3(Context(seed=0, quick=True))
    assert v.verdict == "fails"
    cx = v.counterexample
    edges = cx["edges"]
    x = [sp.Rational(s[0]) for s in cx["state"]]
    z = [x[i] - x[j] for i, j in edges]
    N = cx["agents"]
    Bz = [sum(z[k] * (1 if i == e[0] else -1) for k, e in enumerate(edges) if i in e) for i in range(N)]
    assert sum(c ** 2 for c in Bz) == sp.Rational(cx["delta_sq"])
    assert sum(c ** 2 for c in z) > sp.Rational(cx["delta_sq"])


def test_lemma3_holds_when_lambda2_at_least_one():
    v = lemma3.decide_corrected(Context(seed=0, quick=True))
    assert v.verdict == "holds-under" and "lambda_2" in v.condition


@pytest.mark.slow
def test_prop1_counterexample_rechecks_independently():
    from nnverify.loop.graphs import Graph
    from nnverify.loop.system import make_system
    from nnverify.loop.system import in_psi

    v = prop1.decide_prop1(Context(seed=0, quick=True))
    assert v.verdict == "fails"
    cx = v.counterexample
    G = Graph(cx["graph"]["agents"], cx["graph"]["edges"])
    sets = [[[flint.fmpq(sp.Rational(c).p, sp.Rational(c).q) for c in row] for row in U] for U in cx["action_sets"]]
    S = make_system(G, agent_actions=sets)
    x = [[sp.Rational(c) for c in row] for row in cx["state"]]
    assert in_psi(S, [[flint.fmpq(c.p, c.q) for c in row] for row in x], closed=True, exact=True)
    z_sq = sum(sum((x[i][k] - x[j][k]) ** 2 for k in range(2)) for i, j in G.edges)
    deltas = [sp.sqrt(sp.Rational(d)) for d in cx["delta_sq"]]
    assert sp.sqrt(z_sq) - sum(deltas) > 0


def test_vdot_and_psi_counterexample_is_a_tie_with_zero():
    v = prop1_steps.decide_vdot(Context(seed=0, quick=True))
    assert v.verdict == "fails"
    cx = v.counterexample
    assert ["0", "0"] in cx["W_i"] and len(cx["W_i"]) >= 2
    w = prop1_steps.decide_psi(Context(seed=0, quick=True))
    assert w.verdict == "fails"


def test_psi_closed_and_triangle_hold():
    assert prop1_steps.decide_psi_closed(Context(seed=1, quick=True)).verdict == "holds"
    assert prop1_steps.decide_triangle(Context(seed=1, quick=True)).verdict == "holds"
