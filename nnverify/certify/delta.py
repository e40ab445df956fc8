"""Certificates for delta (issue 2, point 6) and their independent exact verifier.

See :func:`verify_polar_certificate` for the argument.
"""

from __future__ import annotations

from typing import Any

import flint
import numpy as np

from nnverify.certify._types import PolarCertificate, PolygonCertificate
from nnverify.certify.family import check_rational_family, max_norm_sq
from nnverify.certify.delta_int import face_ridges_rational, verify_rational
from nnverify.certify.polygon import verify_polygon
from nnverify.errors import CertificateRejected, InvalidInput
from nnverify.numbers.exact import (
    fmpq_from_float,
    is_rational,
    parse_coordinate,
    to_exact,
)
from nnverify.numbers.sign import exact_sign
from nnverify.tolerances import UNDERFLOW_SLACK

__all__ = ["PolarCertificate", "PolygonCertificate", "verify_delta_certificate", "verify_polar_certificate"]


# ---------------------------------------------------------------------------------------------
# Independent verifier.  Written separately from the construction code in
# nnverify/geometry/polar_*.py: it shares no function with it (only flint / sympy / numpy).
# ---------------------------------------------------------------------------------------------

_U = 2.0 ** -53
_FMPQ = type(flint.fmpq(0))


class _Num:
    """Exact arithmetic of the verifier: fmpq for rational data, the exact reals of nnverify.numbers otherwise."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.numeric = False

    def zero(self):
        import flint

        return flint.fmpq(0)

    def one(self):
        return self.zero() + 1

    def sign(self, x) -> int:
        """Exact sign: fmpq directly; field elements by their exact zero test and ball sign;
        transcendental numbers by enclosures / Lindemann-Weierstrass, else Undecided (raised)."""
        if self.kind == "rational":
            return (x > 0) - (x < 0)
        return exact_sign(to_exact(x))

    def to_float(self, x) -> float:
        if self.kind == "rational":
            return int(x.p) / int(x.q)
        return float(to_exact(x))

    def rank(self, rows) -> int:
        """Rank by Gaussian elimination with exact pivot tests (flint's for rationals)."""
        M = [list(r) for r in rows]
        if M and self.kind == "rational":
            import flint

            return flint.fmpq_mat(len(M), len(M[0]), [c for r in M for c in r]).rank()
        return len(self.pivots(M))

    def pivots(self, rows) -> list[int]:
        """Pivot columns of the row echelon form (the coordinates kept in local charts)."""
        M = [list(r) for r in rows]
        if not M:
            return []
        ncol = len(M[0])
        rk = 0
        out = []
        for c in range(ncol):
            piv = next((i for i in range(rk, len(M)) if self.sign(M[i][c]) != 0), None)
            if piv is None:
                continue
            M[rk], M[piv] = M[piv], M[rk]
            p = M[rk][c]
            for i in range(rk + 1, len(M)):
                if self.sign(M[i][c]) != 0:
                    f = M[i][c] / p
                    M[i] = [self._s(M[i][k] - f * M[rk][k]) for k in range(ncol)]
            out.append(c)
            rk += 1
        return out

    def _s(self, x):
        return x


class _LazyMap:
    """Read-only mapping key -> fn(key) over fixed keys, evaluated on first access."""

    def __init__(self, keys, fn) -> None:
        self._keys = list(keys)
        self._set = set(self._keys)
        self._fn = fn
        self._val: dict = {}

    def __getitem__(self, k):
        v = self._val.get(k)
        if v is None:
            if k not in self._set:
                raise KeyError(k)
            v = self._fn(k)
            self._val[k] = v
        return v

    def __contains__(self, k) -> bool:
        return k in self._set

    def __iter__(self):
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)


class _Data:
    """Constraints <g_j, x> <= h_j to be checked, with float images for the filter."""

    def __init__(self, num: _Num, rows, h, floats=None) -> None:

        self.num = num
        self.keys = sorted(rows)
        self.rows = rows
        self.h = h
        self.m = len(rows[self.keys[0]])
        self._floats = floats
        self.pos = {j: i for i, j in enumerate(self.keys)}

    @property
    def Gf(self):
        if self._floats is None:
            self._float_images()
        return self._floats[0]

    @property
    def hf(self):
        if self._floats is None:
            self._float_images()
        return self._floats[1]

    def _float_images(self) -> None:
        import numpy as np

        num, rows, h = self.num, self.rows, self.h
        Gf = np.array([[num.to_float(c) for c in rows[j]] for j in self.keys], dtype=float).reshape(-1, self.m)
        self._floats = (Gf, np.array([num.to_float(h[j]) for j in self.keys], dtype=float))

    def tight_set(self, a: tuple, where: str) -> tuple[int, ...]:
        """The j with <a, g_j> = h_j; raises NotCertified if some <a, g_j> > h_j."""
        import numpy as np

        af = np.array([self.num.to_float(c) for c in a])
        val = self.hf - self.Gf @ af
        bound = (2 * self.m + 10) * _U * (np.abs(self.hf) + np.abs(self.Gf) @ np.abs(af)) + UNDERFLOW_SLACK
        if np.any(val < -bound):
            j = self.keys[int(np.flatnonzero(val < -bound)[0])]
            raise CertificateRejected(f"{where}: point {j} lies strictly outside the claimed facet")
        out = []
        for i in np.flatnonzero(val <= bound).tolist():
            j = self.keys[i]
            s = self.h[j]
            for gk, ak in zip(self.rows[j], a):
                s = s - gk * ak
            sg = self.num.sign(s)
            if sg < 0:
                raise CertificateRejected(f"{where}: point {j} lies strictly outside the claimed facet")
            if sg == 0:
                out.append(j)
        return tuple(out)


def _check_family(data: _Data, facets, faces, q_of, num: _Num, memo: dict, where: str, *, closure: bool = True):
    """Verify that ``facets`` is the complete facet list of conv{g_j / h_j} of ``data``.

    Each facet must (i) support every point (<a, g_j> <= h_j), (ii) have exactly the claimed
    tight set, of rank m, normals pairwise distinct; (iii) every ridge of every facet must lie
    in another listed facet.  Ridges of a facet with m tight points are its m sub-simplices;
    ridges of a larger facet are the facets of conv(T_F) given in ``faces`` and verified
    recursively in local coordinates.  In dimension 1 both end points must be listed.
    """
    m = data.m
    if not facets:
        raise CertificateRejected(f"{where}: the certificate lists no facet")
    if num.kind == "rational" and m >= 2 and (len(facets) >= 48 or len(data.keys) >= 256):
        # the same checks, on whole integer matrices
        return check_rational_family(data.keys, data.rows, data.h, facets, m, where,
                                     lambda k, T: _face_ridges(T, faces, q_of, num, memo, f"{where}: facet {k}"),
                                     closure=closure)
    seen = set()
    tights = []
    for k, (a, T) in enumerate(facets):
        if len(a) != m:
            raise CertificateRejected(f"{where}: facet {k} has a normal of length {len(a)}, expected {m}")
        key = tuple(a)
        if key in seen:
            raise CertificateRejected(f"{where}: facet {k} repeats the normal of an earlier facet")
        seen.add(key)
        got = data.tight_set(key, f"{where}: facet {k}")
        if tuple(sorted(T)) != got:
            raise CertificateRejected(f"{where}: facet {k}: claimed tight set {tuple(T)} but the exact tight set is {got}")
        if num.rank([data.rows[j] for j in got]) != m:
            raise CertificateRejected(f"{where}: facet {k}: its tight points do not span a hyperplane (rank < {m})")
        tights.append(got)
    if not closure:
        return
    if m == 1:
        if len(facets) != 2 or num.sign(facets[0][0][0]) * num.sign(facets[1][0][0]) >= 0:
            raise CertificateRejected(f"{where}: a segment needs exactly its two end points as facets")
        return
    owner: dict[int, set[int]] = {}
    for k, T in enumerate(tights):
        for j in T:
            owner.setdefault(j, set()).add(k)
    for k, T in enumerate(tights):
        if len(T) == m:
            ridges = [tuple(x for x in T if x != t) for t in T]
        else:
            ridges = _face_ridges(T, faces, q_of, num, memo, f"{where}: facet {k}")
        for R in ridges:
            others = set.intersection(*(owner.get(j, set()) for j in R)) - {k}
            if not others:
                raise CertificateRejected(f"{where}: facet {k}: the ridge on points {R} lies in no other listed facet")


def _recurse(num: _Num):
    """The face recursion for :mod:`nnverify.certify.delta_int` (ridges of a face, verified)."""
    return lambda T, faces, q_of, memo, where: _face_ridges(T, faces, q_of, num, memo, where)


def _face_ridges(T, faces, q_of, num: _Num, memo: dict, where: str):
    """Facets (as point sets) of the face conv{q_t : t in T}, verified from ``faces``."""
    T = tuple(sorted(T))
    if T in memo:
        return memo[T]
    claimed = faces.get(T)
    if claimed is None:
        raise CertificateRejected(f"{where}: the non-simplicial face on points {T} has no facet list in the certificate")
    if num.kind == "rational":
        got = face_ridges_rational(T, claimed, faces, q_of, memo, where, _recurse(num))
        if got is not None:
            memo[T] = got
            return got
    q = {t: q_of(t) for t in T}
    base = q[T[0]]
    K = num.pivots([tuple(x - y for x, y in zip(q[t], base)) for t in T[1:]])
    cnt = num.zero() + len(T)
    cen = [sum((q[t][k] for t in T), num.zero()) / cnt for k in K]
    rows = {t: tuple(q[t][k] - c for k, c in zip(K, cen)) for t in T}
    data = _Data(num, rows, {t: num.one() for t in T})
    _check_family(data, [(tuple(b), tuple(S)) for b, S in claimed], faces, q_of, num, memo, f"{where} > face {T[:6]}...")
    memo[T] = [tuple(sorted(S)) for _, S in claimed]
    return memo[T]


def verify_polar_certificate(Q: Any, certificate: PolarCertificate, *, form: str = "points"):
    """Independently re-check a :class:`PolarCertificate` in exact arithmetic.

    Argument.  Let L be the listed facets.  Each F in L is checked to be a genuine facet of
    conv(Q): its normal supports every q_j (<a_F, q_j> <= 1 exactly, by a filtered predicate:
    float evaluation with a rigorous error bound, exact evaluation near 1) and its tight set has
    affine dimension m - 1; normals are pairwise distinct.  For m >= 2, every ridge of every F
    (its sub-simplices if F is a simplex, otherwise the facets of the (m-1)-polytope F, proven
    complete by the same argument recursively in local coordinates) must lie in another listed
    facet.  Through a ridge pass exactly two facets of conv(Q), so L is closed under adjacency
    in the facet graph; that graph is connected (m >= 2), hence L is ALL facets.  (A plain
    triangulated-boundary closure would not do: two copies of one simplex close up along every
    ridge.)  All facets have the form <a, q> <= 1, so 0 is interior to conv(Q) and P is bounded;
    its vertices are exactly the a_F, so max ||x|| over P is max ||a_F||.

    Parameters
    ----------
    Q : sequence of rows or ActionSet
        The points (form "points") or the action set (form "voronoi", q_j = 2u_j/||u_j||^2).
    certificate : PolarCertificate

    Returns
    -------
    fmpq or sympy expression
        The exact value of max ||x||^2 over P.

    Raises
    ------
    NotCertified
        If any check fails.
    """

    if not isinstance(certificate, (PolarCertificate, PolygonCertificate)):
        raise CertificateRejected(f"expected a PolarCertificate or PolygonCertificate, got {type(certificate).__name__}")
    if certificate.form != form:
        raise CertificateRejected(f"the certificate is for form {certificate.form!r}, not {form!r}")
    kind, index, exact_row, floats = _read_data(Q, form)
    if kind != certificate.arithmetic:
        raise CertificateRejected(f"the certificate was built in {certificate.arithmetic} arithmetic, the data are {kind}")
    num = _Num(kind)
    conv = _converter(kind)
    if not index:
        raise CertificateRejected("there is no non-zero point, so the polar set is unbounded")
    rows = _LazyMap(index, lambda j: tuple(conv(c) for c in exact_row(j)))
    m = len(rows[index[0]])
    if certificate.dimension != m:
        raise CertificateRejected(f"the certificate is for dimension {certificate.dimension}, the data have {m}")
    if form == "voronoi":
        h = _LazyMap(index, lambda j: sum((c * c for c in rows[j]), num.zero()) / 2)
    else:
        h = _LazyMap(index, lambda j: num.one())
    if isinstance(certificate, PolygonCertificate):
        if m != 2:
            raise CertificateRejected("a polygon certificate needs 2-D data")
        return verify_polygon(rows, h, certificate, floats() if callable(floats) else floats)
    data = _Data(num, rows, h, floats() if callable(floats) and not (kind == "rational" and m >= 2) else None)
    qcache: dict[int, tuple] = {}

    def q_of(j: int) -> tuple:
        v = qcache.get(j)
        if v is None:
            v = tuple(c / h[j] for c in rows[j])
            qcache[j] = v
        return v

    if kind == "rational" and m >= 2:
        got = verify_rational(certificate, index, exact_row, q_of, conv, form, m, _recurse(num))
        if got is not None:
            return got
    facets = [(tuple(map(conv, a)), tuple(T)) for a, T in certificate.facets]
    faces = {tuple(sorted(k)): [(tuple(conv(c) for c in b), tuple(S)) for b, S in v] for k, v in certificate.faces.items()}
    if certificate.dual is None:
        scaled = _check_family(data, facets, faces, q_of, num, {}, "certificate")
    else:
        # dual proof: conv(A) (A = listed normals) has facets with normals q_j, so
        # {q : <a, q> <= 1, a in A} = conv{q_j} = conv(Q) and A is every vertex of P
        scaled = _check_family(data, facets, faces, q_of, num, {}, "certificate", closure=False)
        A = {k: facets[k][0] for k in range(len(facets))}
        ddata = _Data(num, A, {k: num.one() for k in A})
        dual = []
        for j, S in certificate.dual:
            if j not in rows:
                raise CertificateRejected(f"certificate (dual): row {j} is not a point of the data")
            dual.append((q_of(j), tuple(S)))
        dfaces = {tuple(sorted(k)): [(tuple(conv(c) for c in b), tuple(S)) for b, S in v]
                  for k, v in (certificate.dual_faces or {}).items()}
        _check_family(ddata, dual, dfaces, lambda k: A[k], num, {}, "certificate (dual)")
    best = _checked_argmax(facets, certificate, num, conv, kind, m=m, scaled=scaled)
    return best


def verify_delta_certificate(U: Any, certificate: PolarCertificate):
    """Exact delta^2 of (eq:bndVoronoi)/(eq:defCv) for U, re-verified from ``certificate``.

    Independent of the code that built the certificate; see :func:`verify_polar_certificate`
    for the argument (with q_j = 2 u_j / ||u_j||^2, i.e. constraints <u_j, x> <= ||u_j||^2/2).

    Parameters
    ----------
    U : ActionSet
        (For rows, use :func:`nnverify.verify_delta_certificate`, which builds the set first.)
    certificate : PolarCertificate
        From ``nnverify.geometry.voronoi.delta(U, exact=True).certificate``.

    Returns
    -------
    fmpq or sympy expression
        delta^2, exactly.

    Raises
    ------
    NotCertified
        If the certificate does not prove delta.

    Examples
    --------
    >>> from nnverify import action_set, delta
    >>> U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    >>> verify_delta_certificate(U, delta(U, exact=True).certificate)
    1/2
    """

    if not _is_action_set(U):
        raise InvalidInput("verify_delta_certificate: U must be an nnverify ActionSet (build one with "
                           "nnverify.action_set(rows); nnverify.verify_delta_certificate accepts rows too)")
    return verify_polar_certificate(U, certificate, form="voronoi")


def _is_action_set(U: Any) -> bool:
    """Duck-typed ActionSet check: the checker reads only these attributes and imports no
    construction code (so it cannot share a bug with it)."""
    return all(hasattr(U, a) for a in ("points", "exact_points", "arithmetic", "size"))


def _read_data(Q: Any, form: str) -> tuple[str, list[int], Any, Any]:
    """(arithmetic, indices of the non-zero rows, exact row j -> tuple, float images: None or a
    function making them)."""
    floats = None
    if form == "voronoi":
        if not _is_action_set(Q):
            raise InvalidInput("verify_delta_certificate: U must be an nnverify ActionSet "
                               "(build one with nnverify.action_set(rows))")
        kind = "algebraic" if Q.arithmetic == "algebraic" else "rational"
        index = list(range(1, Q.size))
        if Q.exact_points is None:
            P = Q.points

            def exact_row(j):
                return tuple(fmpq_from_float(float(c)) for c in P[j])
        else:
            E = Q.exact_points

            def exact_row(j):
                return tuple(E[j])
        # the checker trusts nothing the set computed: row 0 must be the origin, and the float
        # images of the filters are derived here from the exact rows (each within 1 ulp; h within 3)
        if Q.size < 1 or any(c != 0 for c in exact_row(0)):
            raise CertificateRejected("verify_delta_certificate: row 0 of the action set is not the zero action")
        if kind == "rational":
            def floats():  # made only when a float filter is used (not by the integer checks)
                if Q.exact_points is None:
                    Pf = np.asarray(Q.points[1:], dtype=float)  # float sets: the floats are the exact data
                else:
                    Pf = np.array([[float(c) for c in exact_row(j)] for j in index], dtype=float).reshape(len(index), -1)
                return Pf, 0.5 * np.einsum("ij,ij->i", Pf, Pf)
        return kind, index, exact_row, floats
    pts = []
    for i, r in enumerate(Q):
        pts.append([c if type(c) is _FMPQ else fmpq_from_float(float(c)) if isinstance(c, float) else parse_coordinate(c, where=f"Q[{i}]")
                    for c in r])
    index = [i for i, r in enumerate(pts) if any(c != 0 for c in r)]
    kind = "rational" if all(is_rational(c) for r in pts for c in r) else "algebraic"

    def exact_row(j):
        return tuple(pts[j])

    return kind, index, exact_row, floats


def _converter(kind: str) -> Any:
    """Coordinates into the verifier's arithmetic: fmpq (rational) or the exact reals of
    nnverify.numbers (algebraic: number-field elements, zero decided exactly)."""
    if kind != "rational":
        return to_exact
    import flint

    return lambda c: c if isinstance(c, flint.fmpq) else flint.fmpq(c)


def _checked_argmax(facets: list, certificate: PolarCertificate, num: _Num, conv: Any, kind: str, *,
                    m: int, scaled: Any) -> Any:
    """The largest squared norm of the listed normals, after checking the certificate's claims."""
    if kind == "rational":  # batched over the family (certify/family.py), same value
        best = max_norm_sq([a for a, _ in facets], m, scaled)
    else:
        best = None
        for a, _ in facets:
            v = sum((c * c for c in a), num.zero())
            if best is None or num.sign(v - best) > 0:
                best = v
    if not (0 <= certificate.argmax < len(facets)):
        raise CertificateRejected("the certificate's argmax index is out of range")
    a_star = facets[certificate.argmax][0]
    if num.sign(sum((c * c for c in a_star), num.zero()) - best) != 0:
        raise CertificateRejected("the certificate's argmax is not a vertex of largest norm")
    if num.sign(conv(certificate.value_sq) - best) != 0 if kind == "rational" else num.sign(to_exact(certificate.value_sq) - best) != 0:
        raise CertificateRejected("the certificate's value does not equal the largest squared norm of the vertices")
    if num.numeric and not certificate.numeric_decisions:
        raise CertificateRejected("a sign was decided only numerically (non-algebraic data) but the certificate is not flagged")
    return best
