"""Rational delta certificates checked on integer matrices (for :mod:`nnverify.certify.delta`).

The primal family, the dual family and every non-simplicial face are checked by
:func:`nnverify.certify.family_int.check_int_family`; ``recurse(T, faces, q_of, memo, where)``
is the caller's verified face recursion (ridges of the face on points T).  Shares no code with
the construction.
"""

from __future__ import annotations

import flint
import numpy as np

from nnverify.certify._rows import FacetList, RationalRows
from nnverify.certify._types import PolarCertificate
from nnverify.certify.family_int import IntRows, check_int_family, int_normals, int_rows, max_norm_sq_int
from nnverify.certify.family_small import SMALL_FAMILY_ENTRIES, check_small_family, small_rows
from nnverify.errors import CertificateRejected

__all__ = ["face_ridges_rational", "verify_rational"]


def verify_rational(certificate: PolarCertificate, index, exact_row, q_of, conv, form: str, m: int, recurse):
    """The rational certificate on integer matrices (:mod:`nnverify.certify.family_int`): the
    data and the normals are turned into integers once, the dual family reuses both (its
    points are the normals, its normals the q_j of the data).  None when a number is not an
    fmpq or int (the generic path converts it)."""
    stored = isinstance(certificate.facets, FacetList) and isinstance(certificate.facets.normals, RationalRows)
    if stored:  # the normals as integers already (numerators, divisors): read, not converted
        normals, claims = certificate.facets.normals, list(certificate.facets.tights)
    else:
        for k, (a, _) in enumerate(certificate.facets):
            if len(a) != m:
                raise CertificateRejected(f"certificate: facet {k} has a normal of length {len(a)}, expected {m}")
        normals, claims = [a for a, _ in certificate.facets], [T for _, T in certificate.facets]
    try:
        R = int_rows([exact_row(j) for j in index], m, voronoi=form == "voronoi")
        N = _stored_normals(normals, m) if stored else int_normals(normals, m)
    except TypeError:
        return None
    if not len(normals):
        raise CertificateRejected("certificate: the certificate lists no facet")

    def local(faces_in):
        return {tuple(sorted(k)): [(tuple(conv(c) for c in b), tuple(S)) for b, S in v] for k, v in (faces_in or {}).items()}

    faces, memo = local(certificate.faces), {}
    _family(R, index, N, claims, m, "certificate",
            lambda k, T: recurse(T, faces, q_of, memo, f"certificate: facet {k}"),
            closure=certificate.dual is None)
    if certificate.dual is not None:
        # dual proof: conv(A) (A = listed normals) has facets with normals q_j, so
        # {q : <a, q> <= 1, a in A} = conv{q_j} = conv(Q) and A is every vertex of P; the
        # points of that family are the normals e_k / d_k, its normals the q_j = a_j / b_j
        pos = {int(j): i for i, j in enumerate(index)}
        sel = []
        for j, _ in certificate.dual:
            if j not in pos:
                raise CertificateRejected(f"certificate (dual): row {j} is not a point of the data")
            sel.append(pos[j])
        dfaces, dmemo, acache = local(certificate.dual_faces), {}, {}

        def a_of(k):
            if k not in acache:
                acache[k] = tuple(map(conv, normals[k]))
            return acache[k]

        _family(N, range(N.n), R.take(sel), [S for _, S in certificate.dual], m, "certificate (dual)",
                lambda k, T: recurse(T, dfaces, a_of, dmemo, f"certificate (dual): facet {k}"))
    best = max_norm_sq_int(N)
    if not (0 <= certificate.argmax < N.n):
        raise CertificateRejected("the certificate's argmax index is out of range")
    e, dk = N.A[certificate.argmax] if N.An is None else N.An[certificate.argmax].tolist(), int(N.b[certificate.argmax]) if N.bn is None else int(N.bn[certificate.argmax])
    if flint.fmpq(sum(x * x for x in e), dk * dk) != best:
        raise CertificateRejected("the certificate's argmax is not a vertex of largest norm")
    if conv(certificate.value_sq) != best:
        raise CertificateRejected("the certificate's value does not equal the largest squared norm of the vertices")
    return best


def _stored_normals(rows: RationalRows, m: int) -> IntRows:
    """The normals e_k / d_k of a :class:`RationalRows` as :class:`IntRows`, after checking
    their shape and d_k > 0 (TypeError for entries that are not integers)."""
    got = rows.int64()
    if got is not None:
        E, d = got
        if E.ndim != 2 or E.shape != (d.shape[0], m) or d.ndim != 1:
            raise CertificateRejected(f"certificate: the stored normals do not have shape (F, {m})")
        if d.size and int(d.min()) <= 0:
            raise CertificateRejected("certificate: a stored normal has a divisor <= 0")
        return IntRows(None, None, m, E, d)
    E, d = rows.int_lists()
    if not all(type(x) is int for e in E for x in e) or not all(type(x) is int for x in d):
        raise TypeError("stored normals that are not Python integers")  # the generic path converts
    if len(E) != len(d):
        raise CertificateRejected("certificate: the stored normals and divisors differ in number")
    for k, e in enumerate(E):
        if len(e) != m:
            raise CertificateRejected(f"certificate: facet {k} has a normal of length {len(e)}, expected {m}")
    if any(x <= 0 for x in d):
        raise CertificateRejected("certificate: a stored normal has a divisor <= 0")
    return IntRows(E, d, m)


def face_ridges_rational(T, claimed, faces, q_of, memo: dict, where: str, recurse):
    """The rational face check on integer matrices: the local chart (pivot columns of the
    differences to q_{T[0]}, centred at the centroid) by flint's exact matrices, then the
    face's facet family by :func:`nnverify.certify.family_int.check_int_family`.  None for a
    face of dimension < 2 or non-fmpq numbers (the generic path decides)."""
    q = [q_of(t) for t in T]
    m = len(q[0])
    try:
        Q = flint.fmpq_mat(len(T), m, [c for r in q for c in r])
    except TypeError:
        return None
    t = len(T)
    # differences q_i - q_0 (rows 1..t-1) and the centred chart, as products of exact matrices
    diff = flint.fmpz_mat(t - 1, t, [(-1 if c == 0 else int(c == i + 1)) for i in range(t - 1) for c in range(t)])
    R, rk = (flint.fmpq_mat(diff) * Q).rref()
    K = [next(c for c in range(m) if R[i, c] != 0) for i in range(rk)]
    if len(K) < 2:
        return None
    dim = len(K)
    sel = flint.fmpz_mat(m, dim, [int(K[c] == r) for r in range(m) for c in range(dim)])
    centre = flint.fmpz_mat(t, t, [t * int(i == j) - 1 for i in range(t) for j in range(t)])
    Ym = flint.fmpq_mat(centre) * (Q * flint.fmpq_mat(sel)) / t  # row i: q_i[K] - centroid[K]
    normals = [b for b, _ in claimed]
    if any(len(b) != dim for b in normals):
        raise CertificateRejected(f"{where} > face {T[:6]}...: a local normal has the wrong length")
    claims = [S for _, S in claimed]
    here = f"{where} > face {T[:6]}..."

    def ridges_of(k, S):
        return recurse(S, faces, q_of, memo, f"{here}: facet {k}")

    try:
        if t * len(normals) * dim <= SMALL_FAMILY_ENTRIES:  # a small face: Python integers
            C, D = Ym.numer_denom()  # y_i = C_i / D
            ent = list(map(int, C.entries()))
            E, d = small_rows(normals)
            check_small_family([ent[i * dim:(i + 1) * dim] for i in range(t)], [int(D)] * t, T, E, d, claims, dim,
                               here, ridges_of)
            return [tuple(sorted(S)) for S in claims]
        N = int_normals(normals, dim)
    except TypeError:
        return None
    ye = Ym.entries()
    Y = [tuple(ye[i * dim:(i + 1) * dim]) for i in range(t)]
    check_int_family(int_rows(Y, dim, voronoi=False), np.asarray(T, dtype=np.int64), N, claims, dim, here, ridges_of)
    return [tuple(sorted(S)) for S in claims]


def _family(R: IntRows, keys, N: IntRows, claims, m: int, where: str, ridges_of, *, closure: bool = True) -> None:
    """The family check on integer rows: Python integers for a small family, else batched."""
    if R.n * N.n * m <= SMALL_FAMILY_ENTRIES:
        check_small_family(R.A, R.b, list(keys), N.A, N.b, claims, m, where, ridges_of, closure=closure)
        return
    check_int_family(R, np.asarray(keys, dtype=np.int64), N, claims, m, where, ridges_of, closure=closure)
