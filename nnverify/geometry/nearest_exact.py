"""Exact kernels of :mod:`nnverify.geometry.nearest`: the minimisers of phi of (phi_eq) in exact arithmetic.

The nearest-neighbor map compares squared distances ``||v - eta||^2``.  Subtracting the common
term ``||eta||^2`` leaves the *score*

.. math:: s(v) = \\|v\\|^2 - 2 \\langle v, \\eta \\rangle ,

which is linear in ``eta``; ``phi(eta)`` is the set of actions with the least score.  Rational
inputs are compared in :class:`flint.fmpq`; algebraic inputs as elements of a real number field
(:mod:`nnverify.numbers.field`: exact zero test, sign by ball evaluation) through
:func:`exact_sign`, which raises :class:`~nnverify.errors.Undecided` only for a transcendental
tie it cannot settle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import flint
import numpy as np

from nnverify.tolerances import NEAREST_PREFILTER_MAX_ABS, NEAREST_PREFILTER_RTOL
from nnverify.numbers.exact import to_exact, to_float, to_fmpq
from nnverify.numbers.sign import exact_sign

__all__ = ["exact_minimisers", "exact_sign", "float_candidates"]

# float prefilter: a candidate survives when its float score is within this relative window of
# the float minimum; the window is ~10^10 times the float rounding error of the score, so the
# exact minimisers are always among the survivors (the exact comparison then decides).
_PREFILTER_REL = NEAREST_PREFILTER_RTOL
_PREFILTER_MAX_ABS = NEAREST_PREFILTER_MAX_ABS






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
    q = [to_exact(c) for c in eta]
    scores = []
    for k in idx:
        row = [to_exact(c) for c in exact_points[k]]
        s: Any = flint.fmpq(0)
        for c, e in zip(row, q):
            s = s + c * (c - 2 * e)
        scores.append((k, s))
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
