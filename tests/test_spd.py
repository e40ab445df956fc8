"""Tests of nnverify.certify.spd: the verified float Cholesky proof of A - c I > 0."""

from __future__ import annotations

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.bounds.large_n_cert import sparse_pd
from nnverify.certify.spd import verified_pd


def _rows(A: np.ndarray, den: int = 1) -> list[dict[int, flint.fmpq]]:
    n = A.shape[0]
    return [{j: flint.fmpq(int(A[i, j]), den) for j in range(n) if A[i, j] != 0} for i in range(n)]


def _shifted(rows, c):
    out = []
    for i, r in enumerate(rows):
        nr = dict(r)
        nr[i] = nr.get(i, flint.fmpq(0)) - c
        out.append(nr)
    return out


def _banded(seed: int, n: int, bw: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    A = np.zeros((n, n), dtype=np.int64)
    for i in range(n):
        for j in range(i, min(n, i + bw + 1)):
            A[i, j] = A[j, i] = int(rng.integers(-5, 6))
    return A + np.diag(rng.integers(0, 12, n))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 30), st.integers(0, 4), st.sampled_from([1, 3, 7]),
       st.sampled_from([-1e-3, -1e-7, 0.0, 1e-9, 1e-3]))
def test_sound_and_complete_with_margin(seed, n, bw, den, rel):
    """True => A - c I > 0 exactly (Bareiss); and a margin of 1e-6 (1 + ||A||) is always proven."""
    A = _banded(seed, n, bw)
    rows = _rows(A, den)  # entries k / den: not binary for den = 3, 7
    lam = float(np.linalg.eigvalsh(A / den)[0])
    c = flint.fmpq(*float(lam * (1 - rel) - abs(rel) * 1e-3).as_integer_ratio())
    got = verified_pd(rows, c)
    exact = sparse_pd(n, _shifted(rows, c))
    if got:
        assert exact
    if lam - float(c) > 1e-6 * (1 + np.abs(A / den).sum(axis=1).max()):
        assert got


def test_exactly_singular_and_indefinite_are_not_proven():
    n = 40
    L = np.zeros((n, n), dtype=np.int64)
    for i in range(n - 1):  # path Laplacian: lambda_min = 0 exactly
        L[i, i] += 1; L[i + 1, i + 1] += 1; L[i, i + 1] -= 1; L[i + 1, i] -= 1
    rows = _rows(L)
    assert not verified_pd(rows, 0)
    assert not verified_pd(rows, flint.fmpq(1, 10**9))
    assert verified_pd(rows, flint.fmpq(-1, 10**6))
    D = np.diag(np.arange(1, n + 1))  # lambda_min = 1 exactly: c = 1 fails, c just below holds
    assert not verified_pd(_rows(D), 1)
    assert verified_pd(_rows(D), 1 - flint.fmpq(1, 2**30))


def test_rejects_asymmetric_and_bad_indices():
    assert not verified_pd([{0: flint.fmpq(2), 1: flint.fmpq(1)}, {1: flint.fmpq(2)}], 0)
    assert not verified_pd([{0: flint.fmpq(2), -1: flint.fmpq(1)}, {1: flint.fmpq(2), 0: flint.fmpq(1)}], 0)
    assert not verified_pd([{0: flint.fmpq(2), 5: flint.fmpq(1)}, {1: flint.fmpq(2)}], 0)
    assert verified_pd([], 0)


@pytest.mark.parametrize("n", [200, 1500])
def test_large_band_against_eigenvalues(n):
    A = _banded(n, n, 6)
    A = A + np.diag(np.abs(A).sum(axis=1) + 2)  # Gershgorin: lambda_min >= 2
    lam = float(np.linalg.eigvalsh(A.astype(float))[0]) if n <= 200 else 2.0
    rows = _rows(A)
    assert verified_pd(rows, flint.fmpq(*float(lam * (1 - 1e-6)).as_integer_ratio()))
    if n <= 200:
        assert not verified_pd(rows, flint.fmpq(*float(lam * (1 + 1e-6)).as_integer_ratio()))
