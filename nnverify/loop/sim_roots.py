"""First positive root of a polynomial of degree <= 3 (private; formation event times).

``p`` is given low-to-high, ``p[0] >= 0`` (the gap f_c(0) of an action not yet tied).  Leading
zero constant terms are divided out (t = 0 is the current event, not a new one).
"""

from __future__ import annotations

import math
from typing import Any
from nnverify.tolerances import BISECTION_RTOL


def _horner(p: list[float], t: float) -> float:
    v = 0.0
    for c in reversed(p):
        v = v * t + c
    return v


def _strip_low(p: list[Any]) -> list[Any] | None:
    k = 0
    while k < len(p) and p[k] == 0:
        k += 1
    if k == len(p):
        return None
    q = list(p[k:])
    while len(q) > 1 and q[-1] == 0:
        q.pop()
    return q


def _quad_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a t^2 + b t + c (a may be 0)."""
    if a == 0.0:
        return [] if b == 0.0 else [-c / b]
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    s = math.sqrt(disc)
    qq = -0.5 * (b + math.copysign(s, b))
    out = []
    if qq != 0.0:
        out.append(c / qq)
    out.append(qq / a)
    return out


def first_positive_root_float(p: list[float], *, bound: float | None = None) -> float | None:
    """Smallest t > 0 with p(t) = 0, searched in (0, bound] when ``bound`` is given."""
    q = _strip_low([float(c) for c in p])
    if q is None or len(q) == 1:
        return None
    if q[0] < 0.0:
        return 0.0
    if all(c >= 0.0 for c in q):  # Descartes: no sign change, no positive root
        return None
    n = len(q) - 1
    cauchy = 1.0 + max(abs(c / q[-1]) for c in q[:-1])
    hi_all = cauchy if bound is None else min(cauchy, float(bound))
    if hi_all <= 0.0:
        return None
    # monotone pieces between the critical points of q
    dq = [k * q[k] for k in range(1, n + 1)]
    if len(dq) == 1:
        crit = []
    elif len(dq) == 2:
        crit = [-dq[0] / dq[1]] if dq[1] != 0.0 else []
    else:
        crit = _quad_roots(dq[2], dq[1], dq[0])
    pts = sorted(c for c in crit if 0.0 < c < hi_all)
    lo, flo = 0.0, q[0]
    for hi in pts + [hi_all]:
        fhi = _horner(q, hi)
        if fhi <= 0.0:
            return _refine(q, lo, hi, flo, fhi)
        lo, flo = hi, fhi
    return None


def _refine(q: list[float], lo: float, hi: float, flo: float, fhi: float) -> float:
    """Root of the monotone q in [lo, hi] with q(lo) > 0 >= q(hi): Illinois + bisection."""
    a, b, fa, fb = lo, hi, flo, fhi
    side = 0
    for _ in range(200):
        if fb == 0.0:
            return b
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc = _horner(q, c)
        if fc > 0.0:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        if abs(b - a) <= BISECTION_RTOL * max(1.0, abs(b)):
            break
    return b


def first_positive_root_exact(p: list[Any], *, bound: Any = None, bits: int = 200) -> Any:
    """Certified smallest positive root of a rational polynomial, as an fmpq within 2^-bits.

    Roots are isolated with :meth:`flint.fmpz_poly.complex_roots` (certified balls; real roots
    are returned as real balls).  The root is irrational in general, so the returned rational
    is the ball's midpoint, refined until the radius is below 2^-bits; the caller records that
    the time is certified to that precision, not exact.
    """
    import flint

    q = _strip_low(list(p))
    if q is None or len(q) == 1:
        return None
    den = 1
    for c in q:
        den = den * int(flint.fmpq(c).q) // math.gcd(den, int(flint.fmpq(c).q))
    ints = [int(flint.fmpq(c) * den) for c in q]
    poly = flint.fmpz_poly(ints)
    if q[0] < 0:
        return flint.fmpq(0)
    best = None
    old = flint.ctx.prec
    try:
        flint.ctx.prec = bits + 64
        for root, _mult in poly.complex_roots():
            if not root.imag.is_zero():  # flint returns real roots with an exactly zero imaginary part
                continue
            re = root.real
            if not re > 0:  # certified comparison of the ball with 0 (0 is not a root here)
                continue
            man, exp = re.mid().man_exp()
            man, exp = int(man), int(exp)
            val = flint.fmpq(man * 2 ** exp) if exp >= 0 else flint.fmpq(man, 2 ** (-exp))
            if bound is not None and val > bound:
                continue
            if best is None or val < best:
                best = val
    finally:
        flint.ctx.prec = old
    return best
