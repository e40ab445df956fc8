"""Independent exact verifier of (A1) results (used by :func:`nnverify.geometry.assumption.verify_a1`).

It shares no code with the search in ``assumption_exact`` / ``assumption_cert``: inner products
are summed here, ranks come from ``flint.fmpq_mat.rank`` (rational) or from an elimination of its
own with exact pivot tests (algebraic).  Only the exact number type and its sign
(:func:`nnverify.numbers.sign.exact_sign`) are shared.
"""

from __future__ import annotations

import math

import flint
import numpy as np

from nnverify.tolerances import FLOAT_EQ_RTOL, REPORTED_FLOAT_RTOL
from nnverify.certify.delta import verify_polar_certificate
from nnverify.errors import NotCertified
from nnverify.numbers.exact import is_rational, to_exact, to_float, to_fmpq, to_sympy
from nnverify.numbers.sign import exact_sign
from nnverify.numbers.surd import Deferred, raw_field

__all__ = ["check"]


def _algebraic(values) -> bool:
    return not all(is_rational(x) for x in values)


def _ip(a, b, alg: bool):
    if alg:
        acc = flint.fmpq(0)
        for x, y in zip(a, b):
            acc = acc + to_exact(x) * to_exact(y)
        return acc
    s = flint.fmpq(0)
    for x, y in zip(a, b):
        s += to_fmpq(x) * to_fmpq(y)
    return s


def _sign(x) -> int:
    return exact_sign(x)


def _rank(rows, m: int, alg: bool) -> int:
    if not rows:
        return 0
    if not alg:
        M = flint.fmpq_mat(len(rows), m, [to_fmpq(c) for r in rows for c in r])
        return int(M.rank())
    M = [[to_exact(c) for c in r] for r in rows]
    rk = 0
    for c in range(m):
        piv = next((i for i in range(rk, len(M)) if exact_sign(M[i][c]) != 0), None)
        if piv is None:
            continue
        M[rk], M[piv] = M[piv], M[rk]
        for i in range(rk + 1, len(M)):
            if exact_sign(M[i][c]) != 0:
                f = M[i][c] / M[rk][c]
                M[i] = [M[i][k] - f * M[rk][k] for k in range(m)]
        rk += 1
    return rk


def check(U, result) -> str | None:
    """None when ``result`` re-verifies exactly for U, else the reason."""
    cert = result.certificate
    if cert is None:
        return "no exact certificate (float path result)"
    m = U.dimension
    pts = U.exact_points if U.exact_points is not None else U.exact_rational_points()
    if cert.holds != result.holds:
        return "certificate and result disagree on the verdict"
    if result.holds:
        return _check_holds(U, result, cert, pts, m)
    return _check_fails(U, result, cert, pts, m)


def _check_holds(U, result, cert, pts, m) -> str | None:
    V = list(cert.spanning_subset)
    if tuple(V) != tuple(result.spanning_subset or ()):
        return "spanning subset differs from the certificate's"
    if len(set(V)) != len(V) or any(not (1 <= v < U.size) for v in V):
        return "spanning subset has repeated or out-of-range rows (row 0 is the zero action)"
    if result.spanning_subset_input != tuple(U.input_indices[v][0] for v in V):
        return "spanning_subset_input does not match U.input_indices"
    lam = list(cert.weights)
    if len(lam) != len(V):
        return "one weight per point of V is required"
    rows = [pts[v] for v in V]
    alg = _algebraic([c for r in rows for c in r] + lam)
    for v, w in zip(V, lam):
        if _sign(w) <= 0:
            return f"weight of row {v} is not positive"
    for i in range(m):
        if alg:
            s = flint.fmpq(0)
            for w, r in zip(lam, rows):
                s = s + to_exact(w) * to_exact(r[i])
        else:
            s = sum((to_fmpq(w) * to_fmpq(r[i]) for w, r in zip(lam, rows)), flint.fmpq(0))
        if _sign(s) != 0:
            return f"sum of lambda_v v is not 0 in coordinate {i}"
    if _rank(rows, m, alg) != m:
        return "rank V < m, so 0 is not interior"
    mini = dict(cert.minimality)
    if sorted(mini) != sorted(V) or len(cert.minimality) != len(V):
        return "minimality needs one direction per point of V"
    for v in V:
        c = mini[v]
        if len(c) != m or all(_sign(x) == 0 for x in c):
            return f"minimality direction for row {v} is zero or of the wrong length"
        a = alg or _algebraic(c)
        for w in V:
            if w != v and _sign(_ip(c, pts[w], a)) > 0:
                return f"minimality direction for row {v} does not separate row {w}"
    if not (result.margin > 0) and not np.isnan(result.margin):  # nan: margin not computed
        return "(A1) holds but the margin is not positive"
    return _check_margin(U, result, pts)


def _check_margin(U, result, pts) -> str | None:
    """margin^2 * max{||x||^2 : <u_j, x> <= 1} = 1, through core-B's polar-hull verifier."""
    cert = result.margin_certificate
    raw = raw_field(result, "margin_exact")  # a deferred closed form is checked without sympy
    if cert is None or raw is None:
        # float sets report a float margin by design; exact data must prove the margin it reports
        reported = isinstance(result.margin, float) and math.isfinite(result.margin)
        if result.holds and reported and getattr(U, "exact_points", None) is not None:
            return "a margin is reported for exact data without an exact margin certificate"
        return None


    try:
        v2 = verify_polar_certificate([list(r) for r in pts[1:]], cert, form="points")
    except NotCertified as exc:
        return f"margin certificate rejected: {exc}"
    if isinstance(raw, Deferred):  # margin_exact = sqrt(s) exactly, s = raw.square() rational
        sq, mf = raw.square(), raw.to_float()
    else:
        sq, mf = to_sympy(result.margin_exact) ** 2, to_float(result.margin_exact)
    if exact_sign(to_exact(sq) * to_exact(v2) - 1) != 0:
        return "margin_exact is not 1 / max ||x|| over the polar of conv(U)"
    if abs(result.margin - mf) > REPORTED_FLOAT_RTOL * max(1.0, abs(result.margin)):
        return "float margin differs from margin_exact"
    return None


def _check_fails(U, result, cert, pts, m) -> str | None:
    c = cert.direction
    if c is None or len(c) != m or all(_sign(x) == 0 for x in c):
        return "separating direction is missing or zero"
    if result.separating_direction_exact is None or tuple(result.separating_direction_exact) != tuple(c):
        return "separating_direction_exact differs from the certificate's"
    alg = _algebraic(c) or U.arithmetic == "algebraic"
    for k in range(U.size):
        if _sign(_ip(c, pts[k], alg)) > 0:
            return f"<c, u> > 0 for row {k}"
    cf = np.array([to_float(x) for x in c], dtype=float)
    n = np.linalg.norm(cf)
    d = np.asarray(result.separating_direction, dtype=float)
    if not (n > 0) or d.shape != (m,) or np.linalg.norm(d - cf / n) > REPORTED_FLOAT_RTOL or abs(np.linalg.norm(d) - 1) > FLOAT_EQ_RTOL:
        return "float separating_direction is not the unit vector of the exact c"
    if result.margin != 0.0:
        return "(A1) fails but the margin is not 0"
    return None
