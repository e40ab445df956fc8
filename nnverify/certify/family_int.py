"""The batched rational facet-family check on integer matrices (for :mod:`nnverify.certify.delta`).

The same claims as :func:`nnverify.certify.family.check_rational_family`, with the data and the
certificate turned into integers ONCE (rows a_j . x <= b_j, b_j > 0; normals e_k / d_k) and every
check done on whole arrays:

(i) support and tight sets: a_j . e_k - b_j d_k <= 0 for all (j, k), zero exactly on the claimed
    tight set (int64 when every magnitude is provably below 2^62, exact fmpz otherwise);
(ii) rank: through the ridge graph (see :func:`check_int_family`) one simplicial facet per
    connected component, and every non-simplicial facet, is checked directly: its m x m
    integer matrix M (a greedy float pick of m rows for a larger set) is non-singular when an
    approximate inverse X (floats) gives ||I - X M||_inf < 1, bounded RIGOROUSLY (the
    floating-point error of the product included, with a factor-2 margin); otherwise its
    determinant modulo a prime decides, and exact flint ranks decide the rest;
(iii) distinct normals: tight sets of rank m determine the normal, so distinct tight sets;
(iv) ridge closure of the simplicial facets: the ridges T minus {t} are keyed by an additive
    hash, sorted by key, and each is matched to an EQUAL ridge of another facet (compared
    entry by entry); ridges left unmatched must lie in a listed non-simplicial facet (checked
    as sets), which are recursed into by the caller's ``ridges_of``.

Shares no code with the construction (numpy and python-flint only).
"""

from __future__ import annotations

import itertools
import math

import flint
import numpy as np

from nnverify.certify.family import _P, _nonsingular_mod_p, _rank_mod_p
from nnverify.errors import CertificateRejected
from nnverify.tolerances import ARGMAX_PREFILTER_RTOL, UNDERFLOW_GUARD

__all__ = ["IntRows", "check_int_family", "int_normals", "int_rows", "max_norm_sq_int"]

_I62 = 1 << 62
_U = 2.0 ** -53
_HASH = np.random.default_rng(20_240_917)  # fixed: the hash only orders, equality is exact
# the squared-norm estimates are trusted (relative error far below ARGMAX_PREFILTER_RTOL) only
# well inside the normal float range
_NORMAL_LO, _NORMAL_HI = np.sqrt(np.finfo(float).tiny), np.sqrt(np.finfo(float).max)


class IntRows:
    """Integer rows a_j . x <= b_j: int64 arrays when every entry fits (``An``, ``bn``), the
    Python-int lists ``A``, ``b`` otherwise (made from the arrays on demand)."""

    __slots__ = ("An", "_A", "_b", "bn", "m", "n")

    def __init__(self, A, b, m: int, An: np.ndarray | None = None, bn: np.ndarray | None = None) -> None:
        self._A, self._b, self.m = A, b, m
        if An is None and A is not None:
            An = _int64([x for r in A for x in r])
            An = None if An is None else An.reshape(len(A), m)
        if bn is None and b is not None:
            bn = _int64(list(b))
        if An is None or bn is None:
            An = bn = None
        self.An, self.bn = An, bn
        self.n = len(A) if A is not None else An.shape[0]

    @property
    def A(self) -> list[list[int]]:
        if self._A is None:
            self._A = self.An.tolist()
        return self._A

    @property
    def b(self) -> list[int]:
        if self._b is None:
            self._b = self.bn.tolist()
        return self._b

    def take(self, pos: list[int]) -> IntRows:
        if self.An is not None:
            return IntRows(None, None, self.m, self.An[pos], self.bn[pos])
        return IntRows([self.A[j] for j in pos], [self.b[j] for j in pos], self.m)

    def amax(self) -> int:
        if self.An is not None:
            return int(np.abs(self.An).max()) if self.n else 0
        return max((abs(x) for r in self.A for x in r), default=0)

    def bmax(self) -> int:
        if self.bn is not None:
            return int(np.abs(self.bn).max()) if self.n else 0
        return max(map(abs, self.b), default=0)


def _int64(vals) -> np.ndarray | None:
    """Python ints or fmpz as an int64 array, or None when one does not fit."""
    try:
        return np.fromiter(vals, dtype=np.int64, count=len(vals))
    except (OverflowError, TypeError):
        return None


def _per_row(vecs) -> tuple[list[list[int]], list[int]]:
    """Integer rows and denominators, one fmpq vector at a time (flint's lcm and scaling)."""
    E, d = [], []
    for v in vecs:
        N, D = flint.fmpq_mat(1, len(v), list(v)).numer_denom()
        E.append(list(map(int, N.entries())))
        d.append(int(D))
    return E, d


def int_normals(vecs, m: int) -> IntRows:
    """Integer e_k and d_k > 0 with vecs[k] = e_k / d_k (rows of fmpq or int; one common
    denominator through flint when it is short, else per row), as :class:`IntRows`.
    TypeError for other numbers."""
    F = len(vecs)
    if not F:
        return IntRows([], [], m)
    sample = [tuple(_fq(c) for c in v) for v in vecs[:: max(1, F // 8)]]
    if math.lcm(*_per_row(sample)[1]).bit_length() > 40:  # a long common denominator: per row
        E, d = _per_row([tuple(_fq(c) for c in v) for v in vecs])
        return IntRows(E, d, m)
    M = flint.fmpq_mat(F, m, list(itertools.chain.from_iterable(vecs)))
    N, D = M.numer_denom()
    D = int(D)
    if D.bit_length() <= 62:
        ent = N.entries()
        En = _int64(ent)
        if En is not None:
            return IntRows(None, None, m, En.reshape(F, m), np.full(F, D, dtype=np.int64))
        flat = list(map(int, ent))
        return IntRows([flat[i:i + m] for i in range(0, F * m, m)], [D] * F, m)
    E, d = _per_row([tuple(_fq(c) for c in v) for v in vecs])
    return IntRows(E, d, m)


def _fq(c) -> flint.fmpq:
    """fmpq or int as fmpq; TypeError for anything else (the generic path converts it)."""
    if isinstance(c, flint.fmpq):
        return c
    if isinstance(c, (int, flint.fmpz)) and not isinstance(c, bool):
        return flint.fmpq(c)
    raise TypeError(f"not an exact rational: {type(c).__name__}")


def int_rows(raw, m: int, *, voronoi: bool) -> IntRows:
    """The data as integer rows: form "voronoi" (u_j = c_j / delta_j: 2 delta_j c_j . x <=
    ||c_j||^2), else points (q_j = c_j / delta_j: c_j . x <= delta_j).  TypeError for
    non-rational numbers; CertificateRejected for a zero row."""
    C = int_normals(raw, m)
    if not voronoi:
        R = C
    elif C.An is not None and C.n and (int(np.abs(C.An).max()) ** 2 * m < _I62
                                       and 2 * int(C.bn.max()) * int(np.abs(C.An).max()) < _I62):
        R = IntRows(None, None, m, 2 * C.bn[:, None] * C.An, np.einsum("ij,ij->i", C.An, C.An))
    else:
        R = IntRows([[2 * dj * x for x in c] for c, dj in zip(C.A, C.b)], [sum(x * x for x in c) for c in C.A], m)
    if (R.bn is not None and np.any(R.bn <= 0)) or (R.bn is None and any(x <= 0 for x in R.b)):
        raise CertificateRejected("a point of the data is zero (no polar constraint)")
    return R


def max_norm_sq_int(N: IntRows):
    """max ||e_k / d_k||^2 over the normals, exactly (an fmpq).  Large integers: float
    estimates (relative error < 2^-40, checked finite and normal) discard every k more than
    1e-9 below the largest estimate, which cannot be the maximum; the rest compare exactly."""
    if N.An is not None and N.n and int(N.bn.min()) == int(N.bn.max()) and int(np.abs(N.An).max()) ** 2 * N.m < _I62:
        n2 = np.einsum("ij,ij->i", N.An, N.An)
        return flint.fmpq(int(n2.max()), int(N.bn[0]) ** 2)
    E, d = N.A, N.b
    cand = range(N.n)
    try:
        Ef = np.array([[float(x) for x in e] for e in E], dtype=float).reshape(N.n, N.m)
        Ef /= np.array([float(x) for x in d], dtype=float)[:, None]
        with np.errstate(all="ignore"):
            est = np.einsum("ij,ij->i", Ef, Ef)
        if est.size and np.all(np.isfinite(est)) and _NORMAL_LO < est.max() < _NORMAL_HI:
            cand = np.flatnonzero(est >= est.max() * (1 - ARGMAX_PREFILTER_RTOL)).tolist()
    except OverflowError:  # an integer beyond the float range: compare all exactly
        pass
    best = None
    for k in cand:
        v = flint.fmpq(sum(x * x for x in E[k]), d[k] * d[k])
        if best is None or v > best:
            best = v
    return best


def _pairs(R: IntRows, N: IntRows, where: str) -> tuple[np.ndarray, np.ndarray]:
    """All (k, j) with a_j . e_k = b_j d_k, sorted by k then j; rejects a_j . e_k > b_j d_k."""
    n, F, m = R.n, N.n, R.m
    En, dn = N.An, N.bn
    ks, js = [], []
    if R.An is not None and En is not None and R.amax() * N.amax() * m < _I62 and R.bmax() * N.bmax() < _I62:
        step = max(1, 4_000_000 // max(n, 1))
        for s in range(0, F, step):
            D = En[s:s + step] @ R.An.T - np.outer(dn[s:s + step], R.bn)
            if np.any(D > 0):
                k, j = (int(x) for x in np.argwhere(D > 0)[0])
                raise CertificateRejected(f"{where}: facet {s + k}: point position {j} lies strictly outside the claimed facet")
            k, j = np.nonzero(D == 0)
            ks.append(k + s)
            js.append(j)
    else:
        return _pairs_filtered(R, N, where)
    if not ks:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    return np.concatenate(ks), np.concatenate(js)


def _pairs_filtered(R: IntRows, N: IntRows, where: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_pairs` for large integers: floats with a rigorous error bound decide every
    entry whose sign they fix, Python integers decide the rest (the tight pairs among them)."""
    n, F, m = R.n, N.n, R.m
    A, b, E, d = R.A, R.b, N.A, N.b
    with np.errstate(all="ignore"):
        Af = np.array([[float(x) for x in r] for r in A], dtype=float).reshape(n, m)
        bf = np.array([float(x) for x in b], dtype=float)
        Ef = np.array([[float(x) for x in r] for r in E], dtype=float).reshape(F, m)
        df = np.array([float(x) for x in d], dtype=float)
    finite = all(np.isfinite(X).all() for X in (Af, bf, Ef, df))
    u = (2 * m + 10) * _U
    ks, js = [], []
    step = max(1, 2_000_000 // max(n, 1))
    for s in range(0, F, step):
        if finite:
            with np.errstate(all="ignore"):
                val = Ef[s:s + step] @ Af.T - np.outer(df[s:s + step], bf)
                bound = u * (np.abs(Ef[s:s + step]) @ np.abs(Af).T + np.outer(np.abs(df[s:s + step]), np.abs(bf)))
            if not np.isfinite(bound).all():
                val, bound = np.zeros((min(step, F - s), n)), np.full((min(step, F - s), n), np.inf)
        else:
            val, bound = np.zeros((min(step, F - s), n)), np.full((min(step, F - s), n), np.inf)
        if np.any(val > bound):
            k, j = (int(x) for x in np.argwhere(val > bound)[0])
            raise CertificateRejected(f"{where}: facet {s + k}: point position {j} lies strictly outside the claimed facet")
        for k, j in np.argwhere(val >= -bound).tolist():
            x = sum(p * q for p, q in zip(A[j], E[s + k])) - b[j] * d[s + k]
            if x > 0:
                raise CertificateRejected(f"{where}: facet {s + k}: point position {j} lies strictly outside the claimed facet")
            if x == 0:
                ks.append(s + k)
                js.append(j)
    return np.array(ks, dtype=np.intp), np.array(js, dtype=np.intp)


def _claimed(claims, keys: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The claimed tight sets as sorted (k, position) pairs."""
    lens = np.fromiter(map(len, claims), dtype=np.intp, count=len(claims))
    flat = np.fromiter(itertools.chain.from_iterable(claims), dtype=np.int64, count=int(lens.sum()))
    pos = np.searchsorted(keys, flat)
    pos = np.minimum(pos, max(len(keys) - 1, 0))
    if flat.size and (not len(keys) or np.any(keys[pos] != flat)):
        raise CertificateRejected(f"{where}: a claimed tight set names a point that is not in the data")
    kc = np.repeat(np.arange(len(claims)), lens)
    o = np.lexsort((pos, kc))
    return kc[o], pos[o]


def _first_bad(ks, js, kc, jc, F: int) -> int:
    a = [set() for _ in range(F)]
    b = [set() for _ in range(F)]
    for k, j in zip(ks.tolist(), js.tolist()):
        a[k].add(j)
    for k, j in zip(kc.tolist(), jc.tolist()):
        b[k].add(j)
    return next((k for k in range(F) if a[k] != b[k]), 0)


def _nonsingular_float(M: np.ndarray) -> np.ndarray:
    """Per matrix of the stack M (B, m, m) of integers (exact in float64): True when an
    approximate inverse X gives ||I - X M||_inf < 1 rigorously (then M is non-singular);
    False means undecided."""
    B, m, _ = M.shape
    try:
        with np.errstate(all="ignore"):
            X = np.linalg.solve(M, np.broadcast_to(np.eye(m), M.shape))
    except np.linalg.LinAlgError:
        return np.zeros(B, dtype=bool)
    with np.errstate(all="ignore"):
        R = np.eye(m) - X @ M
        absx = np.abs(X)
        # |I - XM| <= |fl(I - fl(XM))| (1 + u) + gamma_m |X||M| (elementwise), sums rounded
        # at most by gamma_m relatively; gamma := (2m + 10) u covers every factor twice
        g = (2 * m + 10) * _U
        bound = np.abs(R).sum(axis=2).max(axis=1) * (1 + g) + 2 * g * (absx @ np.abs(M)).sum(axis=2).max(axis=1)
    return np.isfinite(bound) & (bound * (1 + g) < 0.5)


def _greedy_batched(Af: np.ndarray, sets: list[list[int]], m: int) -> np.ndarray:
    """For each row set, m rows picked by largest residual norm among an evenly spaced sample
    (floats; a proposal only: what is picked is then proven non-singular, else the whole set
    is decided modulo a prime or exactly)."""
    L = min(max(len(S) for S in sets), 8 * m)
    idx = np.full((len(sets), L), -1, dtype=np.intp)
    for i, S in enumerate(sets):  # an evenly spaced sample of at most 8 m rows of each set
        S = np.asarray(S, dtype=np.intp)
        pick = S if S.size <= L else S[np.linspace(0, S.size - 1, L).astype(np.intp)]
        idx[i, :pick.size] = pick
    Z = np.vstack([Af, np.zeros((1, m))])[idx]  # pads read the zero row
    with np.errstate(all="ignore"):
        Z = Z / np.maximum(np.abs(Z).max(axis=2, keepdims=True), UNDERFLOW_GUARD)
        B = np.arange(len(sets))
        out = np.zeros((len(sets), m), dtype=np.intp)
        for t in range(m):
            nrm = np.einsum("blm,blm->bl", Z, Z)
            k = np.argmax(nrm, axis=1)
            out[:, t] = k
            top = nrm[B, k]
            v = Z[B, k] / np.sqrt(np.where(top > 0, top, 1.0))[:, None]
            Z = Z - np.einsum("bl,bm->blm", np.einsum("blm,bm->bl", Z, v), v)
            Z[B, k] = 0.0
    got = np.take_along_axis(idx, out, axis=1)
    # a pad picked (the set has rank < m in floats): use the set's first row instead, so that
    # only rows OF the set are ever tested (a repeated row makes the matrix singular)
    return np.where(got < 0, idx[:, :1], got)


def _full_rank(R: IntRows, tights: list[list[int]], which: list[int], m: int, where: str) -> None:
    """Tight sets ``which`` (each with >= m points) span R^m: m rows (all of a simplicial set,
    a greedy float pick of a larger one) proven non-singular by floats with a rigorous bound,
    else modulo a prime, else by the exact flint rank of the whole set."""
    if not which:
        return
    floats_ok = R.An is not None and R.amax() < (1 << 52)
    Af = R.An.astype(float) if floats_ok else np.array([[float(x) for x in r] for r in R.A], dtype=float).reshape(R.n, m)
    sub = np.zeros((len(which), m), dtype=np.intp)
    simp = [i for i, k in enumerate(which) if len(tights[k]) == m]
    tall = [i for i, k in enumerate(which) if len(tights[k]) > m]
    if simp:
        sub[simp] = np.array([tights[which[i]] for i in simp], dtype=np.intp)
    if tall:
        sub[tall] = _greedy_batched(Af, [tights[which[i]] for i in tall], m)
    ok = _nonsingular_float(Af[sub]) if floats_ok else np.zeros(len(which), dtype=bool)
    if ok.all():
        return
    p = int(_P)
    und = np.flatnonzero(~ok)
    Ap = np.array([[float(x % p) for x in r] for r in R.A], dtype=float).reshape(R.n, m)
    ok2 = _nonsingular_mod_p(Ap[sub[und]])
    for i in und[~ok2].tolist():
        T = tights[which[i]]
        if len(T) > m and _rank_mod_p(Ap[T]) == m:
            continue
        if flint.fmpz_mat(len(T), m, [x for j in T for x in R.A[j]]).rank() != m:
            raise CertificateRejected(f"{where}: facet {which[i]}: its tight points do not span a hyperplane (rank < {m})")


def check_int_family(R: IntRows, keys: np.ndarray, N: IntRows, claims, m: int, where: str,
                     ridges_of, *, closure: bool = True) -> None:
    """Exact batched check that the normals e_k / d_k (rows of N) with tight sets ``claims`` (labels from
    ``keys``, sorted labels of the rows of R) are the complete facet list of conv{a_j / b_j}.

    ``ridges_of(k, T)``: the ridges (label sets) of a non-simplicial facet k with tight labels
    T, verified by the caller (recursion in local charts).  Requires m >= 2.

    Rank by adjacency: let facets k, k' (m tight points each, tight sets distinct) share the
    ridge R = T_k minus {t}, and let T_k' span R^m.  Then R is independent, v = a_k - a_k' is
    orthogonal to span(R) (both normals are tight on R), and <v, g_t> = h_t - <a_k', g_t> > 0
    (t is not in T_k', else T_k' = T_k), so g_t is not in span(R): T_k spans R^m.  Hence one
    rank check per connected component of the simplicial facets' ridge graph suffices.
    """
    F = N.n
    if not F:
        raise CertificateRejected(f"{where}: the certificate lists no facet")
    ks, js = _pairs(R, N, where)
    kc, jc = _claimed(claims, keys, where)
    if ks.shape != kc.shape or np.any(ks != kc) or np.any(js != jc):
        k = _first_bad(ks, js, kc, jc, F)
        got = tuple(keys[js[ks == k]].tolist())
        raise CertificateRejected(f"{where}: facet {k}: claimed tight set {tuple(claims[k])} but the exact tight set is {got}")
    counts = np.bincount(ks, minlength=F)
    if np.any(counts < m):
        k = int(np.flatnonzero(counts < m)[0])
        raise CertificateRejected(f"{where}: facet {k}: its tight points do not span a hyperplane (rank < {m})")
    if counts.min() != counts.max():
        off = np.concatenate([[0], np.cumsum(counts)]).tolist()
        jl = js.tolist()
        tights = [jl[off[k]:off[k + 1]] for k in range(F)]
    else:
        c = int(counts[0])
        tights = js.reshape(F, c).tolist()
    if len(set(map(tuple, tights))) != F:
        raise CertificateRejected(f"{where}: a facet repeats the normal of an earlier facet")
    simp = np.flatnonzero(counts == m)
    T = js[np.isin(ks, simp)].reshape(simp.size, m) if simp.size else np.zeros((0, m), dtype=np.intp)
    ea, eb, miss = _ridge_matching(T, len(keys), m)
    roots = _components(simp.size, ea, eb)
    seeds = simp[roots].tolist() if simp.size else []
    _full_rank(R, tights, seeds + np.flatnonzero(counts > m).tolist(), m, where)
    if closure:
        _closure(tights, counts, T, simp, miss, keys, m, where, ridges_of)


def _ridge_matching(T: np.ndarray, n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of simplicial facets (rows of T) sharing a ridge, and the ridges r (row r // m,
    dropped column r % m) equal to no ridge of another row.  Ridges are sorted by an additive
    hash key; neighbours in that order are matched only when equal entry by entry, and any
    ridge left over is re-decided by an exact lexicographic sort."""
    S = T.shape[0]
    if not S:
        z = np.zeros(0, dtype=np.intp)
        return z, z, z
    w = _HASH.integers(1, 1 << 62, size=n, dtype=np.int64)
    W = w[T]
    with np.errstate(over="ignore"):
        key = (W.sum(axis=1)[:, None] - W).ravel()
    order = np.argsort(key, kind="stable")
    R_all = np.concatenate([np.delete(T, t, axis=1) for t in range(m)], axis=0)  # row t * S + k
    ridge = R_all[(order % m) * S + order // m]
    same = (key[order][1:] == key[order][:-1]) & np.all(ridge[1:] == ridge[:-1], axis=1)
    dup = np.zeros(order.size, dtype=bool)
    dup[1:] |= same
    dup[:-1] |= same
    i = np.flatnonzero(same)
    ea, eb = order[i] // m, order[i + 1] // m
    miss = order[~dup]
    if miss.size:  # a ridge with no equal neighbour in hash order: the exact sort decides
        o2 = np.lexsort(R_all.T[::-1])
        Rs = R_all[o2]
        eq = np.all(Rs[1:] == Rs[:-1], axis=1)
        d2 = np.zeros(Rs.shape[0], dtype=bool)
        d2[1:] |= eq
        d2[:-1] |= eq
        i2 = np.flatnonzero(eq)
        ea = np.concatenate([ea, o2[i2] % S])
        eb = np.concatenate([eb, o2[i2 + 1] % S])
        r2 = o2[~d2]
        miss = (r2 % S) * m + r2 // S
    return ea, eb, miss


def _components(S: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """One representative (the smallest index) per connected component of the graph on S
    nodes with edges (a, b): hooking of roots and pointer jumping (every round hooks a root,
    so at most S rounds)."""
    p = np.arange(S)
    while a.size:
        pa, pb = p[a], p[b]
        if np.array_equal(pa, pb):
            break
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        np.minimum.at(p, hi, lo)
        while True:
            q = p[p]
            if np.array_equal(q, p):
                break
            p = q
    return np.flatnonzero(p == np.arange(S))


def _closure(tights, counts, T: np.ndarray, simp: np.ndarray, miss: np.ndarray, keys: np.ndarray, m: int, where: str,
             ridges_of) -> None:
    """Every ridge of every facet lies in another listed facet."""
    big = np.flatnonzero(counts != m).tolist()
    big_sets = {k: set(tights[k]) for k in big}
    owner: dict = {}
    for k in big:
        for j in tights[k]:
            owner.setdefault(j, []).append(k)

    def in_big(Rg, k_self) -> bool:
        if not Rg:
            return False
        cand = min((owner.get(j, ()) for j in Rg), key=len)
        return any(k != k_self and all(x in big_sets[k] for x in Rg) for k in cand)

    for r in miss.tolist():
        row = T[r // m].tolist()
        rg = row[:r % m] + row[r % m + 1:]
        k = int(simp[r // m])
        if not in_big(rg, k):
            lab = tuple(keys[rg].tolist())
            raise CertificateRejected(f"{where}: facet {k}: the ridge on points {lab} lies in no other listed facet")
    simp_of: dict | None = None
    pos = {int(v): i for i, v in enumerate(keys.tolist())} if big else {}
    for k in big:
        for rg_lab in ridges_of(k, tuple(keys[tights[k]].tolist())):
            rg = [pos[x] for x in rg_lab]
            if in_big(rg, k):
                continue
            if simp_of is None:
                simp_of = {}
                for s in simp.tolist():
                    for j in tights[s]:
                        simp_of.setdefault(j, []).append(s)
            cand = min((simp_of.get(j, ()) for j in rg), key=len) if rg else ()
            if not any(all(x in tights[s] for x in rg) for s in cand):
                raise CertificateRejected(f"{where}: facet {k}: the ridge on points {tuple(rg_lab)} lies in no other listed facet")
