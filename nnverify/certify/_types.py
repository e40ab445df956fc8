"""The certificates of delta (the bottom of :mod:`nnverify.certify`): plain data, no checking.

The constructions in :mod:`nnverify.geometry` build them; :mod:`nnverify.certify.delta` and
:mod:`nnverify.certify.polygon` re-check them without sharing any code with the constructions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["PolarCertificate", "PolygonCertificate"]


@dataclass(frozen=True)
class PolygonCertificate:
    """2-D certificate: the vertices of conv(Q) in counter-clockwise order.

    Attributes
    ----------
    form : {"voronoi", "points"}
        As in :class:`PolarCertificate`.
    hull : tuple of int
        Rows j whose q_j are the vertices of conv(Q), counter-clockwise.
    argmax : int
        Edge (hull[argmax], hull[argmax + 1]) whose normal has the largest norm.
    value_sq : fmpq
        delta^2 (the squared norm of that normal).
    """

    form: str
    hull: tuple
    argmax: int
    value_sq: Any
    arithmetic: str = "rational"
    numeric_decisions: bool = False  # always False: every decision is exact (kept for symmetry)
    dimension: int = 2


@dataclass(frozen=True)
class PolarCertificate:
    """Claimed complete facet list of conv(Q) (Q = {q_j}), proving max ||x|| over its polar.

    Attributes
    ----------
    form : {"voronoi", "points"}
        "voronoi": rows j of ``U.points`` with q_j = 2 u_j / ||u_j||^2 (P = V_U(0));
        "points": rows j of the point array Q itself (P = {x : <q_j, x> <= 1}).
    dimension : int
        m.
    facets : tuple of (normal, tight)
        Exact facet normal a_F (facet {q : <a_F, q> = 1}) and its tight set
        T_F = {j : <a_F, q_j> = 1}, sorted.
    faces : dict
        For every non-simplicial face (key: its sorted point set) met while listing ridges,
        its facets in the face's local coordinates: (local normal, tight point set).
    argmax : int
        Index into ``facets`` of a normal of largest norm.
    value_sq : fmpq or sympy expression
        ||a_argmax||^2 = delta^2.
    arithmetic : {"rational", "algebraic"}
    numeric_decisions : bool
        True if the construction decided a sign of a non-algebraic constant numerically.
    dual : tuple of (j, tight) or None
        Optional completeness proof through the polar: the facets of conv(A), A the listed
        normals, each given as (j, S): normal q_j, tight set S (indices into ``facets``).
        When present, ridge closure of ``facets`` is not needed (see
        :func:`verify_polar_certificate`).
    dual_faces : dict or None
        Face data of conv(A) for its non-simplicial facets (keys: tuples of facet indices).
    """

    form: str
    dimension: int
    facets: tuple
    faces: dict
    argmax: int
    value_sq: Any
    arithmetic: str
    numeric_decisions: bool = False
    dual: tuple | None = None
    dual_faces: dict | None = None
