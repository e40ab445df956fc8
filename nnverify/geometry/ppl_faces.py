"""Face lists of non-simplicial faces for the delta certificate, computed by PPL (rational data).

A facet of conv(Q) with more than m points needs its own facets (the ridges) listed, in the
checker's local chart: the pivot coordinates K of the differences q_t - q_{T[0]} (the leftmost
independent columns), centred at the centroid of the face's points.  There the face is a
full-dimensional polytope with 0 interior; PPL's double description of its points gives its
facets <b, y> <= 1 and each tight set is decided in exact integers.  Faces met below with more
points than their dimension are listed recursively.  Budgeted by count
(:data:`nnverify.geometry.ppl.PPL_MAX_FACES`).
"""

from __future__ import annotations

from collections.abc import Sequence

import flint
import numpy as np

import nnverify.geometry.ppl as _base
from nnverify.geometry.ppl import PplBudget, _ppl

__all__ = ["face_lists"]

_I62 = 1 << 62


def _chart(T: tuple, q_of) -> tuple[list[int], flint.fmpz_mat, int]:
    """Local chart of conv{q_t : t in T}: pivot columns K and the centred coordinates as an
    integer matrix C over one common denominator D (row t: (q_t[K] - centroid[K]) = C_t / D)."""
    m = len(q_of(T[0]))
    Q = flint.fmpq_mat(len(T), m, [c for t in T for c in q_of(t)])
    Dm = flint.fmpq_mat(len(T) - 1, m, [Q[i, k] - Q[0, k] for i in range(1, len(T)) for k in range(m)])
    R, rk = Dm.rref()
    K = [next(c for c in range(m) if R[i, c] != 0) for i in range(rk)]
    cnt = flint.fmpq(len(T))
    cen = [sum((Q[i, k] for i in range(len(T))), flint.fmpq(0)) / cnt for k in K]
    Y = flint.fmpq_mat(len(T), len(K), [Q[i, k] - c for i in range(len(T)) for k, c in zip(K, cen)])
    C, D = Y.numer_denom()
    return K, C, int(D)


def _local_facets(T: tuple, q_of) -> tuple[int, list]:
    """Facets of the face conv{q_t : t in T} in the checker's local chart: (dimension,
    [(normal b as fmpq tuple, tight point set)])."""
    K, C, D = _chart(T, q_of)
    dim = len(K)
    ent = list(map(int, C.entries()))
    rows = [ent[i * dim:(i + 1) * dim] for i in range(len(T))]
    ppl = _ppl()
    gs = ppl.Generator_System()
    for r in rows:
        gs.insert(ppl.point(ppl.Linear_Expression(r, 0), D))
    cons = []
    for c in ppl.C_Polyhedron(gs).minimized_constraints():
        if not c.is_inequality():
            raise PplBudget("a face's local chart is not full-dimensional")
        c0 = int(c.inhomogeneous_term())
        if c0 <= 0:
            raise PplBudget("the centroid of a face is not interior in its chart")
        cons.append((list(map(int, c.coefficients())), c0))
    if not cons:
        raise PplBudget("a face with no facet")
    # tight: coef . y + c0 = 0 with y = C_t / D, i.e. coef . C_t + c0 D = 0 (integers)
    Cm = np.array(rows, dtype=object)
    Bm = np.array([a for a, _ in cons], dtype=object)
    Z = Bm.dot(Cm.T) + np.array([c0 * D for _, c0 in cons], dtype=object)[:, None]
    out = []
    for (a, c0), z in zip(cons, Z):
        S = tuple(t for t, v in zip(T, z) if v == 0)
        out.append((tuple(flint.fmpq(-x, c0) for x in a), S))
    return dim, out


def face_lists(big: Sequence[tuple], q_of, dim: int) -> dict:
    """Facet lists (checker's local charts) of every non-simplicial face met below ``big``.

    ``big``: sorted point sets of the non-simplicial facets of a ``dim``-dimensional family
    (more than ``dim`` points); keys and tight sets use the same point labels as ``q_of``.

    Raises
    ------
    PplBudget
        More than :data:`~nnverify.geometry.ppl.PPL_MAX_FACES` faces.
    """
    faces: dict = {}
    todo = [(tuple(sorted(T)), dim) for T in big]
    while todo:
        T, d = todo.pop()
        if T in faces or len(T) <= d:
            continue
        if len(faces) >= _base.PPL_MAX_FACES:  # read at call time (the budget may be lowered)
            raise PplBudget(f"more than {_base.PPL_MAX_FACES} non-simplicial faces")
        dloc, claimed = _local_facets(T, q_of)
        faces[T] = tuple(claimed)
        for _, S in claimed:
            if len(S) > dloc:
                todo.append((tuple(sorted(S)), dloc))
    return faces
