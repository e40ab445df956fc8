"""Certificates for delta (issue 2, point 6) and their independent exact verifier.

See :func:`verify_polar_certificate` for the argument.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["PolarCertificate", "verify_delta_certificate", "verify_polar_certificate"]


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
    """

    form: str
    dimension: int
    facets: tuple
    faces: dict
    argmax: int
    value_sq: Any
    arithmetic: str
    numeric_decisions: bool = False
