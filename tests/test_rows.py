"""Integer-backed rational rows of certificates (nnverify.certify._rows): the fmpq view, and the
checker reading the stored integers (it re-checks their shape and signs itself)."""

from __future__ import annotations

import dataclasses
import pickle

import flint
import numpy as np
import pytest

from nnverify.certify._rows import FacetList, RationalRows
from nnverify.errors import NotCertified
from nnverify.geometry.actionset import action_set
from nnverify.geometry.voronoi import delta, verify_delta_certificate


def test_rows_are_fmpq_tuples():
    R = RationalRows(np.array([[1, -2], [3, 4]], dtype=np.int64), np.array([2, 1], dtype=np.int64), 2)
    L = RationalRows([[1, -2], [3, 4]], [2, 1], 2)
    want = ((flint.fmpq(1, 2), flint.fmpq(-1)), (flint.fmpq(3), flint.fmpq(4)))
    assert tuple(R) == want and tuple(L) == want and R == want and R == L and R[-1] == want[1]
    assert R[0:1] == want[:1] and R + () == want and len(R) == 2
    assert pickle.loads(pickle.dumps(R)) == want and hash(R) == hash(want)
    F = FacetList(R, [(1, 2), (2, 3)])
    assert F[1] == (want[1], (2, 3)) and F == tuple(zip(want, [(1, 2), (2, 3)])) and F[:1] + F[1:] == tuple(F)
    assert pickle.loads(pickle.dumps(F)) == F
    with pytest.raises(IndexError):
        R[2]


def _cube_cert(m=4):
    pts = [[0] * m] + [[s * 2 if k == i else 0 for k in range(m)] for i in range(m) for s in (1, -1)]
    U = action_set(pts)
    d = delta(U, exact=True)
    return U, d


def test_ppl_results_keep_integers_and_verify():
    U, d = _cube_cert()
    cert = d.certificate
    assert isinstance(cert.facets, FacetList) and isinstance(d.vertices_exact, RationalRows)
    assert verify_delta_certificate(U, cert) == d.value_sq_exact
    # the same certificate with plain tuples (the generic conversion) verifies to the same value
    plain = dataclasses.replace(cert, facets=tuple((tuple(a), T) for a, T in cert.facets))
    assert verify_delta_certificate(U, plain) == d.value_sq_exact


def test_tampered_stored_normals_rejected():
    U, d = _cube_cert()
    cert = d.certificate
    E, dv = cert.facets.normals.int64()
    bad = [(E.copy(), -dv), (E.copy()[:, :-1], dv), (E.copy(), dv.copy())]
    bad[2][0][0, 0] += 1  # one numerator moved: a support or tight-set claim breaks
    for En, dn in bad:
        rows = RationalRows(En, dn, E.shape[1])
        with pytest.raises(NotCertified):
            verify_delta_certificate(U, dataclasses.replace(cert, facets=FacetList(rows, cert.facets.tights)))
    lists = RationalRows([list(r) for r in E.tolist()], [0] + dv.tolist()[1:], E.shape[1])  # Python-int storage
    with pytest.raises(NotCertified, match="divisor"):
        verify_delta_certificate(U, dataclasses.replace(cert, facets=FacetList(lists, cert.facets.tights)))


def test_stored_normals_that_are_not_integers_take_the_generic_path():
    # float numerators: the checker does not read them as integers; it verifies the fmpq view
    U, d = _cube_cert()
    cert = d.certificate
    E, dv = cert.facets.normals.int64()
    rows = RationalRows(E.astype(float).tolist(), dv.tolist(), E.shape[1])
    assert verify_delta_certificate(U, dataclasses.replace(cert, facets=FacetList(rows, cert.facets.tights))) == d.value_sq_exact
