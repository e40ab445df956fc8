"""Exact re-checks for the formation bounds (bounds-B): states, e, y, cell membership, PD tests.

Exact numbers are the package's exact reals: ``flint.fmpq`` when the desired squared distances
d_k^2 are rational (the common case, including binary floats), otherwise elements of a real
number field (:class:`nnverify.numbers.field.FieldElem`) or, for transcendental data,
:class:`nnverify.numbers.trans.TransReal` — never sympy arithmetic. Interval bounds of
square roots are computed with ``flint.arb`` (rigorous ball arithmetic), never with floats.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import flint
import numpy as np

from nnverify.errors import NotCertified
from nnverify.numbers.exact import fmpq_from_float, is_rational, to_exact, to_fmpq
from nnverify.numbers.sign import exact_sign
from nnverify.numbers.sign import ball

Q = flint.fmpq


def q_vec(x: np.ndarray) -> list[flint.fmpq]:
    """Exact binary values of a float array, flattened."""
    return [fmpq_from_float(float(v)) for v in np.asarray(x, dtype=float).reshape(-1)]


def exact_num(v: Any) -> Any:
    """fmpq for rationals, else the number-field element (or TransReal) of v."""
    if is_rational(v):
        return to_fmpq(v)
    return to_exact(v)


def all_rational(values: Sequence[Any]) -> bool:
    return all(isinstance(v, flint.fmpq) for v in values)


def _zero_like(rational: bool) -> Any:
    return Q(0)


def _conv(v: Any, rational: bool) -> Any:
    return v if rational else exact_num(v)


def error_and_force(n: int, m: int, edges: Sequence[tuple[int, int]], d2: Sequence[Any],
                    x: Sequence[Any]) -> tuple[list[Any], list[list[Any]], list[list[Any]]]:
    """Exact (e, y, z): e_k = ||z_k||^2 - d_k^2 and y = (B ⊗ I) D_z e as N rows of m numbers.

    ``x`` is flat (N*m) exact rationals; ``d2`` exact (fmpq or sympy).
    """
    rational = all_rational(list(d2)) and all_rational(list(x))
    xs = [_conv(v, rational) for v in x]
    zero = _zero_like(rational)
    z: list[list[Any]] = []
    e: list[Any] = []
    for k, (i, j) in enumerate(edges):
        zk = [xs[i * m + a] - xs[j * m + a] for a in range(m)]
        s = zero
        for c in zk:
            s = s + c * c
        z.append(zk)
        e.append(s - _conv(d2[k], rational))
    y = [[zero for _ in range(m)] for _ in range(n)]
    for k, (i, j) in enumerate(edges):
        for a in range(m):
            w = e[k] * z[k][a]
            y[i][a] = y[i][a] + w
            y[j][a] = y[j][a] - w
    return e, y, z


def sq_norm(v: Sequence[Any]) -> Any:
    s = _zero_like(all_rational(list(v)))
    for c in v:
        s = s + c * c
    return s


def sign(v: Any) -> int:
    """Rigorous sign of an exact number (fmpq directly, otherwise nnverify.numbers' exact_sign)."""
    if isinstance(v, flint.fmpq):
        return (v > 0) - (v < 0)

    return exact_sign(v)


def add(a: Any, b: Any) -> Any:
    """a + b exactly (fmpq, or in the number field of the operands)."""
    return exact_num(a) + exact_num(b)


def sub(a: Any, b: Any) -> Any:
    """a - b exactly."""
    return exact_num(a) - exact_num(b)


def mul(a: Any, b: Any) -> Any:
    """a * b exactly."""
    return exact_num(a) * exact_num(b)


def diff_sign(a: Any, b: Any) -> int:
    """Rigorous sign of a - b for exact numbers a, b."""
    return sign(exact_num(a) - exact_num(b))


def strictly_inside_cell(A_exact: Sequence[Sequence[Any]], b_exact: Sequence[Any], eta: Sequence[Any]) -> bool:
    """True iff <a_j, eta> < b_j for every row, i.e. eta in int V_U(0) (exact decision)."""
    for a, b in zip(A_exact, b_exact):
        rational = all_rational(list(a)) and all_rational(list(eta)) and isinstance(b, flint.fmpq)
        s = _zero_like(rational)
        for c, t in zip(a, eta):
            s = s + _conv(c, rational) * _conv(t, rational)
        if sign(_conv(b, rational) - s) <= 0:
            return False
    return True


def positive_definite(A: Sequence[Sequence[flint.fmpq]]) -> bool:
    """Exact test that the symmetric rational matrix A is positive definite (LDL^T pivots > 0)."""
    n = len(A)
    M = [[Q(A[i][j]) for j in range(n)] for i in range(n)]
    for k in range(n):
        p = M[k][k]
        if p <= 0:
            return False
        inv = 1 / p
        for i in range(k + 1, n):
            f = M[i][k] * inv
            if f == 0:
                continue
            row_k = M[k]
            row_i = M[i]
            for j in range(k + 1, n):
                row_i[j] -= f * row_k[j]
    return True


def arb_of(v: Any, prec_digits: int = 60) -> flint.arb:
    """A rigorous ball containing the exact number ``v`` (rational exactly; otherwise
    :func:`nnverify.numbers.ball` at about ``prec_digits`` digits)."""
    if isinstance(v, flint.fmpq):
        return flint.arb(v)
    if isinstance(v, (int, np.integer)):
        return flint.arb(int(v))
    # the one number type's rigorous enclosure (interval arithmetic, not a digit count)
    return ball(v, max(64, int(prec_digits * 3.33) + 16))


def float_down(a: flint.arb) -> float:
    """A float <= every point of the ball a."""
    lo = a.lower()
    f = float(lo.mid())
    while flint.arb(fmpq_from_float(f)) > lo:
        f = math.nextafter(f, -math.inf)
    return f


def float_up(a: flint.arb) -> float:
    """A float >= every point of the ball a."""
    hi = a.upper()
    f = float(hi.mid())
    while flint.arb(fmpq_from_float(f)) < hi:
        f = math.nextafter(f, math.inf)
    return f


def sqrt_down(q: flint.fmpq) -> float:
    """A float <= sqrt(q) (q >= 0 rational), decided exactly."""
    if q <= 0:
        return 0.0
    f = math.sqrt(int(q.p) / int(q.q))
    while fmpq_from_float(f) ** 2 > q:
        f = math.nextafter(f, -math.inf)
    return f


def sqrt_up(q: flint.fmpq) -> float:
    """A float >= sqrt(q) (q >= 0 rational), decided exactly."""
    if q <= 0:
        return 0.0
    f = math.sqrt(int(q.p) / int(q.q))
    while fmpq_from_float(f) ** 2 < q:
        f = math.nextafter(f, math.inf)
    return f


def require(cond: bool, message: str) -> None:
    """Raise NotCertified unless cond (used by the independent checkers)."""
    if not cond:
        raise NotCertified(message)
