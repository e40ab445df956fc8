"""``design_action_set``: p actions of norm R minimising delta / margin, certified exactly.

The float search of :mod:`nnverify.design.optimize` proposes; the known designs of
:mod:`nnverify.design.known` are always among the candidates (so the result is never worse than
the regular polygon, the simplex or the cross-polytope); the winner is snapped to exact numbers
and its delta of (eq:defCv) and (A1) margin are recomputed exactly by :func:`nnverify.delta` and
:func:`nnverify.check_a1` -- the numbers ``nnverify check`` reports -- with both certificates
re-verified by the independent checkers of :mod:`nnverify.certify`.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np

from nnverify.design._types import DesignResult, LowerBound
from nnverify.design.known import (
    ALGEBRAIC_POLYGONS,
    arcs_fill,
    cross_polytope,
    icosahedron,
    polygon,
    simplex,
    snap_rows,
)
from nnverify.design.lower import lower_bound_kept_2d, lower_bound_ratio
from nnverify.design.optimize import float_ratio, greedy_fill, local_search
from nnverify.errors import InvalidInput, NotCertified
from nnverify.geometry.actionset import ActionSet, action_set, load_action_set
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.geometry.voronoi import delta, verify_delta_certificate
from nnverify.numbers.exact import to_sympy
from nnverify.numbers.sign import exact_sign
from nnverify.tolerances import DESIGN_IMPROVE_RTOL, DESIGN_PREFER_EXACT_RTOL, DESIGN_SYMMETRY_ATOL

__all__ = ["certify_design", "design_action_set"]

_PREFER_EXACT = DESIGN_PREFER_EXACT_RTOL  # a known exact design wins over a float one unless that is this much better


def _rational(x: Any, what: str) -> Fraction:
    """A positive rational from an int, a float (the decimal its repr spells) or a string
    ("2.5", "3/2"; SPEC section 1 exact-decimal semantics)."""
    import sympy as sp

    if isinstance(x, bool):
        raise InvalidInput(f"{what} must be a positive rational number, got {x!r}")
    try:
        e = sp.Rational(repr(x) if isinstance(x, float) else str(x).strip())
    except (TypeError, ValueError, SyntaxError):
        raise InvalidInput(f"{what} must be a positive rational number (e.g. 1, 2.5, \"3/2\"), got {x!r}") from None
    if not e > 0:
        raise InvalidInput(f"{what} must be a positive rational number (e.g. 1, 2.5, \"3/2\"), got {x!r}")
    return Fraction(int(e.p), int(e.q))


def _kept(include: Any, m: int, symmetric: bool) -> tuple[list, np.ndarray, ActionSet | None]:
    if include is None:
        return [], np.zeros((0, m)), None
    U = include if isinstance(include, ActionSet) else (
        load_action_set(include) if isinstance(include, str) else action_set(include))
    if U.dimension != m:
        raise InvalidInput(f"{U.label}: kept actions have dimension {U.dimension}, --dimension is {m}")
    ex = U.sympy_points()[1:]
    rows = [list(r) for r in ex]
    P = np.asarray(U.points[1:], dtype=float)
    if symmetric:
        keys = {tuple(to_sympy(c) for c in r) for r in rows}
        for r, f in zip(list(rows), list(P)):
            neg = [-to_sympy(c) for c in r]
            if tuple(neg) not in keys:
                rows.append(neg)
                P = np.vstack([P, -f])
                keys.add(tuple(neg))
    return rows, P.reshape(-1, m), U


def _strings(rows) -> list[list[str]]:
    return [[str(to_sympy(c)) if not isinstance(c, Fraction) else str(c) for c in r] for r in rows]


def certify_design(rows: list, m: int):
    """Exact delta, margin and ratio of U = {0} + rows, both certificates re-verified.

    Returns (ActionSet, A1Result, DeltaResult, ratio^2 exact).  Raises NotCertified when a
    certificate does not re-verify or an exact decision cannot be made.
    """
    import sympy as sp

    U = action_set([["0"] * m] + _strings(rows))
    a1 = check_a1(U)
    if not a1.holds:
        raise NotCertified("the designed set fails (A1) exactly")
    verify_a1(U, a1, raise_on_failure=True)
    d = delta(U, exact=True)
    verify_delta_certificate(U, d.certificate)
    ratio_sq = to_sympy(d.value_sq_exact) / sp.expand(a1.margin_exact**2)
    if not ratio_sq.is_Rational:  # algebraic: exact symbolic simplification only (no numerics)
        ratio_sq = sp.simplify(sp.radsimp(sp.expand(ratio_sq)))
    return U, a1, d, ratio_sq


def _candidates(m, p, R, kept_rows, kept_P, symmetric, seed, starts, iterations, D):
    """(source, exact rows or None, float free rows) for every start, searched and known."""
    Rf = float(R)
    rng = np.random.default_rng(seed)
    n_free = p - len(kept_rows)
    known: list[tuple[str, list | None, np.ndarray]] = []
    if not kept_rows:
        if m == 2 and (not symmetric or p % 2 == 0):
            rows, P = polygon(p, R)
            known.append(("regular-polygon", rows if p in ALGEBRAIC_POLYGONS else None, P))
        if p == m + 1 and m > 2 and not symmetric:
            rows, P = simplex(m, R)
            known.append(("simplex", rows if m <= 4 else None, P))
        if p >= 2 * m and (p % 2 == 0 or not symmetric):
            rows, P = cross_polytope(m, R)
            extra = greedy_fill(P, p - 2 * m, Rf, symmetric=symmetric, rng=rng)
            known.append(("cross-polytope" if p == 2 * m else "cross-polytope+holes",
                          rows if p == 2 * m else None, np.vstack([P, extra])))
        if m + 1 < p and m > 2 and not symmetric:
            _, P = simplex(m, R)
            known.append(("simplex+holes", None, np.vstack([P, greedy_fill(P, p - m - 1, Rf, symmetric=False, rng=rng)])))
    if m == 3 and p == 12 and not kept_rows:  # the icosahedron: the best known covering by 12 caps (centrally symmetric)
        known.append(("icosahedron", None, icosahedron(Rf)))
    if m == 2 and kept_rows and not symmetric and n_free:
        known.append(("kept-arcs", None, arcs_fill(kept_P, p, Rf)))
    h = n_free // 2 if symmetric else n_free
    # no search where a known design is proven optimal (up to its rational snap): the regular
    # polygon in 2-D (arc-length bound), the simplex for p = m + 1 (simplex bound)
    proven = not kept_rows and (m == 2 or (p == m + 1 and m <= 4 and not symmetric))
    inits = [greedy_fill(kept_P, n_free, Rf, symmetric=symmetric, rng=rng)[:h]] if n_free and not proven else []
    for _ in range(starts if n_free and not proven else 0):
        inits.append(rng.normal(size=(h, m)))
    for src, _, P in ([] if proven else known):
        inits.append(_half(P) if symmetric else P)
    out = list(known)
    for V in inits:
        Vb, _ = local_search(kept_P, V, Rf, symmetric=symmetric, iterations=iterations)
        out.append(("optimised", None, np.vstack([Vb, -Vb]) if symmetric else Vb))
    snapped = []
    for src, rows, P in out:
        if rows is not None:
            snapped.append((_ratio_of(kept_P, rows, m), src, kept_rows + rows))
            continue
        if src != "optimised":
            src = f"{src} (rational snap)"
        best = None
        for d in sorted({min(D, 10**k) for k in (2, 4, 6)} | {D}):  # smallest denominator that is as good
            if symmetric:
                half = snap_rows(_half(P), R, d)
                rows = half + [[-c for c in r] for r in half]
            else:
                rows = snap_rows(P, R, d)
            fr = _ratio_of(kept_P, rows, m)
            if best is None or fr < best[0] * (1 - DESIGN_IMPROVE_RTOL):
                best = (fr, src, kept_rows + rows)
        snapped.append(best)
    return snapped


def _half(P: np.ndarray) -> np.ndarray:
    """One row of each pair {v, -v} of a centrally symmetric float set."""
    out: list[np.ndarray] = []
    for v in P:
        if not any(np.allclose(v, -w, atol=DESIGN_SYMMETRY_ATOL) or np.allclose(v, w, atol=DESIGN_SYMMETRY_ATOL) for w in out):
            out.append(v)
    return np.asarray(out)


def _ratio_of(kept_P: np.ndarray, rows: list, m: int) -> float:
    P = np.array([[float(to_sympy(c)) for c in r] for r in rows]).reshape(-1, m)
    return float_ratio(np.vstack([kept_P, P]))


def design_action_set(dimension: int, cardinality: int, *, max_norm: Any = None, include: Any = None,
                      symmetric: bool = False, seed: int = 0, starts: int = 4, iterations: int = 1000,
                      denominator: int = 10**6) -> DesignResult:
    """Choose U = {0, u_1..u_p} in R^m minimising delta / margin, certified exactly.

    delta is delta of (eq:defCv) (max ||x|| over the Voronoi cell V_U(0)) and margin the (A1)
    margin (radius of the largest ball around 0 in conv U).  Designed actions have the norm
    ``max_norm`` = R; then delta / margin = 1 / (2 cos^2 alpha) with alpha the covering radius of
    the directions (:mod:`nnverify.design.lower`), so the design is a covering of the sphere.

    Parameters
    ----------
    dimension : int
        m.
    cardinality : int
        p, the number of nonzero actions, kept ones included.
    max_norm : rational, optional
        R (default 1, or the common norm of the kept actions when they share a rational one).
    include : path, ActionSet or array_like, optional
        Actions that must be kept (existing hardware); their norms must be <= R.
    symmetric : bool
        Central symmetry U = -U (p even; the negatives of kept actions are added and counted).
    seed, starts, iterations : int
        The seeded multi-start search: ``starts`` random starts besides the known designs and
        the greedy one, ``iterations`` gradient steps each (counts, so deterministic).
    denominator : int
        Largest denominator of the stereographic coordinates of snapped actions.

    Returns
    -------
    DesignResult
        ``certified`` is True: the exact delta and margin were re-verified on the returned set
        (a set that does not re-verify is never returned).

    Raises
    ------
    InvalidInput
        Bad dimension, cardinality, norm or kept actions.
    NotCertified
        No candidate could be certified exactly.

    Examples
    --------
    >>> r = design_action_set(2, 4)
    >>> r.ratio_exact, r.optimal
    (1, True)
    """
    import sympy as sp

    lb = lower_bound_ratio(dimension, cardinality)
    m, p = dimension, cardinality
    for name, v in (("seed", seed), ("starts", starts), ("iterations", iterations), ("denominator", denominator)):
        if not isinstance(v, int) or isinstance(v, bool) or v < (1 if name == "denominator" else 0):
            raise InvalidInput(f"{name} must be a non-negative integer, got {v!r}")
    if m == 1 and p != 2:
        raise InvalidInput(f"in dimension 1 only p = 2 actions of one norm exist (+-R), got cardinality {p}")
    if symmetric and p % 2:
        raise InvalidInput(f"--symmetric needs an even cardinality, got {p}")
    kept_rows, kept_P, KU = _kept(include, m, symmetric)
    norms2 = [sp.expand(sum(to_sympy(c) ** 2 for c in r)) for r in kept_rows]
    if max_norm is None:
        common = set(norms2)
        R = Fraction(1)
        if len(common) == 1:
            r0 = sp.sqrt(next(iter(common)))
            if r0.is_Rational:
                R = Fraction(int(r0.p), int(r0.q))
    else:
        R = _rational(max_norm, "--max-norm")
    where = KU.label if KU is not None else "--include"
    if len(kept_rows) > p:
        raise InvalidInput(f"{where}: {len(kept_rows)} kept actions exceed --cardinality {p}")
    R2 = sp.Rational(R.numerator, R.denominator) ** 2
    for j, n2 in enumerate(norms2):
        if exact_sign(n2 - R2) > 0:
            raise InvalidInput(f"{where}: kept action {j + 1} has norm {sp.sqrt(n2)} > --max-norm {R}")
    equal = all(exact_sign(n2 - R2) == 0 for n2 in norms2)
    if equal and m == 2 and kept_rows:
        lb_kept = lower_bound_kept_2d(kept_P, p)
        if lb_kept is not None and lb_kept.value > lb.value:
            lb = lb_kept
    cands = _candidates(m, p, R, kept_rows, kept_P, symmetric, seed, starts, iterations, denominator)
    best = min(c[0] for c in cands)
    order = sorted(cands, key=lambda c: (c[0] > best * (1 + _PREFER_EXACT) or c[1] == "optimised", c[0]))
    notes: list[str] = []
    for fr, src, rows in order:
        if not math.isfinite(fr):
            continue
        try:
            U, a1, d, ratio_sq = certify_design(rows, m)
        except NotCertified as exc:
            notes.append(f"{src}: not certified ({exc}); next candidate")
            continue
        return _result(U, a1, d, ratio_sq, lb if equal else None, src, fr, m, p, R, symmetric,
                       len(kept_rows), seed, starts, iterations, notes, equal)
    raise NotCertified(f"no candidate design for m = {m}, p = {p} could be certified exactly: {notes}")


def _result(U, a1, d, ratio_sq, lb: LowerBound | None, src, fr, m, p, R, symmetric, kept, seed, starts,
            iterations, notes, equal) -> DesignResult:
    import sympy as sp

    ratio_exact = sp.sqrt(ratio_sq)
    optimal = lb is not None and lb.exact is not None and exact_sign(
        sp.expand(ratio_sq - to_sympy(lb.exact) ** 2)) == 0
    if not equal:
        notes.append("kept actions of another norm: the equal-norm lower bound does not apply")
    rows = U.sympy_points()[1:]
    return DesignResult(
        actions=[["0"] * m] + [[str(c) for c in r] for r in rows],
        action_set=U, delta=float(d.value), margin=float(a1.margin), ratio=float(ratio_exact.evalf(30)),
        delta_exact=d.exact, margin_exact=a1.margin_exact, ratio_exact=ratio_exact, certified=True,
        lower_bound=lb, optimal=bool(optimal), source=src, float_ratio=float(fr), seed=seed,
        starts=starts, iterations=iterations, dimension=m, cardinality=p, max_norm=R,
        symmetric=symmetric, kept=kept, notes=notes)
