"""Exact rational polyhedra through the Parma Polyhedra Library (pplpy): V_U(0), its polar, (A1).

For RATIONAL data only (exact rationals, or floats read as their exact binary values).  PPL's
double description method (``C_Polyhedron``, GMP integers throughout) turns the constraints
``<g_j, x> <= h_j`` (h_j > 0) of the polar polytope P = {x : <q_j, x> <= 1}, q_j = g_j / h_j
(V_U(0) of (eq:bndVoronoi) with g_j = u_j, h_j = ||u_j||^2 / 2; the (A1) margin polar with
h_j = 1), into its vertices; the tight sets are then decided by exact integer products here.

PPL PROPOSES, the independent checker (:mod:`nnverify.certify.delta`) proves: this module only
builds the data of a :class:`~nnverify.certify.delta.PolarCertificate` (facet normals of conv(Q)
= vertices of P, their tight sets, face lists of non-simplicial faces in the checker's local
charts, or the dual facet list of conv(vertices)).

Sharp edges of PPL guarded here: an empty constraint or generator system is never handed to it
(it aborts the process inside cysignals), and its computations are not interruptible, so every
call is budgeted by size BEFORE it is made (:func:`within_budget`: constraints x dimension, a
count, never a time); beyond the budget the caller falls back to its own exact code.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

from nnverify.certify._rows import RationalRows
from nnverify.tolerances import ARGMAX_PREFILTER_RTOL

__all__ = [
    "PPL_MAX_DIM",
    "PPL_MAX_ENTRIES",
    "PPL_MAX_FACES",
    "PplBudget",
    "PplPolar",
    "bounded_vertices",
    "polar",
    "voronoi_ints",
    "within_budget",
]

# budgets (counts): constraints x dimension handed to one double-description call, the
# dimension, and the number of non-simplicial faces whose facet lists are computed
PPL_MAX_ENTRIES = 400_000
PPL_MAX_DIM = 16
PPL_MAX_FACES = 2_000

_I64 = 1 << 62
# the squared-norm estimates are trusted (relative error far below ARGMAX_PREFILTER_RTOL) only
# well inside the normal float range
_NORMAL_LO, _NORMAL_HI = np.sqrt(np.finfo(float).tiny), np.sqrt(np.finfo(float).max)


class PplBudget(Exception):
    """The computation is beyond the count budget (or PPL's output is not what was expected):
    the caller falls back to its own exact code."""


def within_budget(n: int, m: int) -> bool:
    """True when a double description call on ``n`` constraints in dimension ``m`` is allowed."""
    return 1 <= n and 1 <= m <= PPL_MAX_DIM and n * m <= PPL_MAX_ENTRIES


@dataclass(frozen=True)
class PplPolar:
    """The polar polytope P = {x : <g_j, x> <= h_j} computed by PPL (positions 0..n-1 of the rows).

    Attributes
    ----------
    vertices : RationalRows
        Vertices of P (= facet normals a_F of conv(Q), Q = {g_j / h_j}), in PPL's order: a
        sequence of fmpq tuples kept as PPL's integers (numerators, divisors).
    tight : list of tuple of int
        For vertex k, the rows j (positions) with <g_j, a_k> = h_j, sorted.
    active : tuple of int
        Rows whose constraint is a facet of P (q_j a vertex of conv(Q)), sorted; duplicate
        rows of one facet are all listed.
    facet_rows : tuple of (int, tuple of int)
        One row per facet of P (the smallest position) with the vertices (indices into
        ``vertices``) on it: the facets of conv(vertices), for the dual certificate.
    vertices_float : ndarray (F, m)
        Float images of the vertices.
    tight_labels : tuple of tuple of int or None
        ``tight`` with every position j replaced by ``labels[j]`` (when labels were given).
    argmax : int
        The first vertex of largest norm (exact integer comparison).
    value_sq : fmpq or None
        Its squared norm.
    """

    vertices: list
    tight: list
    active: tuple
    facet_rows: tuple
    vertices_float: np.ndarray
    tight_labels: tuple | None = None
    argmax: int = 0
    value_sq: Any = None


def _lcm_den(vals) -> int:
    den = 1
    for c in vals:
        q = int(c.q)
        if q != 1:
            den = den * q // math.gcd(den, q)
    return den


def _int_rows(G: Sequence[Sequence[Any]], h: Sequence[Any]) -> tuple[list[list[int]], list[int]]:
    """Integer rows (a_j, b_j), primitive, with a_j . x <= b_j iff g_j . x <= h_j (h_j > 0)."""
    n = len(G)
    m = len(G[0])
    step = max(1, n // 8)
    small = _lcm_den([c for j in range(0, n, step) for c in tuple(G[j]) + (h[j],)]).bit_length() <= 40
    N, D = flint.fmpq_mat(n, m + 1, [c for j in range(n) for c in tuple(G[j]) + (h[j],)]).numer_denom() if small else (None, 0)
    if small and int(D).bit_length() <= 62:  # one small common denominator: flint's conversion
        flat = [int(x) for x in N.entries()]
        A, b = [], []
        for i in range(0, len(flat), m + 1):
            r = flat[i:i + m + 1]
            g = math.gcd(*r)
            if g > 1:
                r = [x // g for x in r]
            A.append(r[:-1])
            b.append(r[-1])
        return A, b
    A, b = [], []
    for j in range(len(G)):
        r = G[j]
        hj = h[j]
        den = _lcm_den(list(r) + [hj])
        a = [int(c.p) * (den // int(c.q)) for c in r]
        bj = int(hj.p) * (den // int(hj.q))
        g = math.gcd(bj, *a)
        if g > 1:
            a = [x // g for x in a]
            bj //= g
        A.append(a)
        b.append(bj)
    return A, b


def voronoi_ints(points: Sequence[Sequence[Any]], m: int) -> tuple[list[list[int]], list[int]] | None:
    """Primitive integer rows (a_j, b_j) of V_U(0): <u_j, x> <= ||u_j||^2 / 2, from fmpq points
    u_j (none zero), through one common denominator D (u_j = c_j / D: 2 D c_j . x <= ||c_j||^2);
    None when the numbers are too large for int64 (then :func:`_int_rows` converts)."""
    n = len(points)
    if not n:
        return None
    N, D = flint.fmpq_mat(n, m, [c for r in points for c in r]).numer_denom()
    C = _as_int64(list(map(int, N.entries())))
    D = int(D)
    if C is None or D.bit_length() > 28:
        return None
    C = C.reshape(n, m)
    if int(np.abs(C).max()) >= (1 << 28):
        return None
    Ab = np.empty((n, m + 1), dtype=np.int64)
    Ab[:, :m] = 2 * D * C
    Ab[:, m] = np.einsum("ij,ij->i", C, C)
    g = np.gcd.reduce(np.abs(Ab), axis=1)
    if np.any(Ab[:, m] <= 0):
        return None
    Ab //= g[:, None]
    return Ab[:, :m].tolist(), Ab[:, m].tolist()


def _ppl():
    import ppl  # heavy C extension: imported only when a rational polyhedron is computed

    return ppl


def _polyhedron(A: list[list[int]], b: list[int], m: int):
    """PPL's C_Polyhedron {x : A x <= b} (A non-empty)."""
    if not A:  # an empty constraint system aborts the process inside PPL
        raise PplBudget("no constraint")
    ppl = _ppl()
    cs = ppl.Constraint_System()
    LE = ppl.Linear_Expression
    for a, bj in zip(A, b):
        cs.insert(LE(a, -bj) <= 0)
    return ppl.C_Polyhedron(cs)


def _generators(A: list[list[int]], b: list[int], m: int):
    return _polyhedron(A, b, m).minimized_generators()


def recession(A: list[list[int]], b: list[int], m: int):
    """("bounded", vertices, irredundant constraints as primitive (a, b)) of {A x <= b}, or
    ("ray", c) for a recession direction c (A c <= 0, c != 0).  The vertices are (E, d): the
    integer numerators as one flat list (F * m entries, row-major) and the divisors."""
    P = _polyhedron(A, b, m)
    coef, divs = [], []
    for g in P.minimized_generators():
        if g.is_point():
            coef.append(g.coefficients())
            divs.append(g.divisor())
        elif g.is_ray() or g.is_line():
            return "ray", tuple(map(int, g.coefficients()))
    facets = set()
    for c in P.minimized_constraints():
        if not c.is_inequality():  # 0 is interior (b > 0): no equality can appear
            raise PplBudget("PPL returned an equality for a full-dimensional polyhedron")
        facets.add((tuple(-x for x in map(int, c.coefficients())), int(c.inhomogeneous_term())))
    flat = list(map(int, itertools.chain.from_iterable(coef)))  # map(int): gmpy2 mpz -> int in C
    return "bounded", (flat, list(map(int, divs))), facets


def bounded_vertices(A: list[list[int]], b: list[int], m: int) -> tuple[list[tuple[int, ...]], list[int]]:
    """Vertices e_k / d_k (integer numerators, divisors d_k > 0) of the polytope {x : A x <= b}.

    Integer rows; the caller budgets the call by size first (PPL cannot be interrupted).

    Raises
    ------
    PplBudget
        No row (never handed to PPL), or the polyhedron is empty or unbounded.
    """
    if not A or len(A[0]) != m:
        raise PplBudget("no constraint")
    E, d = [], []
    for g in _generators(A, b, m):
        if not g.is_point():
            raise PplBudget("the polyhedron is unbounded (PPL returned a ray or line)")
        E.append(tuple(map(int, g.coefficients())))
        d.append(int(g.divisor()))
    if not E:
        raise PplBudget("the polyhedron is empty")
    return E, d


def _as_int64(vals: list[int]) -> np.ndarray | None:
    """The integers as an int64 array, or None when one does not fit."""
    try:
        return np.fromiter(vals, dtype=np.int64, count=len(vals))
    except OverflowError:
        return None


def _pairs(A: list[list[int]], b: list[int], E: list[int], d: list[int], m: int) -> tuple[np.ndarray, np.ndarray]:
    """All (vertex k, row j) with a_j . e_k = b_j d_k, sorted by k then j (exact integers)."""
    n, F = len(A), len(d)
    An, bn, En, dn = _as_int64([x for r in A for x in r]), _as_int64(b), _as_int64(E), _as_int64(d)
    small = all(x is not None for x in (An, bn, En, dn))
    if small:
        amax, emax = int(np.abs(An).max()), int(np.abs(En).max()) if F else 0
        small = amax * emax * m < _I64 and int(np.abs(bn).max()) * int(dn.max()) < _I64
    ks, js = [], []
    if small:
        An, En = An.reshape(n, m), En.reshape(F, m)
        step = max(1, 4_000_000 // max(n, 1))
        for s in range(0, F, step):
            k, j = np.nonzero((En[s:s + step] @ An.T) == np.outer(dn[s:s + step], bn))
            ks.append(k + s)
            js.append(j)
    else:  # large integers: floats with a rigorous error bound sort out the clearly slack pairs
        with np.errstate(all="ignore"):
            Af = np.array([[float(x) for x in r] for r in A], dtype=float).reshape(n, m)
            bf = np.array([float(x) for x in b], dtype=float)
            Ef = np.array([float(x) for x in E], dtype=float).reshape(F, m)
            df = np.array([float(x) for x in d], dtype=float)
        u = (2 * m + 16) * 2.0 ** -53
        step = max(1, 2_000_000 // max(n, 1))
        for s in range(0, F, step):
            with np.errstate(all="ignore"):
                val = Ef[s:s + step] @ Af.T - np.outer(df[s:s + step], bf)
                bound = u * (np.abs(Ef[s:s + step]) @ np.abs(Af).T + np.outer(df[s:s + step], np.abs(bf)))
            near = np.abs(val) <= bound
            near |= ~np.isfinite(bound) | ~np.isfinite(val)
            k_, j_ = [], []
            for k, j in np.argwhere(near).tolist():
                if sum(p * q for p, q in zip(A[j], E[(s + k) * m:(s + k + 1) * m])) == b[j] * d[s + k]:
                    k_.append(s + k)
                    j_.append(j)
            ks.append(np.array(k_, dtype=np.intp))
            js.append(np.array(j_, dtype=np.intp))
    if not ks:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    return np.concatenate(ks), np.concatenate(js)


def _groups(keys: np.ndarray, vals: np.ndarray, count: int) -> list[list[int]]:
    """vals grouped by keys (keys sorted, 0 <= key < count) as lists."""
    cnt = np.bincount(keys, minlength=count)
    v = vals.tolist()
    if count and cnt.min() == cnt.max():
        c = int(cnt[0])
        return [v[i:i + c] for i in range(0, count * c, c)]
    off = np.concatenate([[0], np.cumsum(cnt)]).tolist()
    return [v[off[i]:off[i + 1]] for i in range(count)]


def polar(G: Sequence[Sequence[Any]], h: Sequence[Any], *, ints: tuple | None = None,
          labels: Sequence[int] | None = None) -> PplPolar | tuple:
    """Vertices and tight sets of P = {x : <g_j, x> <= h_j}, or ("ray", c) when P is unbounded.

    ``G`` rows of fmpq (no zero row), ``h`` fmpq > 0; c is an exact integer direction with
    <g_j, c> <= 0 for every j (a recession ray or line of P), so 0 is not in int conv(Q).
    ``ints``: the same system already as primitive integer rows (A, b), when at hand;
    ``labels``: increasing labels of the rows, for :attr:`PplPolar.tight_labels`.

    Raises
    ------
    PplBudget
        Beyond :func:`within_budget`.
    """
    n = len(G)
    m = len(G[0]) if n else 0
    if not within_budget(n, m):
        raise PplBudget(f"{n} constraints in dimension {m} exceed the PPL budget")
    A, b = ints if ints is not None else _int_rows(G, h)
    if any(x <= 0 for x in b):
        raise PplBudget("a right-hand side is not positive")
    got = recession(A, b, m)
    if got[0] == "ray":
        return got
    _, (E, d), irredundant = got
    F = len(d)
    ks, js = _pairs(A, b, E, d, m)
    tight = _groups(ks, js, F)
    first: dict[tuple, int] = {}
    active = []
    for j in range(n):  # rows are primitive, as are PPL's constraints: equal keys, equal facets
        key = (tuple(A[j]), b[j])
        if key in irredundant:
            active.append(j)
            first.setdefault(key, j)
    if len(first) != len(irredundant):
        raise PplBudget("an irredundant constraint of PPL matches no row")
    o = np.argsort(js, kind="stable")
    on = _groups(js[o], ks[o], n)
    facet_rows = tuple((j, tuple(on[j])) for j in sorted(first.values()))
    En = _as_int64(E)
    dn = _as_int64(d)
    if En is not None and dn is not None:  # the vertices stay integers (fmpq tuples made on access)
        verts = RationalRows(En.reshape(F, m), dn, m)
    else:
        verts = RationalRows([E[i:i + m] for i in range(0, F * m, m)], list(d), m)
    if En is not None and F and int(np.abs(En).max()) < (1 << 53) and max(d) < (1 << 53):
        Vf = En.reshape(F, m).astype(float) / np.array(d, dtype=float)[:, None]
    else:
        Vf = np.array([int(x) / d[i // m] for i, x in enumerate(E)], dtype=float).reshape(F, m)
    tl = None
    if labels is not None:
        lab = np.asarray(labels, dtype=np.int64)
        if lab.shape != (n,) or (n > 1 and np.any(np.diff(lab) <= 0)):
            raise PplBudget("row labels must be increasing, one per row")
        tl = tuple(map(tuple, _groups(ks, lab[js], F)))
    k, vsq = _largest(En, E, d, m)
    return PplPolar(verts, tight, tuple(active), facet_rows, Vf, tl, k, vsq)


def _largest(En: np.ndarray | None, E: list[int], d: list[int], m: int) -> tuple[int, Any]:
    """(first k maximising ||e_k||^2 / d_k^2, that value) in exact integers."""
    F = len(d)
    if not F:
        return 0, None
    if En is not None and len(set(d)) == 1 and int(np.abs(En).max()) ** 2 * m < _I64:
        n2 = np.einsum("ij,ij->i", En.reshape(F, m), En.reshape(F, m))
        k = int(np.argmax(n2))
        return k, flint.fmpq(int(n2[k]), d[0] * d[0])
    cand = range(F)  # float estimates discard the clearly smaller ones (relative error < 2^-40)
    try:
        Ef = np.array([float(x) for x in E], dtype=float).reshape(F, m) / np.array([float(x) for x in d])[:, None]
        with np.errstate(all="ignore"):
            est = np.einsum("ij,ij->i", Ef, Ef)
        if np.all(np.isfinite(est)) and _NORMAL_LO < est.max() < _NORMAL_HI:
            cand = np.flatnonzero(est >= est.max() * (1 - ARGMAX_PREFILTER_RTOL)).tolist()
    except OverflowError:  # an integer beyond the float range: compare all exactly
        pass
    best_k, best = 0, None
    for k in cand:
        v = flint.fmpq(sum(x * x for x in E[k * m:(k + 1) * m]), d[k] * d[k])
        if best is None or v > best:
            best_k, best = k, v
    return best_k, best
