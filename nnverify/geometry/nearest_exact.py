"""Exact kernels of :mod:`nnverify.geometry.nearest`: the minimisers of phi of (phi_eq) in exact arithmetic.

The nearest-neighbor map compares squared distances ``||v - eta||^2``.  Subtracting the common
term ``||eta||^2`` leaves the *score*

.. math:: s(v) = \\|v\\|^2 - 2 \\langle v, \\eta \\rangle ,

which is linear in ``eta``; ``phi(eta)`` is the set of actions with the least score.  Rational
inputs are compared in :class:`flint.fmpq`; algebraic inputs (sympy expressions) through
:func:`exact_sign`, which decides the sign of a real constant rigorously or raises
:class:`~nnverify.errors.NotCertified`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import flint
import numpy as np

from nnverify.errors import NotCertified
from nnverify.numbers.exact import is_rational, to_float, to_fmpq, to_sympy

__all__ = ["exact_minimisers", "exact_sign", "float_candidates"]

# float prefilter: a candidate survives when its float score is within this relative window of
# the float minimum; the window is ~10^10 times the float rounding error of the score, so the
# exact minimisers are always among the survivors (the exact comparison then decides).
_PREFILTER_REL = 1e-6
_PREFILTER_MAX_ABS = 1e100


def exact_sign(expr: Any) -> int:
    """Return the sign (-1, 0, 1) of a real constant, decided rigorously.

    Rationals are decided directly.  Other sympy constants are evaluated with sympy's strict
    evaluation (which raises instead of returning digits it cannot guarantee); a guaranteed
    nonzero value decides the sign.
    Otherwise equality with 0 is decided by ``equals`` / the minimal polynomial (for algebraic
    numbers the minimal polynomial is ``x`` exactly when the number is 0).

    Raises
    ------
    NotCertified
        If the sign cannot be decided (a transcendental constant indistinguishable from 0).
    """
    if is_rational(expr):
        q = to_fmpq(expr)
        return int(q > 0) - int(q < 0)
    import sympy as sp

    e = to_sympy(expr)
    if e.is_Rational:
        return int(bool(e > 0)) - int(bool(e < 0))
    v = _strict_eval(e, 600)
    if v is not None and v != 0:
        return 1 if v > 0 else -1
    if e.equals(0) is True:
        return 0
    try:
        x = sp.Symbol("x")
        mp = sp.Poly(sp.minimal_polynomial(e, x), x)
    except (NotImplementedError, ValueError, TypeError, sp.polys.polyerrors.PolynomialError,
            sp.polys.polyerrors.NotAlgebraic):
        mp = None
    if mp is not None:
        if mp.degree() == 1 and mp.eval(0) == 0:
            return 0
        v = _strict_eval(e, 20000)  # algebraic and nonzero: enough digits separate it from 0
        if v is not None and v != 0:
            return 1 if v > 0 else -1
    raise NotCertified(f"cannot decide the sign of {e} exactly (indistinguishable from 0 numerically, not provably 0)")


def _strict_eval(e: Any, maxn: int):
    """sympy value with a guaranteed 30 correct digits, or None when precision runs out."""
    from sympy.core.evalf import PrecisionExhausted

    try:
        v = e.evalf(30, strict=True, maxn=maxn)
    except PrecisionExhausted:
        return None
    return v if v.is_Number else None


def float_candidates(points: np.ndarray, eta: np.ndarray) -> np.ndarray | None:
    """Indices whose float score is within a generous window of the float minimum.

    Returns None when the floats cannot be trusted (huge magnitudes), meaning "all points".
    """
    scale = float(np.max(np.abs(points))) if points.size else 0.0
    escale = float(np.max(np.abs(eta))) if eta.size else 0.0
    if not (math.isfinite(scale) and math.isfinite(escale)) or max(scale, escale) > _PREFILTER_MAX_ABS:
        return None
    nv = np.einsum("ij,ij->i", points, points)
    s = nv - 2.0 * (points @ eta)
    window = _PREFILTER_REL * (1.0 + float(eta @ eta) + float(nv.max()))
    return np.flatnonzero(s <= s.min() + window)


def exact_minimisers(exact_points: Sequence[Sequence[Any]], eta: Sequence[Any], *, rational: bool,
                     candidates: np.ndarray | None) -> tuple[int, ...]:
    """All indices k (sorted) minimising ``||u_k||^2 - 2 <u_k, eta>`` exactly.

    Parameters
    ----------
    exact_points
        Rows u_k of the action set (fmpq or sympy).
    eta
        The query, exact numbers.
    rational
        True when every entry of both is rational (fmpq fast path).
    candidates
        Rows to compare (a superset of the minimisers), or None for all.
    """
    idx = range(len(exact_points)) if candidates is None else [int(k) for k in candidates]
    if rational:
        q = [to_fmpq(c) for c in eta]
        best: flint.fmpq | None = None
        winners: list[int] = []
        for k in idx:
            row = exact_points[k]
            s = flint.fmpq(0)
            for c, e in zip(row, q):
                s += c * (c - 2 * e)
            if best is None or s < best:
                best, winners = s, [k]
            elif s == best:
                winners.append(k)
        return tuple(sorted(winners))
    import sympy as sp

    q = [to_sympy(c) for c in eta]
    scores = []
    for k in idx:
        row = [to_sympy(c) for c in exact_points[k]]
        scores.append((k, sp.expand(sum(c * (c - 2 * e) for c, e in zip(row, q)))))
    # order by a float estimate, then settle the leading group exactly
    scores.sort(key=lambda ks: to_float(ks[1]))
    best_k, best_s = scores[0]
    winners = [best_k]
    for k, s in scores[1:]:
        sg = exact_sign(s - best_s)
        if sg < 0:
            best_k, best_s, winners = k, s, [k]
        elif sg == 0:
            winners.append(k)
    # the running best only decreases, so no score seen before the last reset equals it
    return tuple(sorted(winners))
