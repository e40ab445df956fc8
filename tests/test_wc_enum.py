"""Tests of nnverify.bounds.wc_enum: the consensus worst case by PPL's vertex enumeration.

The oracle is a separately written brute force over every n-subset of the reduced constraint
rows (exact fmpq solves, exact feasibility), giving the vertex SET of P and max f; the PPL
enumeration must agree field by field (value, number of distinct vertices, a feasible maximiser
with f equal to the value).
"""

from __future__ import annotations

import itertools

import flint
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.bounds.wc_enum import count_bases, enumerate_max
from nnverify.bounds.worst_case import psi_problem
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import complete_graph, path_graph, star_graph
from nnverify.loop.system import make_system

SHAPES = {
    "cross": [(1, 0), (-1, 0), (0, 1), (0, -1)],
    "triangle": [(0, 1), (flint.fmpq(7, 8), flint.fmpq(-1, 2)), (flint.fmpq(-7, 8), flint.fmpq(-1, 2))],
    "skew": [(2, 1), (-1, 3), (-2, -1), (flint.fmpq(1, 3), -2)],
}
GRAPHS = {"path": path_graph, "star": star_graph, "complete": complete_graph}


def _system(graph, shapes, exps):
    G = GRAPHS[graph](len(shapes))
    sets = []
    for sh, k in zip(shapes, exps):
        s = flint.fmpq(2) ** k if k >= 0 else flint.fmpq(1, 2 ** (-k))
        sets.append([[flint.fmpq(0), flint.fmpq(0)]] + [[flint.fmpq(a) * s, flint.fmpq(b) * s] for a, b in SHAPES[sh]])
    return make_system(G, agent_actions=sets)


def _rows(P):
    """Reduced rows r with r[0] + r[1:] . v >= 0 (w_i = v_i for i < N, w_N = -sum v_i)."""
    N, m, n = P.n_agents, P.dimension, P.n
    out = []
    for i, c in enumerate(P.cells):
        for a, b in zip(c.A_exact, c.b_exact):
            r = [flint.fmpq(b)] + [flint.fmpq(0)] * n
            for k in range(N - 1):
                if i == N - 1 or k == i:
                    for d in range(m):
                        r[1 + k * m + d] = flint.fmpq(a[d]) if i == N - 1 else -flint.fmpq(a[d])
            out.append(r)
    return out


def _f(P, v):
    N, m = P.n_agents, P.dimension
    L = P.Lhat_inv_exact
    return sum((L[a, b] * v[a * m + d] * v[b * m + d] for a in range(N - 1) for b in range(N - 1) for d in range(m)),
               flint.fmpq(0))


def brute_vertices(P):
    """Every vertex of P: solutions of n independent rows that satisfy all rows (exact)."""
    rows, n = _rows(P), P.n
    out = set()
    for sub in itertools.combinations(range(len(rows)), n):
        M = flint.fmpq_mat([rows[r][1:] for r in sub])
        if M.rank() < n:
            continue
        x = M.solve(flint.fmpq_mat([[-rows[r][0]] for r in sub]))
        v = tuple(x[k, 0] for k in range(n))
        if all(r[0] + sum((r[k + 1] * v[k] for k in range(n)), flint.fmpq(0)) >= 0 for r in rows):
            out.add(v)
    return out


def _check(S):
    P = psi_problem(S)
    want = brute_vertices(P)
    res = enumerate_max(P, max_bases=10**6)
    assert res.vertices == len(want)
    assert res.value_sq == max(_f(P, v) for v in want)
    assert tuple(res.v) in want
    assert _f(P, res.v) == res.value_sq
    assert res.bases == count_bases(P)
    assert [float(x) for x in res.v] == list(res.v_float)
    return res


@pytest.mark.parametrize("case", [
    ("path", ["cross", "cross"], [0, 0]),
    ("path", ["cross", "triangle", "skew"], [1, -1, 0]),
    ("star", ["skew", "cross", "cross"], [0, 1, -2]),
    ("complete", ["triangle", "triangle", "skew"], [0, 1, 2]),
])
def test_fixed_systems_against_brute_force(case):
    _check(_system(*case))


def test_two_agents_cross_closed_form():
    # N = 2, L = [[1,-1],[-1,1]], Lhat = [1]: f(v) = ||v||^2 over v in V_1, -v in V_2 (both the
    # square [-1/2, 1/2]^2 for the unit cross), so max f = 1/2 at a corner
    res = _check(_system("path", ["cross", "cross"], [0, 0]))
    assert res.value_sq == flint.fmpq(1, 2)
    assert res.vertices == 4


@settings(max_examples=15, deadline=None)
@given(st.sampled_from(sorted(GRAPHS)), st.lists(st.sampled_from(sorted(SHAPES)), min_size=2, max_size=3),
       st.lists(st.integers(-2, 2), min_size=3, max_size=3))
def test_random_small_systems_against_brute_force(graph, shapes, exps):
    _check(_system(graph, shapes, exps[: len(shapes)]))


def test_budget_is_checked_before_ppl_is_called(monkeypatch):
    import nnverify.bounds.wc_enum as wc

    P = psi_problem(_system("path", ["cross", "cross", "cross"], [0, 0, 0]))
    called = []
    monkeypatch.setattr(wc, "bounded_vertices", lambda *a: called.append(a))
    with pytest.raises(InvalidInput, match="max_bases"):
        enumerate_max(P, max_bases=count_bases(P) - 1)
    assert not called
