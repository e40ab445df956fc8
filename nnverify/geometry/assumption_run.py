"""Driver of :func:`nnverify.geometry.assumption.check_a1`: exact and float paths."""

from __future__ import annotations

import time

import flint
import numpy as np

from nnverify.errors import CertificateRejected, NotCertified
from nnverify.geometry.assumption_cert import (
    certify_holds,
    exact_spanning,
    float_holds,
    float_spanning,
    round_direction,
)
from nnverify.geometry.assumption_exact import (
    ALGEBRAIC,
    RATIONAL,
    null_vector,
    plane_signs_apply,
    positive_combination,
    spans,
)
from nnverify.geometry.assumption_lp import separation_lp
from nnverify.numbers.exact import to_float
from nnverify.geometry.polar import max_norm_polar
from nnverify.geometry._types import UnboundedCell
from nnverify.geometry._types import A1Certificate, A1Result
from nnverify.numbers.exact import fmpq_from_float
from nnverify.numbers.surd import Deferred
import nnverify.geometry.ppl as ppl
import nnverify.geometry.ppl_lp as ppl_lp

__all__ = ["EXACT_ONLY_MAX", "run_exact", "run_float"]

# up to this many nonzero actions the exact simplex decides alone (no float LP)
EXACT_ONLY_MAX = 24


def _input_positions(U, V) -> tuple[int, ...]:
    return tuple(U.input_indices[k][0] for k in V)


def _unit(c) -> np.ndarray:

    v = np.array([to_float(x) for x in c], dtype=float)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        # an extremely small or large exact c: rescale by its largest entry first
        big = max(abs(x) for x in v) if v.size else 0.0
        if big == 0.0:
            raise NotCertified("the exact separating direction has no usable float image")
        v = v / big
        n = float(np.linalg.norm(v))
    return v / n


def _margin(U, rows, holds: bool, exact: bool):
    """(margin float, margin exact, polar certificate) through core-B's max_norm_polar.  The
    exact margin of rational data is a :class:`~nnverify.numbers.surd.Deferred` (the result
    field builds the sympy expression on first access)."""
    if not holds:
        return 0.0, (Deferred("sqrt", 0) if exact else None), None

    try:
        res = max_norm_polar(rows, exact=exact, where=U.label)
    except UnboundedCell as exc:
        if exact:
            raise CertificateRejected(f"{U.label}: (A1) was certified, but max_norm_polar reports an unbounded polar: {exc}") from None
        return None
    value = 1.0 / res.value
    ex = None
    if exact and isinstance(res.value_sq_exact, flint.fmpq):
        ex = Deferred("inv_sqrt", res.value_sq_exact)
    elif exact and res.exact is not None:
        import sympy as sp

        ex = sp.radsimp(1 / res.exact) if res.exact.is_Pow and res.exact.base.is_Rational else 1 / res.exact
    return value, ex, (res.certificate if exact else res)


def _exact_holds(rows, m, F) -> bool:

    return spans(rows, m, F)


class _ExactRows:
    """Rows u_1..u_p of U as exact numbers, converted on first access (float sets are read as
    their binary values; the conversion of 10^5 rows is otherwise a large share of the time)."""

    def __init__(self, U) -> None:
        self._U = U
        self._n = U.size - 1
        ex = U.exact_points
        self._rows = list(ex[1:]) if ex is not None else [None] * self._n

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, j: int):
        r = self._rows[j]
        if r is None:

            r = self._rows[j] = tuple(fmpq_from_float(float(c)) for c in self._U.points[j + 1])
        return r

    def __iter__(self):
        return (self[j] for j in range(self._n))


# directions whose extreme points form the first candidate subset (fixed, so results are
# reproducible): +-e_k plus 16 m seeded random unit vectors
def _directions(m: int) -> np.ndarray:
    rng = np.random.default_rng(20240607)
    D = rng.normal(size=(16 * m, m))
    return np.vstack([np.eye(m), -np.eye(m), D / np.linalg.norm(D, axis=1)[:, None]])


def _try_extreme_subset(P, S, m, F, *, solver: str):
    """Certify (A1) from the points extreme along a few directions (vertices of conv U).

    Any subset V with 0 in int conv(V) proves (A1) for U, so a small subset of extreme points
    suffices when it works; otherwise None and the caller runs the full LPs.
    """
    if P.shape[0] <= 4 * m + 16 * m:
        return None
    cand = np.unique(np.argmax(P @ _directions(m).T, axis=0))
    if cand.size <= m or not float_holds(P[cand], solver=solver):
        return None
    W = [int(cand[i]) for i in float_spanning(P[cand], solver=solver, greedy_above=EXACT_ONLY_MAX)]
    if len(W) <= EXACT_ONLY_MAX and _exact_holds([S[j] for j in W], m, F):
        W = [W[i] for i in exact_spanning([S[j] for j in W], list(range(len(W))), m, F)]
    return certify_holds(S, W, m, F)


def _run_ppl(U, S, *, solver: str, want_margin: bool, t0: float):
    """Rational (A1) through PPL: the cone {c : <c, u_j> <= 0} is {0} iff (A1) holds (else any
    of its rays separates); a minimal spanning subset from candidates (all points of a small
    set; for a large one, positive dependencies over extreme points, see
    :func:`nnverify.geometry.ppl_lp.spanning_candidates`), reduced greedily with exact cone tests,
    weights by PPL's exact MIP.  None when beyond PPL's budget (the general path decides)."""
    m, n = U.dimension, len(S)
    if n == 0 or not ppl.within_budget(n, m):
        return None
    te = time.perf_counter()
    try:
        rows = list(S)
        cert, method, c, W = None, "PPL", None, None
        if n > EXACT_ONLY_MAX:
            # candidates: extreme points along fixed directions (floats only propose), then at
            # most m exact LPs collect positive dependencies that span R^m: (A1) holds
            P = np.asarray(U.points[1:], dtype=float)
            cand = np.unique(np.argmax(P @ _directions(m).T, axis=0)).tolist()
            W = ppl_lp.spanning_candidates(rows, cand, m)
            method = "float-guided (extreme points) + PPL"
        if W is None:
            c = ppl_lp.cone_direction(rows, m)  # the exact decision over all of U
            if c is None:
                W = list(range(n)) if n <= EXACT_ONLY_MAX else ppl_lp.spanning_candidates(rows, list(range(n)), m)
                if W is None:  # pragma: no cover - cone(U) = R^m, so all of U spans
                    return None
            else:
                method = "PPL"
        if c is None:
            cert = ppl_lp.minimal_spanning(rows, W, m)
            if cert is None:  # pragma: no cover - cone(U) = R^m
                return None
    except ppl.PplBudget:
        return None
    timings = {"exact": time.perf_counter() - te}
    return _finish(U, S, RATIONAL, cert, c, method, want_margin=want_margin, timings=timings, t0=t0, solver=solver)


def run_exact(U, *, solver: str, want_margin: bool, t0: float):

    m = U.dimension
    F = ALGEBRAIC if U.arithmetic == "algebraic" else RATIONAL
    S = _ExactRows(U)
    if F is RATIONAL:
        got = _run_ppl(U, S, solver=solver, want_margin=want_margin, t0=t0)
        if got is not None:
            return got
    P = np.asarray(U.points[1:], dtype=float)
    timings: dict[str, float] = {}
    method = "float-guided"
    c = None
    V = None
    cert = None
    if not S:
        c, method = [F.one()] + [F.zero()] * (m - 1), "rank"
    else:
        c = null_vector(S, m, F)
        if c is not None:
            method = "rank"
    if c is None and S and len(S) <= EXACT_ONLY_MAX:
        # small sets: exact arithmetic alone is fast, and no LP solver (scipy) needs importing
        te = time.perf_counter()
        method = "exact-simplex"
        # S has rank m here (no null vector): in the plane, cross-product signs decide and the
        # simplex runs only for the Farkas vector of a failing set
        holds = spans(S, m, F) if plane_signs_apply(m, F) else positive_combination(S, m, F)[0] == "positive"
        if not holds:
            c = positive_combination(S, m, F)[1]
        else:
            cert = certify_holds(S, exact_spanning(S, list(range(len(S))), m, F), m, F)
        timings["exact"] = time.perf_counter() - te
    elif c is None and S:
        tl = time.perf_counter()
        cert = _try_extreme_subset(P, S, m, F, solver=solver)
        if cert is not None:
            timings["lp"] = time.perf_counter() - tl
            method = "float-guided (extreme points)"
    if c is None and cert is None and S and len(S) > EXACT_ONLY_MAX:
        tl = time.perf_counter()
        lp = separation_lp(P, solver=solver)
        looks_holds = lp.says_holds
        if looks_holds:
            W = float_spanning(P, solver=solver, greedy_above=EXACT_ONLY_MAX)
            timings["lp"] = time.perf_counter() - tl
            te = time.perf_counter()
            if len(W) <= EXACT_ONLY_MAX:  # small: the exact greedy reduction is cheaper than LPs
                Wx = [W[i] for i in exact_spanning([S[j] for j in W], list(range(len(W))), m, F)] \
                    if _exact_holds([S[j] for j in W], m, F) else W
            else:
                Wx = W
            cert = certify_holds(S, Wx, m, F)
        else:
            timings["lp"] = time.perf_counter() - tl
            te = time.perf_counter()
            c = round_direction(lp.c, S, P, m, F)
        if cert is None and c is None:
            # the floats' proposal did not verify: the exact simplex over all of U decides
            method = "exact-simplex"
            status, sol = positive_combination(S, m, F)
            if status == "separated":
                c = sol
            else:
                W = None
                if not looks_holds:
                    try:
                        W = float_spanning(P, solver=solver)
                    except Exception:  # noqa: BLE001 - only a proposal; the exact path follows
                        W = None
                cert = certify_holds(S, W, m, F) if W else None
                if cert is None:
                    cert = certify_holds(S, exact_spanning(S, list(range(len(S))), m, F), m, F)
                if cert is None:  # pragma: no cover - exact_spanning returns a spanning set
                    raise NotCertified(f"{U.label}: exact spanning subset search failed")
        timings["exact"] = time.perf_counter() - te
    return _finish(U, S, F, cert, c, method, want_margin=want_margin, timings=timings, t0=t0, solver=solver)


def _finish(U, S, F, cert, c, method: str, *, want_margin: bool, timings: dict, t0: float, solver: str):
    """The A1Result from an exact spanning certificate ``cert`` or a separating direction ``c``."""
    V = None
    holds = cert is not None
    if holds:
        Vs, lam, mini = cert
        V = tuple(j + 1 for j in Vs)
        certificate = A1Certificate(True, F.name, V, lam, tuple((v + 1, cv) for v, cv in mini), None, method)
    else:
        certificate = A1Certificate(False, F.name, (), (), (), tuple(c), method)
    tm = time.perf_counter()
    if want_margin:
        mg = _margin(U, list(S), holds, exact=True)
        margin, margin_exact, mcert = mg
    else:
        margin, margin_exact, mcert = (float("nan") if holds else 0.0), None, None
    timings["margin"] = time.perf_counter() - tm
    timings["total"] = time.perf_counter() - t0
    return A1Result(
        holds=holds, margin=margin, margin_exact=margin_exact,
        spanning_subset=V if holds else None,
        spanning_subset_input=_input_positions(U, V) if holds else None,
        separating_direction=None if holds else _unit(c),
        separating_direction_exact=None if holds else tuple(c),
        certificate=certificate, exact=True, solver=solver, margin_certificate=mcert, timings=timings,
    )


def run_float(U, *, solver: str, want_margin: bool, atol: float, t0: float):

    m = U.dimension
    P = np.asarray(U.points[1:], dtype=float)
    timings: dict[str, float] = {}
    tl = time.perf_counter()
    c = None
    if P.shape[0] == 0:
        c = np.eye(m)[0]
    elif np.linalg.matrix_rank(P) < m:
        c = np.linalg.svd(P)[2][-1]
    else:
        lp = separation_lp(P, solver=solver)
        if not lp.says_holds:
            c = lp.c / np.linalg.norm(lp.c)
    holds = c is None
    V = tuple(j + 1 for j in float_spanning(P, solver=solver)) if holds else None
    if holds and not float_holds(P[[v - 1 for v in V]], solver=solver):  # pragma: no cover
        raise NotCertified(f"{U.label}: float spanning subset search inconsistent")
    timings["lp"] = time.perf_counter() - tl
    tm = time.perf_counter()
    margin = 0.0
    if holds and want_margin:
        mg = _margin(U, P, True, exact=False)
        scale = float(np.max(np.linalg.norm(P, axis=1)))
        if mg is None or mg[0] <= atol * scale:
            # 0 is (numerically) on the boundary: (A1) fails on the float path; the facet of
            # conv(U) nearest to 0 has normal argmax/|argmax| (<c, u_j> <= margin ~ 0)
            holds, V = False, None
            if mg is not None:
                x = np.asarray(mg[2].argmax, dtype=float)
                c = x / np.linalg.norm(x)
            else:
                c = np.linalg.svd(P)[2][-1]
                c = c if np.max(P @ c) <= -np.min(P @ c) else -c
        else:
            margin = mg[0]
    timings["margin"] = time.perf_counter() - tm
    timings["total"] = time.perf_counter() - t0
    return A1Result(
        holds=holds, margin=margin if holds else 0.0, margin_exact=None,
        spanning_subset=V, spanning_subset_input=_input_positions(U, V) if holds else None,
        separating_direction=None if holds else np.asarray(c, dtype=float),
        separating_direction_exact=None, certificate=None, exact=False, solver=solver, timings=timings,
    )
