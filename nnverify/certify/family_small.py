"""The rational facet-family check for SMALL families, in Python integers (for :mod:`nnverify.certify.delta_int`).

The same claims as :func:`nnverify.certify.family_int.check_int_family` (rows a_j . x <= b_j,
b_j > 0; normals e_k / d_k, d_k > 0; claimed tight sets by label), decided without numpy: on a
face of a few points in dimension 3 to 6 the array set-up of the batched check costs far more
than the arithmetic.  Every facet is checked on its own (no adjacency shortcut):

(i) support and tight sets: a_j . e_k - b_j d_k <= 0 for every (j, k), zero exactly on the claimed
    tight set (Python integers, exact);
(ii) rank: every tight set has rank m (flint's exact integer rank), and the tight sets are pairwise
    distinct (so are the normals: a tight set of rank m determines the normal);
(iii) closure: every ridge of every facet lies in another listed facet; the ridges of a facet with
    m tight points are its m sub-simplices, those of a larger facet come from ``ridges_of(k, T)``
    (the caller's verified face recursion).

Shares no code with the construction (python-flint only).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import flint

from nnverify.errors import CertificateRejected

__all__ = ["SMALL_FAMILY_ENTRIES", "check_small_family", "small_rows"]

# families with at most this many (facet, point, coordinate) products take this path
SMALL_FAMILY_ENTRIES = 3_000


def small_rows(vecs: Sequence[Sequence[flint.fmpq]]) -> tuple[list[list[int]], list[int]]:
    """Rows c_j and denominators d_j > 0 with vecs[j] = c_j / d_j (per row, least common
    denominator).  TypeError for a number that is not an fmpq or int."""
    rows, dens = [], []
    for v in vecs:
        den = 1
        for c in v:
            if not isinstance(c, (flint.fmpq, int, flint.fmpz)) or isinstance(c, bool):
                raise TypeError(f"not an exact rational: {type(c).__name__}")
            q = int(c.q) if isinstance(c, flint.fmpq) else 1
            if q != 1 and den % q:
                den = den * q // _gcd(den, q)
        rows.append([int(c.p) * (den // int(c.q)) if isinstance(c, flint.fmpq) else int(c) * den for c in v])
        dens.append(den)
    return rows, dens


def _gcd(a: int, b: int) -> int:
    while b:
        a, b = b, a % b
    return a


def check_small_family(A: list[list[int]], b: list[int], keys: Sequence[int], E: list[list[int]], d: list[int],
                       claims: Sequence[Sequence[int]], m: int, where: str,
                       ridges_of: Callable[[int, tuple], Sequence[tuple]], *, closure: bool = True) -> None:
    """Exact check that the normals E[k] / d[k] with tight sets ``claims`` (labels ``keys`` of
    the rows of A, increasing) are the complete facet list of conv{A[j] / b[j]} (m >= 2).

    Raises
    ------
    CertificateRejected
        If a normal leaves a point outside, a tight set differs from the claim or has rank
        < m, two facets coincide, or a ridge lies in no other listed facet.
    """
    F = len(E)
    if not F:
        raise CertificateRejected(f"{where}: the certificate lists no facet")
    if any(x <= 0 for x in b) or any(x <= 0 for x in d):
        raise CertificateRejected(f"{where}: a right-hand side or a denominator is not positive")
    for k, e in enumerate(E):
        if len(e) != m:
            raise CertificateRejected(f"{where}: facet {k} has a normal of length {len(e)}, expected {m}")
    n = len(A)
    if any(len(a) != m for a in A) or len(b) != n or len(keys) != n or len(d) != F:
        raise CertificateRejected(f"{where}: the data or the normals have inconsistent sizes")
    # Z[k, j] = e_k . a_j - d_k b_j (flint's exact integer matrices, row-major in k then j)
    Em, Am = flint.fmpz_mat(F, m, [x for e in E for x in e]), flint.fmpz_mat(n, m, [x for a in A for x in a])
    Z = list(map(int, (Em * Am.transpose() - flint.fmpz_mat(F, 1, d) * flint.fmpz_mat(1, n, b)).entries()))
    tights: list[tuple] = []
    for k in range(F):
        z = Z[k * n:(k + 1) * n]
        if max(z) > 0:
            j = next(j for j, v in enumerate(z) if v > 0)
            raise CertificateRejected(f"{where}: facet {k}: point {keys[j]} lies strictly outside the claimed facet")
        T = tuple(keys[j] for j, v in enumerate(z) if v == 0)
        if T != tuple(sorted(claims[k])):
            raise CertificateRejected(f"{where}: facet {k}: claimed tight set {tuple(claims[k])} but the exact tight set is {T}")
        tights.append(T)
    if len(set(tights)) != F:
        raise CertificateRejected(f"{where}: a facet repeats the normal of an earlier facet")
    row = dict(zip(keys, A))
    for k, T in enumerate(tights):
        if len(T) < m or flint.fmpz_mat(len(T), m, [x for t in T for x in row[t]]).rank() != m:
            raise CertificateRejected(f"{where}: facet {k}: its tight points do not span a hyperplane (rank < {m})")
    if closure:
        _closure(tights, m, where, ridges_of)


def _closure(tights: list[tuple], m: int, where: str, ridges_of) -> None:
    """Every ridge of every facet lies in another listed facet."""
    sets = [frozenset(T) for T in tights]
    owner: dict[int, list[int]] = {}
    for k, T in enumerate(tights):
        for t in T:
            owner.setdefault(t, []).append(k)
    for k, T in enumerate(tights):
        ridges = [T[:i] + T[i + 1:] for i in range(m)] if len(T) == m else ridges_of(k, T)
        for R in ridges:
            if not R:
                raise CertificateRejected(f"{where}: facet {k}: an empty ridge")
            Rs = frozenset(R)
            cand = min((owner.get(t, ()) for t in R), key=len)
            if not any(k2 != k and Rs <= sets[k2] for k2 in cand):
                raise CertificateRejected(f"{where}: facet {k}: the ridge on points {tuple(R)} lies in no other listed facet")
