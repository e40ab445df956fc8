"""Tests of nnverify.bounds.formation_large_n: the sparse minimally rigid formation bound."""

from __future__ import annotations

import dataclasses

import flint
import numpy as np
import pytest

import nnverify.bounds.formation_exact as X
from nnverify.bounds import formation_cert as fc
from nnverify.bounds.formation_geom import FormationData
from nnverify.bounds.formation_large_n import (
    rigid_certificate_sparse,
    verify_rigid_sparse,
)
from nnverify.bounds.large_n_cert import sparse_pd
from nnverify.bounds.wc_cells import cell_data
from nnverify.errors import NotCertified
from nnverify.loop.graphs import path_graph, triangle_strip_graph
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions


def _setup(N, graph=None, noise=1e-13):
    G = graph or triangle_strip_graph(N)
    P = np.array([[i / 2, (i % 2) * np.sqrt(3) / 2] for i in range(N)])
    x0 = P + noise * np.cos(np.arange(2 * N)).reshape(N, 2)
    d = [float(np.linalg.norm(P[i] - P[j])) for i, j in G.edges]
    S = make_system(G, triangle_actions(1.0 / N, 0.0), distances=d, x0=x0)
    F = FormationData(n=N, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                      B=np.asarray(S.incidence, dtype=float), d2=np.asarray(S.distances, dtype=float) ** 2)
    d2 = [X.exact_num(v) for v in S.distances_squared_exact]
    x0e = X.q_vec(np.asarray(S.x0, dtype=float))
    e, _, _ = X.error_and_force(N, 2, list(zip(F.tails.tolist(), F.heads.tolist())), d2, x0e)
    dsum = cell_data(S.action_sets[0], where="test").delta_sq_upper * N
    return S, F, d2, x0e, X.sq_norm(e), dsum


def test_sparse_matches_dense_rigid_certificate():
    S, F, d2, x0e, r_sq, dsum = _setup(24)
    sp, why = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    de, why_d = fc.rigid_certificate(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    assert why is None and why_d is None
    assert abs(sp.bound - de.bound) <= 1e-6 * de.bound
    # each certificate passes the other's checker
    assert fc.verify_rigid(F, sp, d2_exact=d2, x0_exact=x0e) == sp.bound
    assert verify_rigid_sparse(F, de, d2_exact=d2, x0_exact=x0e) == de.bound


def test_sparse_rejects_tampering():
    S, F, d2, x0e, r_sq, dsum = _setup(16)
    c, _ = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    with pytest.raises(NotCertified):
        verify_rigid_sparse(F, dataclasses.replace(c, s_sq=c.s_sq * 2), d2_exact=d2, x0_exact=x0e)
    with pytest.raises(NotCertified):
        verify_rigid_sparse(F, dataclasses.replace(c, lam=flint.fmpq(1)), d2_exact=d2, x0_exact=x0e)
    with pytest.raises(NotCertified):
        verify_rigid_sparse(F, dataclasses.replace(c, bound=c.bound / 2), d2_exact=d2, x0_exact=x0e)


def test_reasons():
    S, F, d2, x0e, r_sq, dsum = _setup(10, noise=1e-2)
    c, why = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    assert c is None and "too large" in why
    S, F, d2, x0e, r_sq, dsum = _setup(10, graph=path_graph(10))
    c, why = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    assert c is None and "minimally rigid" in why


@pytest.mark.parametrize("n", [1, 5, 12])
def test_sparse_pd_matches_eigenvalues(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        A = np.zeros((n, n))
        for i in range(n):
            for j in range(i, min(n, i + 3)):
                A[i, j] = A[j, i] = int(rng.integers(-3, 4))
        A += np.eye(n) * int(rng.integers(0, 8))
        rows = [{j: flint.fmpq(int(A[i, j])) for j in range(n) if A[i, j] != 0} for i in range(n)]
        ev = np.linalg.eigvalsh(A)
        got = sparse_pd(n, rows)
        if abs(ev.min()) > 1e-9:  # PD => every leading minor in any order is > 0, so always proven
            assert got == bool(ev.min() > 0)
        elif got:
            assert ev.min() > 0
