"""Vertex enumeration of P = {x : <g_j, x> <= h_j} by LP + the polar hull (the "dual" proof).

Private helper of :mod:`nnverify.geometry.polar`, for highly degenerate inputs (e.g. the 12-cube as
conv(Q), whose facets have 2048 points each) where ridge-by-ridge wrapping would visit the whole
face lattice (3^12 faces).  Let A be a set of verified vertices of P (facet normals of
conv(Q)).  Then Lambda = {q : <a, q> <= 1, a in A} contains conv(Q), and its vertices are the
facet normals z of conv(A).  If every such z is one of the q_j, Lambda = conv(Q), hence
conv(A) = P and A is all the vertices.  Otherwise a z outside Q lies outside conv(Q), and the LP
max <z, x> over P yields a vertex of P not in A.  LPs are solved in floats (HiGHS) only to
PROPOSE vertices; each proposal is re-derived and checked exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.tolerances import ACTIVE_RTOL
from nnverify.errors import SolverFailure
from nnverify.geometry.polar_exact import ExactSystem, ExactUnbounded, Facet, HullBuilder, nkey
from nnverify.numbers.backends import make_arith

__all__ = ["dual_enumerate"]


def _lp_vertex(sys: ExactSystem, z: np.ndarray, builder: HullBuilder) -> Facet | None:
    """Vertex of P maximising <z, x>, proposed by HiGHS, verified exactly (None if it fails)."""
    from scipy.optimize import linprog

    res = linprog(-z, A_ub=sys.Gf, b_ub=sys.hf, bounds=[(None, None)] * sys.m, method="highs")
    if res.status != 0:
        return None
    x = res.x
    slack = sys.hf - sys.Gf @ x
    scale = sys.absh + sys.absG @ np.abs(x)
    T = np.flatnonzero(slack <= ACTIVE_RTOL * scale)
    if T.size < sys.m:
        return None
    # m candidate rows, likely independent: QR with column pivoting of G_T^T
    from scipy.linalg import qr

    _, _, piv = qr(sys.Gf[T].T, pivoting=True, mode="economic")
    pick = [int(T[p]) for p in piv[: sys.m]]
    a = sys.normal_through(pick)
    if a is None:
        return None
    return builder._checked(sys, a)


def dual_enumerate(sys: ExactSystem, *, seeds: list[Facet] | None = None, max_rounds: int = 200) -> dict[str, Any]:
    """All facets of conv(Q) with a dual completeness proof.

    Returns
    -------
    dict with ``facets`` (list of Facet), ``dual`` (list of (j, tight indices into facets)),
    ``dual_faces`` (face data of conv(A) for its non-simplicial facets).

    Raises
    ------
    SolverFailure
        If the LP proposals stop producing new verified vertices before the proof closes.
    """

    m = sys.m
    arith = sys.arith
    builder = HullBuilder(sys)
    found: dict[tuple, Facet] = {}
    order: list[Facet] = []

    def add(F: Facet | None) -> bool:
        if F is None or nkey(F.normal) in found:
            return False
        found[nkey(F.normal)] = F
        order.append(F)
        return True

    for F in seeds or []:
        add(F)
    eye = np.eye(m)
    for d in np.vstack([eye, -eye]):
        add(_lp_vertex(sys, d, builder))
    qindex: dict[tuple, int] = {}
    for j in range(sys.n):
        qindex.setdefault(nkey(sys.q(j)), j)
    for _ in range(max_rounds):
        A = [F.normal for F in order]
        one = arith.convert(1)
        dsys = ExactSystem(A, [one] * len(A), make_arith(arith.kind) if arith.kind == "rational" else arith)
        db = HullBuilder(dsys)
        try:
            dfacets = db.facets(dsys, tuple(range(len(A))))
        except ExactUnbounded as exc:  # 0 not interior to conv(A): look beyond the ray
            w = np.array([arith.to_float(c) for c in exc.direction])
            if not add(_lp_vertex(sys, w, builder)) and not add(_lp_vertex(sys, -w, builder)):
                raise SolverFailure("dual vertex enumeration: no new vertex along an unbounded direction", status="stalled") from None
            continue
        missing = [f for f in dfacets if nkey(f.normal) not in qindex]
        if not missing:
            dual = [(qindex[nkey(f.normal)], f.tight) for f in dfacets]
            return {"facets": order, "dual": dual, "dual_faces": db.faces}
        new = 0
        for f in missing:
            new += add(_lp_vertex(sys, f.normal_f, builder))
        if not new:
            raise SolverFailure("dual vertex enumeration: the LP proposals stopped producing new vertices", status="stalled")
    raise SolverFailure("dual vertex enumeration: too many rounds", status="max_rounds")
