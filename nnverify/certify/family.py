"""Batched exact checks of a claimed facet family on RATIONAL data (for :mod:`nnverify.certify.delta`).

The same three checks as the per-facet loop of :func:`nnverify.certify.delta._check_family`, done
on whole integer matrices instead of one facet at a time; nothing is decided in floating point:

(i) support and tight sets: with the rows scaled to integers (a_j . x <= b_j, b_j > 0) and each
    normal to e_k / d_k, the integer matrix a_j . e_k - b_j d_k must be <= 0 everywhere, and its
    zero pattern in column k must be the claimed tight set T_k (exact int64 products when every
    magnitude is provably below 2^62, flint's exact fmpz_mat products otherwise);
(ii) rank: a tight set with exactly m points has rank m iff its m x m integer determinant is
    non-zero; it is non-zero when it is non-zero modulo the prime 2^26 - 5 (batched Gaussian
    elimination mod p, products < 2^52, exact in float64), and the exact flint rank decides every matrix
    that is singular mod p (and every tight set with more than m points);
(iii) distinct normals: a tight set of rank m determines its normal, so the normals are
    pairwise distinct iff the tight sets are;
(iv) ridge closure: a ridge T minus {t} of a simplicial facet lies in another listed facet iff it
    is also a ridge of another simplicial facet (found by sorting all ridges) or a subset of a
    listed non-simplicial facet (checked as sets).

Shares no code with the construction (numpy and python-flint only).
"""

from __future__ import annotations

import math

import flint
import numpy as np

from nnverify.errors import CertificateRejected
from nnverify.tolerances import UNDERFLOW_GUARD

__all__ = ["check_rational_family", "max_norm_sq"]

_P = 67108859.0  # not a tolerance: the prime 2^26 - 5; products of two residues are exact in float64
_I62 = 1 << 62


def _scaled(vec) -> tuple[list[int], int]:
    """Integers e and d > 0 with vec = e / d (fmpq entries)."""
    d = 1
    for c in vec:
        q = int(c.q)
        if q != 1:
            d = d * q // math.gcd(d, q)
    return [int(c.p) * (d // int(c.q)) for c in vec], d


def _scaled_rows(vecs, m: int) -> tuple[list[list[int]], list[int]]:
    """Integer rows e_k and d_k > 0 with vecs[k] = e_k / d_k: one common denominator (flint's
    matrix conversion) when it is small, else per row."""
    sample = [c for v in vecs[:: max(1, len(vecs) // 8)] for c in v]
    if _scaled(sample)[1].bit_length() > 40:  # a large common denominator: per row
        E, d = [], []
        for v in vecs:
            e, dk = _scaled(v)
            E.append(e)
            d.append(dk)
        return E, d
    N, D = flint.fmpq_mat(len(vecs), m, [c for v in vecs for c in v]).numer_denom()
    D = int(D)
    if D.bit_length() <= 62:
        flat = [int(x) for x in N.entries()]
        return [flat[i:i + m] for i in range(0, len(flat), m)], [D] * len(vecs)
    E, d = [], []
    for v in vecs:
        e, dk = _scaled(v)
        E.append(e)
        d.append(dk)
    return E, d


def _products(A: list[list[int]], b: list[int], E: list[list[int]], d: list[int], where: str) -> list[list[int]]:
    """Tight sets (sorted row positions) of every normal e_k / d_k; NotCertified if a row is violated."""
    n, F, m = len(A), len(E), len(A[0])
    amax = max(abs(x) for r in A for x in r)
    emax = max(abs(x) for r in E for x in r)
    bmax, dmax = max(b), max(d)
    out: list[list[int]] = [[] for _ in range(F)]
    if amax * emax * m < _I62 and bmax * dmax < _I62:
        An = np.array(A, dtype=np.int64)
        En = np.array(E, dtype=np.int64).reshape(F, m)
        bn = np.array(b, dtype=np.int64)
        dn = np.array(d, dtype=np.int64)
        step = max(1, 4_000_000 // n)
        for s in range(0, F, step):
            D = En[s:s + step] @ An.T - np.outer(dn[s:s + step], bn)  # (facets, rows)
            bad = np.argwhere(D > 0)
            if bad.size:
                raise CertificateRejected(f"{where}: facet {s + int(bad[0, 0])}: point position {int(bad[0, 1])} "
                                   "lies strictly outside the claimed facet")
            ks, js = np.nonzero(D == 0)
            for k, j in zip(ks.tolist(), js.tolist()):
                out[s + k].append(j)
        return out
    if amax.bit_length() + emax.bit_length() + m.bit_length() < 1000 and bmax.bit_length() + dmax.bit_length() < 1000:
        return _products_filtered(A, b, E, d, where)
    Am = flint.fmpz_mat(n, m, [x for r in A for x in r])
    bm = flint.fmpz_mat(n, 1, b)
    step = max(1, 200_000 // n)
    for s in range(0, F, step):
        Ec, dc = E[s:s + step], d[s:s + step]
        c = len(Ec)
        D = Am * flint.fmpz_mat(m, c, [Ec[k][i] for i in range(m) for k in range(c)]) - bm * flint.fmpz_mat(1, c, dc)
        for t, x in enumerate(D.entries()):
            if x > 0:
                raise CertificateRejected(f"{where}: facet {s + t % c}: point position {t // c} lies strictly outside "
                                   "the claimed facet")
            if x == 0:
                out[s + t % c].append(t // c)
    return out


def _products_filtered(A, b, E, d, where: str) -> list[list[int]]:
    """As :func:`_products` for big integers: floats with a rigorous error bound decide every
    entry whose sign they fix; the others (the tight ones among them) in exact integers."""
    n, F, m = len(A), len(E), len(A[0])
    Af = np.array([[float(x) for x in r] for r in A])
    bf = np.array([float(x) for x in b])
    out: list[list[int]] = [[] for _ in range(F)]
    step = max(1, 4_000_000 // n)
    u = (2 * m + 10) * 2.0 ** -53
    for s in range(0, F, step):
        Ef = np.array([[float(x) for x in r] for r in E[s:s + step]])
        df = np.array([float(x) for x in d[s:s + step]])
        val = Ef @ Af.T - np.outer(df, bf)
        bound = u * (np.abs(Ef) @ np.abs(Af).T + np.outer(df, np.abs(bf))) + UNDERFLOW_GUARD
        if np.any(val > bound):
            k, j = (int(x) for x in np.argwhere(val > bound)[0])
            raise CertificateRejected(f"{where}: facet {s + k}: point position {j} lies strictly outside the claimed facet")
        for k, j in np.argwhere(val >= -bound).tolist():
            e = E[s + k]
            x = sum(p * q for p, q in zip(A[j], e)) - b[j] * d[s + k]
            if x > 0:
                raise CertificateRejected(f"{where}: facet {s + k}: point position {j} lies strictly outside the claimed facet")
            if x == 0:
                out[s + k].append(j)
    return out


def _mod(x: np.ndarray) -> np.ndarray:
    """x mod p for float64 integers |x| < 2^53 (exact: q p < 2^52 and the corrections)."""
    r = x - np.floor(x / _P) * _P
    r[r < 0] += _P
    r[r >= _P] -= _P
    return r


def _nonsingular_mod_p(M: np.ndarray) -> np.ndarray:
    """Boolean per matrix of the stack M (F, m, m) of float64 integers in [0, p): True when
    det != 0 mod p (fraction-free elimination: rows are only scaled by non-zero pivots, which
    keeps det != 0; every product is < 2^52, so float64 is exact)."""
    M = M.copy()
    F, m, _ = M.shape
    ok = np.ones(F, dtype=bool)
    for c in range(m):
        sub = M[:, c:, c] != 0
        ok &= sub.any(axis=1)
        piv = c + np.argmax(sub, axis=1)
        sw = np.flatnonzero(piv != c)
        if sw.size:
            rows_c = M[sw, c, :].copy()
            M[sw, c, :] = M[sw, piv[sw], :]
            M[sw, piv[sw], :] = rows_c
        if c + 1 < m:
            pv = M[:, c, c][:, None, None]
            f = M[:, c + 1:, c][:, :, None]
            M[:, c + 1:, c + 1:] = _mod(pv * M[:, c + 1:, c + 1:] - f * M[:, c, None, c + 1:])
            M[:, c + 1:, c] = 0.0
    return ok


def _rank_mod_p(M: np.ndarray) -> int:
    """Rank modulo p of one matrix of float64 integers in [0, p); a lower bound of its rank over Q."""
    M = M.copy()
    r = 0
    for c in range(M.shape[1]):
        nz = np.flatnonzero(M[r:, c])
        if nz.size == 0:
            continue
        i = r + int(nz[0])
        M[[r, i]] = M[[i, r]]
        M[r + 1:] = _mod(M[r, c] * M[r + 1:] - M[r + 1:, c, None] * M[r])
        r += 1
        if r == M.shape[0]:
            break
    return r


def _greedy_rows(Mf: np.ndarray, m: int) -> np.ndarray:
    """m row positions of Mf chosen by largest residual norm (a proposal only)."""
    R = Mf / np.maximum(np.abs(Mf).max(axis=1, keepdims=True), UNDERFLOW_GUARD)
    out = []
    for _ in range(m):
        nrm = np.einsum("ij,ij->i", R, R)
        k = int(np.argmax(nrm))
        out.append(k)
        if nrm[k] <= 0:
            break
        v = R[k] / np.sqrt(nrm[k])
        R = R - np.outer(R @ v, v)
        R[k] = 0.0
    while len(out) < m:
        out.append(out[-1])
    return np.array(out, dtype=np.intp)


def _ranks_full(A: list[list[int]], tights: list[list[int]], m: int, where: str) -> None:
    """Every tight set spans R^m (NotCertified otherwise)."""
    simp = [k for k, T in enumerate(tights) if len(T) == m]
    exact = [k for k, T in enumerate(tights) if len(T) < m]
    p = int(_P)
    Ap = np.array([[float(x % p) for x in r] for r in A], dtype=float)
    tall = [k for k, T in enumerate(tights) if len(T) > m]
    if tall:  # m rows picked by floats (greedy Gram-Schmidt); their determinant decides mod p
        Af = np.array([[float(x) for x in r] for r in A], dtype=float)
        sub = np.array([np.asarray(tights[k])[_greedy_rows(Af[tights[k]], m)] for k in tall], dtype=np.intp)
        ok = _nonsingular_mod_p(Ap[sub])
        exact.extend(k for k, good in zip(tall, ok.tolist()) if not good and _rank_mod_p(Ap[tights[k]]) < m)
    if simp:
        Ts = np.array([tights[k] for k in simp], dtype=np.intp)
        ok = _nonsingular_mod_p(Ap[Ts])
        exact.extend(simp[i] for i in np.flatnonzero(~ok).tolist())
    for k in exact:
        T = tights[k]
        if len(T) < m or flint.fmpz_mat(len(T), m, [x for j in T for x in A[j]]).rank() != m:
            raise CertificateRejected(f"{where}: facet {k}: its tight points do not span a hyperplane (rank < {m})")


def check_rational_family(keys, rows, h, facets, m: int, where: str, ridges_of, *, closure: bool = True):
    """Exact batched check that ``facets`` is the complete facet list of conv{g_j / h_j}.

    ``keys``: sorted point labels; ``rows[j]``, ``h[j]``: fmpq data; ``facets``: (normal, T)
    with fmpq normals; ``ridges_of(k, T)``: the ridges (point sets) of a non-simplicial facet,
    verified by the caller's recursion.  Requires m >= 2.  Returns the normals as integer rows
    with their denominators (for :func:`max_norm_sq`).
    """
    if not facets:
        raise CertificateRejected(f"{where}: the certificate lists no facet")
    Ab, _ = _scaled_rows([tuple(rows[j]) + (h[j],) for j in keys], m + 1)
    A = [r[:-1] for r in Ab]
    b = [r[-1] for r in Ab]
    for j, bj in zip(keys, b):
        if bj <= 0:
            raise CertificateRejected(f"{where}: point {j} has a non-positive right-hand side")
    for k, (a, _) in enumerate(facets):
        if len(a) != m:
            raise CertificateRejected(f"{where}: facet {k} has a normal of length {len(a)}, expected {m}")
    E, dd = _scaled_rows([a for a, _ in facets], m)
    pos = _products(A, b, E, dd, where)
    tights = []
    for k, ((_, T), got) in enumerate(zip(facets, pos)):
        gk = tuple(keys[i] for i in got)
        if tuple(sorted(T)) != gk:
            raise CertificateRejected(f"{where}: facet {k}: claimed tight set {tuple(T)} but the exact tight set is {gk}")
        tights.append(gk)
    _ranks_full(A, pos, m, where)
    if len(set(tights)) != len(tights):
        raise CertificateRejected(f"{where}: a facet repeats the normal of an earlier facet")
    if closure:
        _closure(tights, m, where, ridges_of)
    return E, dd


def _closure(tights: list[tuple], m: int, where: str, ridges_of) -> None:
    simp = [k for k, T in enumerate(tights) if len(T) == m]
    big = [k for k, T in enumerate(tights) if len(T) != m]
    big_sets = {k: set(tights[k]) for k in big}
    owner: dict = {}
    for k in big:
        for j in tights[k]:
            owner.setdefault(j, []).append(k)

    def in_big(R, k_self) -> bool:
        if not R:
            return False
        lists = [owner.get(j, ()) for j in R]
        cand = min(lists, key=len)
        return any(k != k_self and all(x in big_sets[k] for x in R) for k in cand)

    if simp:
        T = np.array([tights[k] for k in simp], dtype=np.int64)
        F = T.shape[0]
        R = np.concatenate([np.delete(T, t, axis=1) for t in range(m)], axis=0)  # ridge r of facet r % F
        owner_of = np.tile(np.arange(F), m)
        order = np.lexsort(R.T[::-1])
        Rs = R[order]
        same = np.all(Rs[1:] == Rs[:-1], axis=1)
        dup = np.zeros(Rs.shape[0], dtype=bool)
        dup[1:] |= same
        dup[:-1] |= same
        for i in np.flatnonzero(~dup).tolist():
            r = order[i]
            ridge = tuple(R[r].tolist())
            k = simp[owner_of[r]]
            if not in_big(ridge, k):
                raise CertificateRejected(f"{where}: facet {k}: the ridge on points {ridge} lies in no other listed facet")
    simp_sets = None
    for k in big:
        for ridge in ridges_of(k, tights[k]):
            if in_big(ridge, k):
                continue
            if simp_sets is None:
                simp_sets = {}
                for s in simp:
                    for j in tights[s]:
                        simp_sets.setdefault(j, []).append(s)
            cand = min((simp_sets.get(j, ()) for j in ridge), key=len) if ridge else ()
            if not any(all(x in tights[s] for x in ridge) for s in cand):
                raise CertificateRejected(f"{where}: facet {k}: the ridge on points {ridge} lies in no other listed facet")


def max_norm_sq(vecs, m: int, scaled=None):
    """max ||v||^2 over the fmpq vectors ``vecs``, exactly (an fmpq); ``scaled``: their integer
    rows and denominators when already at hand."""
    E, d = scaled if scaled is not None else _scaled_rows(vecs, m)
    emax = max((abs(x) for r in E for x in r), default=0)
    if len(set(d)) == 1 and emax * emax * m < _I62:
        n2 = np.einsum("ij,ij->i", *(2 * [np.array(E, dtype=np.int64).reshape(len(E), m)]))
        return flint.fmpq(int(n2.max()), d[0] * d[0])
    best = None
    for e, dk in zip(E, d):
        v = flint.fmpq(sum(x * x for x in e), dk * dk)
        if best is None or v > best:
            best = v
    return best
