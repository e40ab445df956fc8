"""Result types of :mod:`nnverify.geometry` (its bottom): the Voronoi cell, delta, (A1).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any
import numpy as np
from nnverify.errors import InvalidInput
from nnverify.numbers.surd import DeferredField



class UnboundedCell(InvalidInput):
    """V_U(0) is unbounded because (A1) fails; the message starts with "(A1) fails: "."""


@dataclass(frozen=True)
class CellHRep:
    """Irredundant H-representation {x : A x <= b} of V_U(0).

    Attributes
    ----------
    A : ndarray (k, m)
        Rows u_j of the actions whose constraint is a facet of V_U(0).
    b : ndarray (k,)
        ||u_j||^2 / 2.
    action_indices : tuple of int
        The rows j of ``U.points`` used, sorted.
    A_exact, b_exact : tuple or None
        Exact versions (exact path only).
    """

    A: np.ndarray
    b: np.ndarray
    action_indices: tuple[int, ...]
    A_exact: tuple | None = None
    b_exact: tuple | None = None


@dataclass(frozen=True)
class PolarMax:
    """What every maximum of ||x|| over a polar polytope reports (the base of :class:`DeltaResult`,
    :class:`nnverify.geometry.polar.PolarMaxResult` and the engine's ``CoreResult``).

    P = {x : <q_j, x> <= 1} (the Voronoi cell V_U(0) with q_j = 2 u_j / ||u_j||^2); its vertices
    are the facet normals of conv(Q). The subclasses document the fields for their setting.
    """

    value: float
    value_sq_exact: Any
    argmax: np.ndarray
    argmax_exact: tuple | None
    vertices: np.ndarray
    vertices_exact: tuple | None
    facets: tuple[tuple[int, ...], ...]
    certificate: Any
    method: str
    float_agrees: bool | None
    numeric_decisions: bool

    def shared(self) -> dict[str, Any]:
        """The fields of :class:`PolarMax` as keyword arguments (to build a subclass from another)."""
        return {f.name: getattr(self, f.name) for f in fields(PolarMax)}


@dataclass(frozen=True)
class DeltaResult(PolarMax):
    """delta of (eq:bndVoronoi)/(eq:defCv): max ||x|| over V_U(0).

    Attributes
    ----------
    value : float
    exact : sympy expression or None
        Closed form, sqrt of ``value_sq_exact`` (exact path).
    value_sq_exact : fmpq or sympy expression or None
    argmax : ndarray (m,)
        A vertex of V_U(0) at distance delta from 0.
    argmax_exact : tuple or None
    vertices : ndarray (F, m)
        All vertices of V_U(0) (counter-clockwise when m = 2).
    vertices_exact : sequence or None
        Exact vertices (a lazily evaluated sequence on the 2-D fast path; index or iterate it).
    facets : tuple of tuple of int
        For each vertex, the actions (rows of ``U.points``) whose constraint is tight there.
    action_indices : tuple of int
        Actions whose constraint is a facet of V_U(0) (irredundant H-representation).
    certificate : PolarCertificate or None
        Re-verify with :func:`nnverify.certify.delta.verify_delta_certificate`.
    method : str
    float_agrees : bool or None
        Exact path: whether the float hull proposed exactly the right facets.
    numeric_decisions : bool
        True if a non-algebraic constant's sign was decided numerically (then the
        certificate is flagged likewise).
    """

    exact: Any = DeferredField()  # a sympy expression, built on first access (numbers/surd.py)
    action_indices: tuple[int, ...]


@dataclass(frozen=True)
class A1Certificate:
    """Exact evidence for the (A1) verdict (rows index ``U.points``).

    Attributes
    ----------
    holds : bool
    arithmetic : {"rational", "algebraic"}
        Field of the exact numbers below ("rational" also for float sets, read exactly).
    spanning_subset : tuple of int
        V (when (A1) holds), rows of ``U.points``; empty otherwise.
    weights : tuple
        lambda_v > 0 for v in V, summing to 1, with sum lambda_v v = 0 (exact).
    minimality : tuple of (int, tuple)
        For every v in V a direction c_v != 0 with <c_v, w> <= 0 for all w in V minus v.
    direction : tuple or None
        When (A1) fails: exact c != 0 with <c, u> <= 0 for every u in U.
    method : str
        How the exact verdict was reached ("float-guided", "exact-simplex", "rank").
    """

    holds: bool
    arithmetic: str
    spanning_subset: tuple[int, ...]
    weights: tuple[Any, ...]
    minimality: tuple[tuple[int, tuple[Any, ...]], ...]
    direction: tuple[Any, ...] | None
    method: str


@dataclass(frozen=True)
class A1Result:
    """Outcome of :func:`check_a1`.

    Attributes
    ----------
    holds : bool
        Whether (A1) holds: 0 in int conv(U).
    margin : float
        Radius of the largest ball around 0 inside conv(U); 0.0 when (A1) fails; NaN when it
        holds but was not computed (``margin=False``).
    margin_exact : sympy expression or None
        The margin exactly (exact path), e.g. ``1/2`` for the paper's triangle set.
    spanning_subset : tuple of int or None
        Rows of ``U.points`` of an inclusion-minimal V with 0 in int conv(V) (when it holds).
    spanning_subset_input : tuple of int or None
        The same points as positions in the caller's input list (first occurrence).
    separating_direction : numpy.ndarray or None
        When (A1) fails: a float unit vector c with <c, u> <= 0 for every u in U.
    separating_direction_exact : tuple or None
        The exact (unnormalised) c the float one was derived from.
    certificate : A1Certificate or None
        Exact evidence (None on the float path ``exact=False``).
    exact : bool
        Whether the verdict was decided exactly.
    solver : str
        LP solver used for the float proposals.
    margin_certificate : object or None
        Core-B's polar-hull certificate for the margin (exact path).
    timings : dict
        Seconds spent in "lp", "exact", "margin".
    """

    holds: bool
    margin: float
    margin_exact: Any = DeferredField()  # a sympy expression, built on first access (numbers/surd.py)
    spanning_subset: tuple[int, ...] | None
    spanning_subset_input: tuple[int, ...] | None
    separating_direction: np.ndarray | None
    separating_direction_exact: tuple[Any, ...] | None
    certificate: A1Certificate | None
    exact: bool
    solver: str
    margin_certificate: Any = None
    timings: dict = field(default_factory=dict)
