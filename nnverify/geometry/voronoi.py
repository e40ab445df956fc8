"""The Voronoi cell V_U(0) of the zero action and its radius delta of (eq:bndVoronoi)/(eq:defCv).

.. math::  V_U(0) = \\{x : \\langle u_j, x\\rangle \\le \\|u_j\\|^2/2,\\ j = 1..p\\}
           = \\{x : \\langle q_j, x\\rangle \\le 1\\},\\quad q_j = 2u_j/\\|u_j\\|^2,

bounded iff (A1) holds (0 in int conv(U)).  Its vertices are the facet normals of conv(Q)
(:mod:`nnverify.geometry.polar`), and delta = max ||x|| over V_U(0) is the largest of them.
"""

from __future__ import annotations

from typing import Any

import flint
import numpy as np

import nnverify.geometry.ppl as _ppl
from nnverify.certify.delta import verify_delta_certificate as _verify_cell_certificate
from nnverify.errors import InvalidInput
from nnverify.geometry._types import CellHRep, DeltaResult, UnboundedCell
from nnverify.geometry.actionset import ActionSet, action_set
from nnverify.geometry.polar import _closed_form
from nnverify.geometry.polar_core import LazyRows, solve_exact, solve_float
from nnverify.numbers.exact import fmpq_from_float
from nnverify.numbers.field import FieldElem
from nnverify.numbers.linalg import fused_dot
from nnverify.tolerances import resolve

__all__ = [
    "CellHRep",
    "DeltaResult",
    "UnboundedCell",
    "cell_halfspaces",
    "cell_vertices",
    "delta",
    "verify_delta_certificate",
]








def _as_set(U: Any):

    if isinstance(U, ActionSet):
        return U
    return action_set(U)


def _solve(U: Any, exact: bool, certify: bool, atol: float | None):

    if not isinstance(exact, bool):
        raise InvalidInput(f"exact must be True or False, got {exact!r}")
    U = _as_set(U)
    where = U.label
    if U.size < 2:
        raise UnboundedCell(f"{where}: (A1) fails: U = {{0}}, so V_U(0) is all of R^{U.dimension}")
    idx = list(range(1, U.size))
    if exact:
        key = ("voronoi", bool(certify))
        hit = U.memo(key) or (U.memo(("voronoi", True)) if not certify else None)
        if hit is not None:
            return U, hit, _closed_form(hit.value_sq_exact)

        P = U.points[1:]
        n = P.shape[0]
        if U.arithmetic == "algebraic" and all(type(c) in (flint.fmpq, FieldElem) for r in U.exact_points for c in r):
            # one number field: rows and ||u||^2/2 (reduced once) computed lazily, like rationals;
            # the float images are U.points (within 0.504 ulp of the field elements, see
            # FieldElem.__float__) and 1/2 ||u_f||^2 (within ~2 ulps), inside the filters' bounds
            ex = U.exact_points
            G = LazyRows(n, lambda j: tuple(ex[j + 1]))
            h = LazyRows(n, lambda j: fused_dot(G[j], G[j]) / 2)
            hf = 0.5 * np.einsum("ij,ij->i", P, P)
            core = solve_exact(G, h, idx, kind="algebraic", form="voronoi", certify=certify, where=where,
                               Gf=P, hf=hf)
        elif U.arithmetic == "algebraic":  # transcendental coordinates (TransReal): eager rows
            rows = U.field_points()
            G = [tuple(r) for r in rows[1:]]
            h = [sum((c * c for c in r), 0 * r[0]) / 2 for r in G]
            core = solve_exact(G, h, idx, kind="algebraic", form="voronoi", certify=certify, where=where)
        else:
            kind = "rational"
            ints = None
            if U.exact_points is not None:
                ex = U.exact_points
                G = LazyRows(n, lambda j: tuple(ex[j + 1]))
                if _ppl.within_budget(n, U.dimension) and U.dimension > 2:
                    ints = _ppl.voronoi_ints(ex[1:], U.dimension)
            else:

                G = LazyRows(n, lambda j: tuple(fmpq_from_float(float(c)) for c in P[j]))
            h = LazyRows(n, lambda j: sum((c * c for c in G[j]), flint.fmpq(0)) / 2)
            hf = 0.5 * np.einsum("ij,ij->i", P, P)
            core = solve_exact(G, h, idx, kind=kind, form="voronoi", certify=certify, where=where, Gf=P, hf=hf,
                               ints=ints)
        U.memo(key, lambda: core)
        return U, core, _closed_form(core.value_sq_exact)
    tol = resolve(atol, "geometry_atol")
    P = U.points[1:]
    core = solve_float(P, 0.5 * np.einsum("ij,ij->i", P, P), np.arange(1, U.size), atol=tol, where=where)
    return U, core, None


def delta(U: Any, *, exact: bool = False, certify: bool = True, atol: float | None = None) -> DeltaResult:
    """delta of (eq:bndVoronoi)/(eq:defCv): the largest ||x|| over the Voronoi cell V_U(0).

    Parameters
    ----------
    U : ActionSet or array_like (n, m)
        The action set (zero action included).
    exact : bool
        True: exact arithmetic (rational via flint, algebraic via sympy); the answer does not
        depend on float luck (the float hull only guides, everything is re-derived exactly and
        completed by exact gift-wrapping).  False: float geometry.
    certify : bool
        Exact path: attach a :class:`nnverify.certify.delta.PolarCertificate`.
    atol : float, optional
        Float path only: ``geometry_atol`` by default.

    Returns
    -------
    DeltaResult

    Raises
    ------
    UnboundedCell
        (A1) fails (V_U(0) is unbounded).
    InvalidInput
        Malformed U.

    Examples
    --------
    >>> delta([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], exact=True).exact
    sqrt(2)/2
    """
    U, core, closed = _solve(U, exact, certify, atol)
    return DeltaResult(**core.shared(), exact=closed, action_indices=core.active)


def cell_vertices(U: Any, *, exact: bool = False, atol: float | None = None):
    """Vertices of V_U(0) (counter-clockwise when m = 2).

    Returns
    -------
    ndarray (F, m) when ``exact`` is False; a tuple of exact tuples when ``exact`` is True.

    Raises
    ------
    UnboundedCell
        (A1) fails.
    """
    _, core, _ = _solve(U, exact, False, atol)
    return tuple(core.vertices_exact) if exact else core.vertices


def cell_halfspaces(U: Any, *, exact: bool = False, atol: float | None = None) -> CellHRep:
    """Irredundant H-representation of V_U(0): only the u_j whose constraint is a facet.

    Returns
    -------
    CellHRep
        ``A x <= b`` with rows u_j, b_j = ||u_j||^2 / 2 (exact versions when ``exact``).

    Raises
    ------
    UnboundedCell
        (A1) fails.
    """
    U, core, _ = _solve(U, exact, False, atol)
    rows = list(core.active)
    A = U.points[rows]
    b = 0.5 * np.einsum("ij,ij->i", A, A)
    if not exact:
        return CellHRep(A, b, tuple(rows))
    ex = U.field_points() if U.arithmetic == "algebraic" else U.exact_rational_points()
    Ae = tuple(tuple(ex[j]) for j in rows)
    be = tuple(sum((c * c for c in r), 0 * r[0]) / 2 for r in Ae)
    return CellHRep(A, b, tuple(rows), Ae, be)


def verify_delta_certificate(U: Any, certificate: Any):
    """Re-verify a delta certificate of V_U(0) with the independent checker.

    The convenience form of :func:`nnverify.certify.delta.verify_delta_certificate`: ``U`` may
    be rows as well as an :class:`~nnverify.geometry.actionset.ActionSet` (the rows are turned
    into the set first, with the same row order the certificate refers to).

    Parameters
    ----------
    U : ActionSet or array_like
    certificate : PolarCertificate or PolygonCertificate
        From ``delta(U, exact=True).certificate``.

    Returns
    -------
    fmpq or sympy expression
        delta^2 of (eq:defCv), exactly.

    Raises
    ------
    NotCertified
        If the certificate does not prove delta.

    Examples
    --------
    >>> U = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
    >>> verify_delta_certificate(U, delta(U, exact=True).certificate)
    1/2
    """
    return _verify_cell_certificate(_as_set(U), certificate)
