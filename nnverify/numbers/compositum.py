"""Field constructions for :mod:`nnverify.numbers.field`: compositum and simple extensions.

* :func:`compositum` (K1, K2) -> (L, theta1 in L, theta2 in L): a primitive element
  gamma = theta2 + t theta1 of K1 K2 (t = 1, -1, 2, ...).  The minimal polynomial of gamma is
  the irreducible factor of R(x) = Res_y(f1(y), f2(x - t y)) that vanishes at gamma (selected by
  ball evaluation: distinct irreducible factors have no common root, so all but one exclude 0 at
  a fine enough ball).  theta1 is the common root of f1(y) and f2(gamma - t y) in L[y]; when
  their gcd over L is linear, gamma is primitive and theta1 = -g0/g1 (checked exactly:
  f1(theta1) = 0 and f2(theta2) = 0 in L).
* :func:`real_root_field` builds Q(alpha) for a real root alpha of an integer polynomial, the
  factor selected by an enclosure of alpha.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import flint

import nnverify.numbers.field as F

__all__ = ["compositum", "real_root_field", "select_factor"]

_PREC_MAX = 1 << 16


def select_factor(poly: flint.fmpz_poly, enclose: Callable[[int], flint.arb]) -> flint.fmpz_poly:
    """The irreducible factor of ``poly`` that vanishes at the number enclosed by ``enclose``."""
    _, facs = poly.factor()
    cands = [f for f, _ in facs if f.degree() >= 1]
    prec = 64
    while len(cands) > 1:
        old = flint.ctx.prec
        flint.ctx.prec = prec
        try:
            z = enclose(prec)
            cands = [f for f in cands if flint.arb_poly([int(c) for c in f.coeffs()])(z).contains(0)]
        finally:
            flint.ctx.prec = old
        prec *= 2
        if prec > _PREC_MAX:
            raise ArithmeticError("cannot isolate the root (enclosure too wide)")
    if not cands:
        raise ArithmeticError("no factor vanishes at the enclosed number")
    return cands[0]


_GEN_FIELDS: dict[tuple, F.GenField] = {}  # (minimal polynomial, index of the real root) -> field


def _root_index(h: flint.fmpz_poly, enclose: Callable[[int], flint.arb]) -> int | None:
    """Index of the enclosed number among h's real roots (flint's isolating balls), or None."""
    roots = [r.real for r, _ in h.complex_roots() if r.imag.is_zero()]
    prec = 64
    while prec <= _PREC_MAX:
        old = flint.ctx.prec
        flint.ctx.prec = prec
        try:
            z = enclose(prec)
        finally:
            flint.ctx.prec = old
        hits = [i for i, r in enumerate(roots) if r.overlaps(z)]
        if len(hits) == 1:
            return hits[0]
        if not hits:
            return None
        prec *= 2
    return None


def real_root_field(poly: flint.fmpz_poly, enclose: Callable[[int], flint.arb], sym: Callable[[], Any]):
    """(K or None, alpha): the field Q(alpha) and alpha in it (a rational when deg 1).

    Fields are cached by (minimal polynomial, which real root): the same constant met again
    (another coordinate, another agent, a second conversion) gets the SAME field object, so
    arithmetic between them needs no compositum and the embeddings are computed once.
    """
    h = select_factor(poly, enclose)
    if h.degree() == 1:
        c = h.coeffs()
        return None, flint.fmpq(-int(c[0]), int(c[1]))
    idx = _root_index(h, enclose) if h.degree() <= 64 else None
    key = None if idx is None else (tuple(int(c) for c in h.coeffs()), idx)
    K = _GEN_FIELDS.get(key) if key is not None else None
    if K is None:
        K = F.GenField(flint.fmpq_poly([int(c) for c in h.coeffs()]), enclose, sym)
        if key is not None and len(_GEN_FIELDS) < 10_000:
            _GEN_FIELDS[key] = K
    return K, K.gen()


def _to_zpoly(p: flint.fmpq_poly) -> list[int]:
    return [int(c) for c in p.numer().coeffs()]


def _poly_gcd(a: list, b: list) -> list:
    """gcd over a field of two coefficient lists (constant term first), made monic."""

    def trim(p):
        while p and p[-1] == 0:
            p.pop()
        return p

    a, b = trim(list(a)), trim(list(b))
    while b:
        # a mod b
        inv = 1 / b[-1]
        while len(a) >= len(b):
            q = a[-1] * inv
            shift = len(a) - len(b)
            for i, c in enumerate(b):
                a[shift + i] = a[shift + i] - q * c
            a.pop()
            trim(a)
        a, b = b, a
    inv = 1 / a[-1]
    return [c * inv for c in a]


def _eval_poly(coeffs: list, x: Any, zero: Any = None) -> Any:
    acc: Any = flint.fmpq(0) if zero is None else zero
    for c in reversed(coeffs):
        acc = acc * x + c
    return acc


def _mult_matrices(f1: list, f2: list):
    """Multiplication by y1 and y2 on A = Q[y1, y2] / (f1(y1), f2(y2)) (monic f_i), basis y1^i y2^j."""
    n1, n2 = len(f1) - 1, len(f2) - 1
    N = n1 * n2

    def mat(which):
        M = flint.fmpq_mat(N, N)
        n, f = (n1, f1) if which == 1 else (n2, f2)
        for i in range(n1):
            for j in range(n2):
                col = i * n2 + j
                k = i if which == 1 else j
                if k + 1 < n:
                    row = (i + 1) * n2 + j if which == 1 else i * n2 + j + 1
                    M[row, col] = 1
                else:  # y^n = -sum_{l<n} f_l y^l
                    for l in range(n):
                        row = l * n2 + j if which == 1 else i * n2 + l
                        M[row, col] = -f[l]
        return M

    return mat(1), mat(2), N


def compositum(K1: F.NumberField, K2: F.NumberField):
    """(L, theta1, theta2) with L = K1 K2 and theta_i the images of the generators in L.

    gamma = theta2 + t theta1; its minimal polynomial h is the factor of the resultant that
    vanishes at gamma.  theta1 is expressed in the powers of gamma by exact linear algebra in
    A = K1 (x) K2 = Q[y1, y2] / (f1, f2): find c with y1 - sum_k c_k gamma^k in the ideal
    h(gamma) A (the column space of h(M_gamma)); then theta1 = sum_k c_k gamma^k in L, checked by
    f1(theta1) = 0 and f2(gamma - t theta1) = 0 in L.
    """
    ctx = flint.fmpz_mpoly_ctx.get(("x", "y"))
    x, y = ctx.gens()
    f1 = _to_zpoly(K1.modulus)
    f2 = _to_zpoly(K2.modulus)
    q1 = [c for c in K1.modulus.coeffs()]
    q2 = [c for c in K2.modulus.coeffs()]
    My1, My2, N = _mult_matrices(q1, q2)
    zero = ctx.from_dict({(0, 0): 0})
    F1 = _eval_poly(f1, y, zero)
    for t in (1, -1, 2, -2, 3, -3, 5, 7, 11, 13):
        F2 = _eval_poly(f2, x - t * y, zero)
        R = F1.resultant(F2, "y")
        d = R.to_dict()
        deg = max(k[0] for k in d)
        Rp = flint.fmpz_poly([int(d.get((i, 0), 0)) for i in range(deg + 1)])

        def enclose(prec, t=t):
            return K2.theta(prec) + t * K1.theta(prec)

        def sym(t=t):
            return K2.theta_sympy() + t * K1.theta_sympy()

        L, gamma = real_root_field(Rp, enclose, sym)
        if L is None:  # pragma: no cover - impossible: deg >= 2 fields
            continue
        c = _express_y1(My1, My2, N, len(q2) - 1, t, L.modulus)
        if c is None:
            continue
        th1 = L.element(flint.fmpq_poly(c))
        th2 = gamma - t * th1
        if _eval_poly(list(K1.modulus.coeffs()), th1) != 0 or _eval_poly(list(K2.modulus.coeffs()), th2) != 0:
            continue
        return L, th1, th2
    raise ArithmeticError("no primitive element found for the compositum")


def _express_y1(My1, My2, N: int, n2: int, t: int, h: flint.fmpq_poly):
    """Coefficients c (length deg h) with y1 = sum c_k gamma^k modulo h(gamma) A, or None."""
    M = My2 + t * My1
    dh = h.degree()
    pows = []
    v = flint.fmpq_mat(N, 1)
    v[0, 0] = 1
    for _ in range(dh):
        pows.append(v)
        v = M * v
    cols = [[p[i, 0] for i in range(N)] for p in pows]
    if dh < N:
        H = flint.fmpq_mat(N, N)
        for co in reversed(h.coeffs()):
            H = H * M
            for i in range(N):
                H[i, i] += co
        cols += [[H[i, j] for i in range(N)] for j in range(N)]
    target = [flint.fmpq(0)] * N
    target[n2] = flint.fmpq(1)  # y1 is the basis vector of (i, j) = (1, 0)
    ncol = len(cols)
    A = flint.fmpq_mat(N, ncol + 1)
    for j, col in enumerate(cols):
        for i in range(N):
            A[i, j] = col[i]
    for i in range(N):
        A[i, ncol] = target[i]
    R, rk = A.rref()
    sol = [flint.fmpq(0)] * ncol
    for r in range(rk):
        piv = next(j for j in range(ncol + 1) if R[r, j] != 0)
        if piv == ncol:
            return None  # inconsistent: y1 is not in Q(gamma) modulo the ideal
        sol[piv] = R[r, ncol]
    return sol[:dh]


def _pmul(a: list, b: list) -> list:
    out: list = [flint.fmpq(0)] * (len(a) + len(b) - 1)
    for i, u in enumerate(a):
        for j, v in enumerate(b):
            out[i + j] = out[i + j] + u * v
    return out


SUBFIELD_MAX_DEGREE = 48  # a count: the degree of the larger field


def subfield_image(K: F.NumberField, k: F.NumberField, *, precisions=(256, 1024, 4096, 16384)):
    """The image of k's generator in K when k is a subfield of K (as real fields), else None.

    Two fields of degree 12 built from the same constants by different routes (so with different
    primitive elements) would otherwise need a compositum of degree up to 144 and be given up.
    An integer relation b theta_k = sum_i a_i theta_K^i is proposed by LLL on a lattice of
    rounded powers (python-flint fmpz_mat.lll); it is then *proven*: the candidate c in K
    satisfies f_k(c) = 0 exactly, and |c - theta_k| is below the separation of f_k's complex roots,
    so c is theta_k itself. A failed proof returns None (the caller gives up as before).
    """
    n = K.degree
    if n % k.degree or n > SUBFIELD_MAX_DEGREE:
        return None  # the lattice has n + 1 rows: beyond this size LLL at these precisions is slow
    fk = list(k.modulus.coeffs())
    sep = _root_separation(k)
    if sep is None:
        return None
    for prec in precisions:
        old = flint.ctx.prec
        flint.ctx.prec = prec + 64
        try:
            tK, tk = K.theta(prec + 64), k.theta(prec + 64)
            vals = [tK**i for i in range(n)] + [-tk]
            scale = flint.arb(2) ** prec
            ints = [(v * scale).mid().floor().unique_fmpz() for v in vals]
        finally:
            flint.ctx.prec = old
        if any(v is None for v in ints):
            continue
        rows = [[int(i == j) for j in range(n + 1)] + [int(ints[i])] for i in range(n + 1)]
        red = flint.fmpz_mat(rows).lll()
        for r in range(red.nrows()):
            a = [int(red[r, j]) for j in range(n + 1)]
            if a[n] == 0:
                continue
            cand = K.element(flint.fmpq_poly([flint.fmpq(a[i], a[n]) for i in range(n)]))
            if isinstance(cand, flint.fmpq) or _eval_poly(fk, cand) != 0:
                continue
            old = flint.ctx.prec
            flint.ctx.prec = prec
            try:
                diff = abs(F.arb_at(cand, prec) - k.theta(prec))
            finally:
                flint.ctx.prec = old
            if diff < sep:
                return cand
    return None


def _root_separation(k: F.NumberField) -> flint.arb | None:
    """A certified lower bound on the distance between two complex roots of k's minimal polynomial."""
    roots = flint.fmpq_poly(list(k.modulus.coeffs())).complex_roots()
    best = None
    for i in range(len(roots)):
        for j in range(i):
            d = abs(roots[i][0] - roots[j][0])
            lo = d.lower()
            if not lo > 0:
                return None
            best = lo if best is None or lo < best else best
    return flint.arb(best) / 2 if best is not None else None


F._compositum.append(compositum)
F._subfield.append(subfield_image)
