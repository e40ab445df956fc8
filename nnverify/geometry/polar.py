"""The polar polytope P = {x : <q_j, x> <= 1} and the maximum of ||x|| over it.

For points q_1, ..., q_n of R^m with 0 in int conv(Q), P is bounded; its vertices are exactly
the normals a_F of the facets F = {q : <a_F, q> = 1} of conv(Q), and its facets correspond to
the vertices of conv(Q).  Hence

.. math::  \\max_{x \\in P} \\|x\\| = \\max_F \\|a_F\\|.

With q_j = 2 u_j / ||u_j||^2 this is delta of (eq:bndVoronoi)/(eq:defCv) for the Voronoi cell
V_U(0) (see :mod:`nnverify.geometry.voronoi`); with q_j = u_j it is 1 / (the (A1) margin) of conv(U).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.tolerances import resolve
from nnverify.numbers.exact import fmpq_from_float, is_rational, parse_coordinate
from nnverify.geometry.polar_core import solve_exact, solve_float
from nnverify.numbers.exact import to_float
from nnverify.numbers.exact import to_exact, to_sympy
from nnverify.numbers.field import unify
from nnverify.numbers.surd import Deferred, DeferredField
from nnverify.numbers.backends import make_arith
from nnverify.geometry._types import PolarMax, UnboundedCell

__all__ = ["PolarMaxResult", "max_norm_polar"]

_FMPQ = type(flint.fmpq(0))


@dataclass(frozen=True)
class PolarMaxResult(PolarMax):
    """Maximum of ||x|| over P = {x : <q_j, x> <= 1 for all j}.

    Attributes
    ----------
    value : float
        max ||x|| over P.
    value_sq_exact : fmpq or sympy expression or None
        Its exact square (exact path only).
    exact : sympy expression or None
        ``sqrt(value_sq_exact)`` in closed form (exact path only).
    argmax, argmax_exact
        A maximising vertex of P (float; exact tuple or None).
    vertices : ndarray (F, m)
        All vertices of P (= facet normals a_F of conv(Q)); counter-clockwise when m = 2.
    vertices_exact : tuple or None
        The same, exactly.
    facets : tuple of tuple of int
        For vertex k, the rows j of Q with <a_F, q_j> = 1 (exact path: all of them; float
        path: those the float hull put on the facet).
    active : tuple of int
        Rows j of Q that are vertices of conv(Q), i.e. whose constraint is a facet of P.
    certificate : nnverify.certify.delta.PolarCertificate or None
        Exact proof of completeness of the facet list (exact path with ``certify=True``).
    method : str
    float_agrees : bool or None
        Exact path: True when the float hull proposed exactly the right facets.
    numeric_decisions : bool
        True if some sign of a non-algebraic constant was decided by high-precision evaluation.
    """

    exact: Any = DeferredField()  # a sympy expression, built on first access (numbers/surd.py)
    active: tuple[int, ...]


def _exact_rows(Q: Any, where: str):
    """Rows of Q as exact numbers, and whether any is non-rational."""

    if isinstance(Q, np.ndarray):
        if Q.ndim != 2:
            raise InvalidInput(f"{where}: expected an array of shape (n, m), got shape {Q.shape}")
        if Q.dtype.kind not in "iuf":
            raise InvalidInput(f"{where}: expected real numbers, got dtype {Q.dtype}")
        if not np.all(np.isfinite(Q)):
            raise InvalidInput(f"{where}: contains a non-finite entry")
        rows = [[fmpq_from_float(float(c)) if Q.dtype.kind == "f" else parse_coordinate(int(c), where=where) for c in r] for r in Q]
    else:
        if not isinstance(Q, (list, tuple)) or not Q:
            raise InvalidInput(f"{where}: expected a non-empty list of points")
        rows = []
        for i, r in enumerate(Q):
            if not isinstance(r, (list, tuple, np.ndarray)):
                raise InvalidInput(f"{where}: row {i} is not a list of coordinates")
            rows.append([
                c if type(c) is _FMPQ else fmpq_from_float(float(c)) if isinstance(c, (float, np.floating)) else parse_coordinate(
                    int(c) if isinstance(c, np.integer) else c, where=f"{where}[{i}][{k}]")
                for k, c in enumerate(r)
            ])
    if not rows:
        raise InvalidInput(f"{where}: no points given")
    m = len(rows[0])
    if m < 1:
        raise InvalidInput(f"{where}: points have no coordinates")
    for i, r in enumerate(rows):
        if len(r) != m:
            raise InvalidInput(f"{where}: row {i} has {len(r)} coordinates, row 0 has {m}")
    kind = "rational" if all(is_rational(c) for r in rows for c in r) else "algebraic"
    if kind == "algebraic":  # one common number field for the whole problem
        flat = unify([to_exact(c) for r in rows for c in r])
        rows = [flat[i * m:(i + 1) * m] for i in range(len(rows))]
    return rows, kind


def max_norm_polar(
    Q: Any,
    *,
    exact: bool,
    certify: bool = True,
    atol: float | None = None,
    where: str = "Q",
) -> PolarMaxResult:
    """Maximum of ||x|| over the polar polytope P = {x : <q_j, x> <= 1 for all j}.

    Parameters
    ----------
    Q : array_like (n, m) or sequence of rows
        Points q_j: floats, or exact numbers (fmpq, int, Fraction, numeric strings, sympy).
        Zero rows are allowed (their constraint 0 <= 1 is void).
    exact : bool
        True: exact rational / algebraic arithmetic (floats are taken as their exact binary
        values) with a completeness certificate; False: float geometry (Qhull, or the
        monotone chain when m = 2).
    certify : bool
        Exact path: build a :class:`nnverify.certify.delta.PolarCertificate`.
    atol : float, optional
        Float path: a hull facet closer to 0 than ``atol`` times the scale of Q means that 0
        is on the boundary (``geometry_atol`` by default).
    where : str
        Name used in error messages.

    Returns
    -------
    PolarMaxResult

    Raises
    ------
    InvalidInput
        Malformed Q; :class:`nnverify.geometry.voronoi.UnboundedCell` (a subclass) when 0 is not in
        int conv(Q), i.e. P is unbounded.

    Examples
    --------
    >>> r = max_norm_polar([[1, 0], [-1, 0], [0, 1], [0, -1]], exact=True)
    >>> r.exact
    sqrt(2)
    """

    if not isinstance(exact, bool):
        raise InvalidInput(f"max_norm_polar: exact must be True or False, got {exact!r}")
    tol = resolve(atol, "geometry_atol")
    if exact:
        rows, kind = _exact_rows(Q, where)
        keep = [i for i, r in enumerate(rows) if any(c != 0 for c in r)]

        conv = make_arith(kind).convert
        G = [tuple(conv(c) for c in rows[i]) for i in keep]
        if not G:

            raise UnboundedCell(f"{where}: (A1) fails: every point is 0, the polar set is all of R^m")
        core = solve_exact(G, [conv(1)] * len(G), keep, kind=kind, form="points", certify=certify, where=where)
    else:
        Qf = _float_rows(Q, where)
        keep = np.flatnonzero(np.any(Qf != 0, axis=1))
        core = solve_float(Qf[keep], np.ones(keep.size), keep.tolist(), atol=tol, where=where)
    return _wrap(core)


def _float_rows(Q: Any, where: str) -> np.ndarray:
    try:
        Qf = np.array(Q, dtype=float) if isinstance(Q, np.ndarray) else np.array(
            [[_to_float(c) for c in r] for r in Q], dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{where}: expected a 2-D array of real numbers") from None
    if Qf.ndim != 2 or Qf.shape[0] == 0 or Qf.shape[1] == 0:
        raise InvalidInput(f"{where}: expected a non-empty array of shape (n, m), got shape {Qf.shape}")
    if not np.all(np.isfinite(Qf)):
        raise InvalidInput(f"{where}: contains a non-finite entry")
    return Qf


def _to_float(c: Any) -> float:

    if isinstance(c, (int, float, np.integer, np.floating)) and not isinstance(c, bool):
        return float(c)
    return to_float(parse_coordinate(c, where="Q"))


def _wrap(core) -> PolarMaxResult:
    return PolarMaxResult(**core.shared(), exact=_closed_form(core.value_sq_exact), active=core.active)


def _closed_form(vsq: Any):
    """sqrt of an exact square as a simplified sympy expression (None for None); for a
    rational, a :class:`~nnverify.numbers.surd.Deferred` that the result fields turn into the
    same expression on first access (sympy is imported only then)."""
    if vsq is None:
        return None
    if isinstance(vsq, flint.fmpq):
        return Deferred("sqrt", vsq)
    import sympy as sp


    s = to_sympy(vsq)  # exact; no sympy simplification (it is slow and not needed for exactness)
    return sp.sqrt(s)
