"""Tests of nnverify.bounds.large_n_cert: the exact checks of the large-N modal certificate."""

from __future__ import annotations

import dataclasses

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.bounds.large_n_cert import (
    ModalCertificate,
    arrow_pd,
    bareiss_negatives,
    modal_matrix_pd,
    verify_modal,
)
from nnverify.errors import NotCertified
from nnverify.loop.graphs import cycle_graph, path_graph, triangle_strip_graph


def _arrow(draw_ints, n, bw, K):
    A = np.zeros((n, n), dtype=np.int64)
    it = iter(draw_ints)
    for i in range(n):
        for j in range(i, min(n, i + bw + 1)):
            A[i, j] = A[j, i] = next(it)
    P = np.array([[next(it) for _ in range(K)] for _ in range(n)], dtype=np.int64).reshape(n, K)
    C = np.array([[next(it) for _ in range(K)] for _ in range(K)], dtype=np.int64).reshape(K, K)
    return A, P, C + C.T


@settings(max_examples=150)
@given(n=st.integers(1, 9), bw=st.integers(0, 3), K=st.integers(0, 2),
       vals=st.lists(st.integers(-6, 6), min_size=200, max_size=200))
def test_bareiss_counts_negative_eigenvalues(n, bw, K, vals):
    """Jacobi's rule on the fraction-free banded elimination = the inertia (numpy eigenvalues)."""
    A, P, C = _arrow(vals, n, bw, K)
    full = np.block([[A, P], [P.T, C]]) if K else A
    band = [[int(A[i, j]) for j in range(i, min(n, i + bw + 1))] for i in range(n)]
    got = bareiss_negatives(band, P.tolist(), C.tolist())
    if got is None:  # a vanishing leading minor: the exact determinant sequence has a zero
        minors = [round(np.linalg.det(full[:k, :k].astype(float))) for k in range(1, n + K + 1)]
        assert 0 in minors
        return
    ev = np.linalg.eigvalsh(full.astype(float))
    assert got == int((ev < 0).sum())


@settings(max_examples=80)
@given(n=st.integers(1, 8), bw=st.integers(1, 3), K=st.integers(0, 2),
       vals=st.lists(st.integers(-5, 5), min_size=200, max_size=200),
       dvals=st.lists(st.integers(1, 9), min_size=2, max_size=2))
def test_arrow_pd_matches_bareiss(n, bw, K, vals, dvals):
    """The rational LDL^T and the fraction-free elimination agree on B + Psi D Psi^T > 0."""
    A, P, _ = _arrow(vals, n, bw, K)
    d = [flint.fmpq(v, 3) for v in dvals[:K]]
    band_q = [[flint.fmpq(int(A[i, j])) for j in range(i, min(n, i + bw + 1))] for i in range(n)]
    arrow_q = [[flint.fmpq(int(v)) for v in row] for row in P]
    M = A.astype(float) + (P * np.array([float(x) for x in d])) @ P.T if K else A.astype(float)
    ev = np.linalg.eigvalsh(M)
    ok = arrow_pd([list(r) for r in band_q], [list(r) for r in arrow_q], d)
    full = flint.fmpq_mat(n + K, n + K)
    for i in range(n):
        for j in range(n):
            full[i, j] = int(A[i, j])
        for q in range(K):
            full[i, n + q] = full[n + q, i] = int(P[i, q])
    for q in range(K):
        full[n + q, n + q] = -1 / d[q]
    minors_nonzero = all(flint.fmpq_mat([[full[i, j] for j in range(k)] for i in range(k)]).det() != 0
                         for k in range(1, n + K + 1))
    if ok:
        assert ev.min() > 0
    if minors_nonzero and ev.min() > 1e-9:
        assert ok


def _laplacian(G):
    L = np.zeros((G.n_agents, G.n_agents))
    for i, j in G.edges:
        L[i, i] += 1
        L[j, j] += 1
        L[i, j] -= 1
        L[j, i] -= 1
    return L


@pytest.mark.parametrize("G", [path_graph(9), cycle_graph(8), triangle_strip_graph(12)])
def test_tau_zero_threshold_is_one_over_lambda2(G):
    """K = 0: tau L^2 - L >= 0 holds exactly iff tau >= 1/lambda_2 (just above passes, below fails)."""
    lam2 = float(np.linalg.eigvalsh(_laplacian(G))[1])
    order = tuple(range(G.n_agents))

    def cert(t):
        return ModalCertificate(tau=flint.fmpq(int(t * 2 ** 30), 2 ** 30), d=(), phi=(), order=order, scale=(), tree=())

    assert modal_matrix_pd(G.n_agents, G.edges, cert(1.001 / lam2))
    assert not modal_matrix_pd(G.n_agents, G.edges, cert(0.999 / lam2))


def test_modal_matrix_needs_enough_weight():
    """With the slowest mode taken out, tau ~ 1/lambda_3 suffices only with d >= 1/lambda_2 - tau."""
    G = triangle_strip_graph(14)
    lam, vec = np.linalg.eigh(_laplacian(G))
    tau = flint.fmpq(int(1.001 / lam[2] * 2 ** 30), 2 ** 30)
    phi = (tuple(flint.fmpq(round(v * 2 ** 40), 2 ** 40) for v in vec[:, 1]),)
    order = tuple(range(G.n_agents))

    def cert(dv):
        return ModalCertificate(tau=tau, d=(flint.fmpq(int(dv * 2 ** 30), 2 ** 30),), phi=phi, order=order, scale=(),
                                tree=())

    need = 1 / lam[1] - float(tau)
    assert modal_matrix_pd(G.n_agents, G.edges, cert(need * 1.001))
    assert not modal_matrix_pd(G.n_agents, G.edges, cert(need * 0.99))
    # the order is a permutation: any other one proves the same matrix inequality
    rev = dataclasses.replace(cert(need * 1.001), order=tuple(reversed(order)))
    assert modal_matrix_pd(G.n_agents, G.edges, rev)


def test_verify_modal_rejects_bad_trees():
    G = path_graph(4)
    one = flint.fmpq(1)
    verts = [[[one, one], [-one, one], [one, -one * 2]]]
    base = ModalCertificate(tau=flint.fmpq(100), d=(one,), phi=((one, -one, one, -one),), order=(0, 1, 2, 3),
                            scale=(one, one), tree=())
    with pytest.raises(NotCertified, match="face trees"):
        verify_modal(4, G.edges, base, verts, [0] * 4, [one] * 4, 2)
    leaf = ("leaf", (flint.fmpq(0), flint.fmpq(0)))
    bad = dataclasses.replace(base, tree=((("split", 1), leaf),) + ((leaf,),) * 3)
    with pytest.raises(NotCertified, match="uncovered"):
        verify_modal(4, G.edges, bad, verts, [0] * 4, [one] * 4, 2)
    wide = dataclasses.replace(base, tree=((("split", 0), leaf, leaf),) + ((leaf,),) * 3)
    with pytest.raises(NotCertified, match="fixed axis"):
        verify_modal(4, G.edges, wide, verts, [0] * 4, [one] * 4, 2)
