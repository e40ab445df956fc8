"""Shared driver behind :func:`nnverify.geometry.polar.max_norm_polar` and :func:`nnverify.geometry.voronoi.delta`.

Works on a constraint system ``<g_j, x> <= h_j`` (h_j > 0), i.e. the polar of
Q = {g_j / h_j}; rows are given with their indices in the caller's numbering.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import nnverify.geometry.ppl as _ppl
import nnverify.geometry.ppl_faces as _ppl_faces
from nnverify.certify._rows import FacetList, RationalRows
from nnverify.certify.delta import PolarCertificate, PolygonCertificate
from nnverify.geometry._types import PolarMax, UnboundedCell
from nnverify.geometry.polar_2d import argmax_edge, edge_normal, exact_polygon
from nnverify.geometry.polar_exact import (
    ExactSystem,
    ExactUnbounded,
    argmax_norm,
    exact_hull,
)
from nnverify.geometry.polar_float import (
    FloatQhullError,
    FloatUnbounded,
    LazyFacets,
    float_hull,
    hull2d,
)
from nnverify.numbers.backends import make_arith
from nnverify.numbers.exact import fmpq_from_float

__all__ = ["CoreResult", "LazyRows", "solve_exact", "solve_float"]


@dataclass(frozen=True)
class CoreResult(PolarMax):
    """The engine's answer: :class:`PolarMax` plus the argmax's position and the active rows."""

    argmax_index: int
    active: tuple[int, ...]


def solve_float(Gf: np.ndarray, hf: np.ndarray, index: Sequence[int], *, atol: float, where: str) -> CoreResult:
    """Float path: hull of Q = G/h (Qhull, or the monotone chain in 2-D)."""

    Q = Gf / hf[:, None]
    try:
        fh = float_hull(Q, atol=atol)
    except FloatUnbounded as exc:
        raise _unbounded(where, str(exc)) from None
    except FloatQhullError as exc:
        # Qhull failed (flat initial simplex, precision error): decide the float data exactly,
        # taking every float as its exact binary value

        n = Gf.shape[0]
        G = LazyRows(n, lambda j: tuple(fmpq_from_float(float(c)) for c in Gf[j]))
        h = LazyRows(n, lambda j: fmpq_from_float(float(hf[j])))
        core = solve_exact(G, h, index, kind="rational", form="float", certify=False, where=where, Gf=Gf, hf=hf)
        from dataclasses import replace

        return replace(core, value_sq_exact=None, argmax_exact=None, vertices_exact=None,
                       method=f"float data decided in exact arithmetic after Qhull failed ({exc}); " + core.method)
    V = fh.normals
    nrm = np.einsum("ij,ij->i", V, V)
    k = int(np.argmax(nrm))
    idx = index if isinstance(index, np.ndarray) else np.asarray(index, dtype=np.intp)
    facets = LazyFacets(fh, idx)
    active = tuple(np.sort(idx[np.asarray(fh.hull_vertices, dtype=np.intp)]).tolist())
    return CoreResult(
        value=float(np.sqrt(nrm[k])),
        value_sq_exact=None,
        argmax=V[k].copy(),
        argmax_exact=None,
        argmax_index=k,
        vertices=V,
        vertices_exact=None,
        facets=facets,
        active=active,
        certificate=None,
        method=fh.method,
        float_agrees=None,
        numeric_decisions=False,
    )


def _unbounded(where: str, msg: str):

    if not msg.startswith("(A1) fails"):
        msg = "(A1) fails: " + msg
    return UnboundedCell(f"{where}: {msg}")


def solve_exact(
    G: Sequence[Sequence[Any]],
    h: Sequence[Any],
    index: Sequence[int],
    *,
    kind: str,
    form: str,
    certify: bool,
    where: str,
    Gf: np.ndarray | None = None,
    hf: np.ndarray | None = None,
    ints: tuple | None = None,
) -> CoreResult:
    """Exact path: float-guided facets, exact verification, exact gift-wrapping closure.

    ``G``, ``h`` hold numbers of the back-end's type (fmpq for "rational", sympy otherwise)
    and may be lazy sequences (see :class:`LazyRows`); ``ints``: the rational system as
    primitive integer rows, when the caller has them (handed to PPL).
    """

    arith = make_arith(kind)
    if len(G) == 0:
        raise _unbounded(where, "(A1) fails: there is no non-zero point, the cell is all of R^m")
    m = len(G[0])
    sys = ExactSystem(G, h, arith, Gf=Gf, hf=hf) if (m == 2 or kind != "rational") else None
    if m == 2:  # exact predicates work for rationals and field elements alike
        res2 = _solve_polygon(sys, index, form=form, certify=certify)
        if res2 is not None:
            return res2
    if kind == "rational" and _ppl.within_budget(len(G), m):
        # rational data: PPL's double description proposes, the certificate checker proves
        try:
            return _solve_ppl(G, h, index, form=form, certify=certify, where=where, ints=ints)
        except _ppl.PplBudget:
            pass  # beyond PPL's count budget (faces): the exact gift-wrapping below decides
    if sys is None:
        sys = ExactSystem(G, h, arith, Gf=Gf, hf=hf)
    try:
        res = exact_hull(sys)
    except ExactUnbounded as exc:
        raise _unbounded(where, str(exc)) from None
    facets = res.facets
    if m == 2:
        facets = _ccw(facets, arith)
    k, vsq, _ = argmax_norm(facets, arith)
    idx = list(index)
    V = np.array([f.normal_f for f in facets])
    facet_sets = tuple(tuple(idx[j] for j in f.tight) for f in facets)
    active = _active(facets, arith, m)
    cert = None
    if certify:

        faces = {
            tuple(idx[t] for t in key): tuple((nrm, tuple(idx[t] for t in tg)) for nrm, tg in val)
            for key, val in res.faces.items()
        }
        cert = PolarCertificate(
            form=form,
            dimension=m,
            facets=tuple((f.normal, tuple(idx[t] for t in f.tight)) for f in facets),
            faces=faces,
            argmax=k,
            value_sq=vsq,
            arithmetic=kind,
            numeric_decisions=bool(arith.numeric_decisions),
        )
    float_agrees = res.guide_rejected == 0 and res.wraps == 0
    return CoreResult(
        value=float(np.sqrt(arith.to_float(vsq))),
        value_sq_exact=vsq,
        argmax=V[k].copy(),
        argmax_exact=facets[k].normal,
        argmax_index=k,
        vertices=V,
        vertices_exact=tuple(f.normal for f in facets),
        facets=facet_sets,
        active=tuple(sorted(idx[j] for j in active)),
        certificate=cert,
        method=f"exact ({res.guide_used} facets from the float hull, {res.guide_rejected} rejected, {res.wraps} by exact gift-wrapping)",
        float_agrees=float_agrees,
        numeric_decisions=bool(arith.numeric_decisions),
    )


def _fmpq_float(c) -> float:
    return int(c.p) / int(c.q)


def _solve_ppl(G, h, index, *, form: str, certify: bool, where: str, ints: tuple | None = None) -> CoreResult:
    """Rational path through PPL (:mod:`nnverify.geometry.ppl`): vertices of the polar from the
    double description, the certificate in the cheapest form the checker accepts."""

    idx = list(index)
    res = _ppl.polar(G, h, ints=ints, labels=idx)
    if isinstance(res, tuple):
        ray = np.array([float(c) for c in res[1]])
        ray = ray / (np.linalg.norm(ray) or 1.0)
        raise _unbounded(where, "(A1) fails: 0 is not in the interior of conv(U) (all actions lie in a closed "
                                "half-space through 0), so the cell is unbounded: it contains the ray with direction "
                                f"({', '.join(f'{c:.6g}' for c in ray)}) (exact)")
    m = len(G[0])
    verts, tight, labeled = res.vertices, list(res.tight), list(res.tight_labels)
    if m == 2:  # counter-clockwise by exact angle
        verts = list(verts)
        order = [f.k for f in _ccw([_Tagged(v, k) for k, v in enumerate(verts)], make_arith("rational"))]
        pos = {k: i for i, k in enumerate(order)}
        verts = [verts[k] for k in order]
        tight = [tight[k] for k in order]
        labeled = [labeled[k] for k in order]
        facet_rows = tuple((j, tuple(sorted(pos[k] for k in S))) for j, S in res.facet_rows)
    else:
        facet_rows = res.facet_rows
    F = len(verts)
    V = res.vertices_float if m != 2 else res.vertices_float[order]
    k, vsq = res.argmax, res.value_sq
    if m == 2:
        k = pos[k]
    facet_sets = tuple(labeled)
    cert, how = None, "primal"
    if certify:
        cert, how = _ppl_certificate(G, h, idx, verts, tight, facet_sets, facet_rows, form=form, k=k, vsq=vsq)
    return CoreResult(
        value=float(np.sqrt(_fmpq_float(vsq))),
        value_sq_exact=vsq,
        argmax=V[k].copy(),
        argmax_exact=verts[k],
        argmax_index=k,
        vertices=V,
        vertices_exact=verts if isinstance(verts, RationalRows) else tuple(verts),
        facets=facet_sets,
        active=tuple(sorted(idx[j] for j in res.active)),
        certificate=cert,
        method=f"exact (PPL double description: {F} vertices, {len(res.active)} facets; certificate: {how})",
        float_agrees=None,
        numeric_decisions=False,
    )


class _Tagged:
    __slots__ = ("k", "normal")

    def __init__(self, normal, k) -> None:
        self.normal, self.k = normal, k


def _ppl_certificate(G, h, idx, verts, tight, labeled, facet_rows, *, form: str, k: int, vsq):
    """PolarCertificate from PPL's vertices: primal when conv(Q) is simplicial, else dual when
    conv(vertices) is, else the side whose non-simplicial facets carry fewer points beyond m,
    with the face lists of those facets."""

    m = len(G[0])
    # labels increase with the positions: tight sets stay sorted; PPL's integers kept as such
    facets = FacetList(verts, labeled) if isinstance(verts, RationalRows) else tuple(zip(verts, labeled))
    big = [T for T in tight if len(T) > m]
    dual = dual_faces = None
    faces: dict = {}
    how = "primal, simplicial"
    if big:
        dbig = [S for _, S in facet_rows if len(S) > m]
        if not dbig:
            dual = tuple((idx[j], tuple(S)) for j, S in facet_rows)
            dual_faces = {}
            how = "dual, conv(vertices) simplicial"
        elif sum(len(S) - m for S in dbig) < sum(len(T) - m for T in big):
            # the side with fewer surplus points on its non-simplicial facets: their face
            # lattices are what costs (cdd's project1: 96 primal surplus points, 324 face lists;
            # 552 dual ones, 880 face lists)
            dual = tuple((idx[j], tuple(S)) for j, S in facet_rows)
            dual_faces = _ppl_faces.face_lists(dbig, lambda t: verts[t], m)
            how = f"dual, {len(dual_faces)} face lists"
        else:
            qcache: dict = {}

            def q_of(j):
                q = qcache.get(j)
                if q is None:
                    q = qcache[j] = tuple(c / h[j] for c in G[j])
                return q

            loc = _ppl_faces.face_lists(big, q_of, m)
            faces = {tuple(sorted(idx[t] for t in key)): tuple((b, tuple(sorted(idx[t] for t in S))) for b, S in val)
                     for key, val in loc.items()}
            how = f"primal, {len(faces)} face lists"
    cert = PolarCertificate(
        form=form, dimension=m, facets=facets, faces=faces, argmax=k, value_sq=vsq,
        arithmetic="rational", numeric_decisions=False, dual=dual, dual_faces=dual_faces,
    )
    return cert, how


def _solve_polygon(sys, index, *, form: str, certify: bool) -> CoreResult | None:
    """2-D fast path (rational or algebraic); None when the float polygon does not verify exactly."""

    Q = sys.Gf / sys.hf[:, None]
    if not np.all(np.isfinite(Q)):
        return None
    try:
        hv = hull2d(Q)
    except Exception:  # noqa: BLE001 - no float polygon: the general exact path decides
        return None
    poly = exact_polygon(sys, hv)
    if poly is None:
        return None
    ring = poly["ring"]
    k, vsq, _ = argmax_edge(sys, ring)
    nxt = np.roll(ring, -1)
    ax, ay, bx, by = Q[ring, 0], Q[ring, 1], Q[nxt, 0], Q[nxt, 1]
    det = ax * by - ay * bx
    V = np.empty((ring.shape[0], 2))
    V[:, 0] = (by - ay) / det
    V[:, 1] = (ax - bx) / det
    idx = np.asarray(index, dtype=np.intp)
    ring_l, nxt_l = ring.tolist(), nxt.tolist()
    vex = LazyRows(len(ring_l), lambda i: edge_normal(sys, ring_l[i], nxt_l[i]))
    facet_sets = tuple(tuple(idx[list(t)].tolist()) for t in poly["tight"])
    cert = None
    if certify:

        cert = PolygonCertificate(form=form, hull=tuple(idx[ring].tolist()), argmax=k, value_sq=vsq,
                                  arithmetic=sys.arith.kind)
    return CoreResult(
        value=float(np.sqrt(float(vsq))),
        value_sq_exact=vsq,
        argmax=np.array([float(c) for c in vex[k]]),
        argmax_exact=vex[k],
        argmax_index=k,
        vertices=V,
        vertices_exact=vex,
        facets=facet_sets,
        active=tuple(sorted(idx[ring].tolist())),
        certificate=cert,
        method=f"exact 2-D polygon (float hull verified exactly, {poly['exact_calls']} exact predicate evaluations)",
        float_agrees=True,
        numeric_decisions=False,
    )


def _active(facets, arith, m: int) -> list[int]:
    """Indices j whose q_j is a vertex of conv(Q): the normals of the facets through q_j span R^m."""
    through: dict[int, list[int]] = {}
    for k, f in enumerate(facets):
        for j in f.tight:
            through.setdefault(j, []).append(k)
    out = []
    for j, ks in through.items():
        if len(ks) >= m and arith.rank([facets[k].normal for k in ks]) == m:
            out.append(j)
    return out


def _ccw(facets, arith):
    """Sort 2-D facet normals counter-clockwise by exact angle (starting at angle 0)."""
    zero = arith.convert(0)

    def half(v):
        return 0 if (arith.sign(v[1]) > 0 or (arith.sign(v[1]) == 0 and arith.sign(v[0]) > 0)) else 1

    def cmp(f1, f2):
        a, b = f1.normal, f2.normal
        h1, h2 = half(a), half(b)
        if h1 != h2:
            return h1 - h2
        return -arith.sign(a[0] * b[1] - a[1] * b[0] + zero)

    return sorted(facets, key=functools.cmp_to_key(cmp))


class LazyRows:
    """Read-only sequence whose item j is ``fn(j)``, computed on first access and cached."""

    def __init__(self, n: int, fn) -> None:
        self._n = n
        self._fn = fn
        self._cache: dict[int, Any] = {}

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, j: int):
        v = self._cache.get(j)
        if v is None:
            if not 0 <= j < self._n:
                raise IndexError(j)
            v = self._fn(j)
            self._cache[j] = v
        return v
