"""Exact (fmpq / number-field) versions of the quantities of nnverify.loop.system (private).

Call them through the public functions with ``exact=True`` (``edge_vectors(S, x, exact=True)``).

An exact state is N rows of m exact numbers. When every entry (and every d_k^2 used) is
rational the computation runs in ``flint.fmpq``; otherwise in the exact reals of nnverify.numbers.
Floats are accepted as their exact binary values.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.geometry.nearest import phi
from nnverify.numbers.exact import (
    JsonDecimal,
    fmpq_from_float,
    is_rational,
    parse_coordinate,
    to_exact,
)

from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal
from nnverify.loop._types import System
from nnverify.loop._values import squared_distances_exact as squared_distances_exact  # re-exported

Rows = tuple[tuple[Any, ...], ...]


def _coord(c: Any, where: str) -> Any:
    if isinstance(c, bool) or c is None:
        raise InvalidInput(f"{where} is {c!r}, not a number")
    if isinstance(c, (flint.fmpq, FieldElem, TransReal)):
        return c  # already one of the package's exact reals
    if isinstance(c, (int, np.integer)):
        return flint.fmpq(int(c))
    if isinstance(c, Fraction):
        return flint.fmpq(c.numerator, c.denominator)
    if isinstance(c, (float, np.floating)):
        try:
            return fmpq_from_float(float(c))
        except InvalidInput:
            raise InvalidInput(f"{where} is {c!r}, not a finite number") from None
    if isinstance(c, (str, JsonDecimal)):
        return parse_coordinate(c, where=where)
    try:
        import sympy as sp
    except ImportError:  # pragma: no cover
        sp = None
    if sp is not None and isinstance(c, sp.Basic):
        return parse_coordinate(c, where=where)
    raise InvalidInput(f"{where} is {type(c).__name__}, not an exact number")


def exact_state(S: "System", x: Any, *, name: str = "x_exact") -> Rows:
    """Validate an exact state of shape (N, m); return tuple of tuples (fmpq or sympy).

    Entries may be fmpq, ints, Fractions, sympy numbers, numeric strings (SPEC section 1) or
    floats (taken as their exact binary values).
    """
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if not isinstance(x, (list, tuple)) or len(x) != S.n_agents:
        got = len(x) if isinstance(x, (list, tuple)) else type(x).__name__
        raise InvalidInput(f"{name}: expected N = {S.n_agents} points of dimension {S.dimension}, got {got}")
    rows = []
    for i, p in enumerate(x):
        if isinstance(p, np.ndarray):
            p = p.tolist()
        if not isinstance(p, (list, tuple)) or len(p) != S.dimension:
            raise InvalidInput(f"{name}[{i}]: expected a point of dimension m = {S.dimension}")
        rows.append(tuple(_coord(c, f"{name}[{i}][{j}]") for j, c in enumerate(p)))
    return tuple(rows)


def _all_rational(*groups: Any) -> bool:
    return all(is_rational(c) for g in groups for row in g for c in (row if isinstance(row, tuple) else (row,)))


def _unify(rows: Rows, extra: tuple[Any, ...] = ()) -> tuple[Rows, tuple[Any, ...], bool]:
    """Return rows/extra in one arithmetic: fmpq if all rational, else the exact reals of
    :mod:`nnverify.numbers` (FieldElem / TransReal, exact arithmetic without simplification)."""
    if _all_rational(rows, extra):
        return rows, extra, True
    return (tuple(tuple(to_exact(c) for c in r) for r in rows), tuple(to_exact(c) for c in extra), False)


def edge_vectors_exact(S: "System", x_exact: Any) -> Rows:
    """z = (B^T ⊗ I_m) x exactly: z_k = x_i - x_j; M rows of m exact numbers."""
    X, _, _ = _unify(exact_state(S, x_exact))
    return tuple(tuple(a - b for a, b in zip(X[i], X[j])) for i, j in S.graph.edges)


def _zero(rational: bool) -> Any:
    return flint.fmpq(0)


def _error(S: "System", x_exact: Any) -> tuple[Rows, tuple[Any, ...], bool]:
    X = exact_state(S, x_exact)
    X, d2, rational = _unify(X, S.distances_squared_exact)
    Z = tuple(tuple(a - b for a, b in zip(X[i], X[j])) for i, j in S.graph.edges)
    zero = _zero(rational)
    e = tuple(sum((c * c for c in z), zero) - d for z, d in zip(Z, d2))
    return Z, e, rational


def formation_error_exact(S: "System", x_exact: Any) -> tuple[Any, ...]:
    """e of (eq:error_vec) exactly: e_k = ||z_k||^2 - d_k^2."""
    return _error(S, x_exact)[1]


def _scatter_exact(S: "System", W: Rows, rational: bool) -> Rows:
    zero = _zero(rational)
    out = [[zero] * S.dimension for _ in range(S.n_agents)]
    for (i, j), w in zip(S.graph.edges, W):
        for c in range(S.dimension):
            out[i][c] = out[i][c] - w[c]
            out[j][c] = out[j][c] + w[c]
    return tuple(tuple(r) for r in out)


def consensus_request_exact(S: "System", x_exact: Any) -> Rows:
    """eta = -(L ⊗ I_m) x exactly (N rows of m exact numbers)."""
    X, _, rational = _unify(exact_state(S, x_exact))
    Z = tuple(tuple(a - b for a, b in zip(X[i], X[j])) for i, j in S.graph.edges)
    return _scatter_exact(S, Z, rational)


def formation_request_exact(S: "System", x_exact: Any) -> Rows:
    """eta = -(B ⊗ I_m) D_z e exactly (N rows of m exact numbers)."""
    Z, e, rational = _error(S, x_exact)
    W = tuple(tuple(c * ek for c in z) for z, ek in zip(Z, e))
    return _scatter_exact(S, W, rational)


def lyapunov_V_exact(S: "System", x_exact: Any) -> Any:
    """V = 1/2 ||z||^2 exactly."""
    Z = edge_vectors_exact(S, x_exact)
    rational = _all_rational(Z)
    total = sum((c * c for z in Z for c in z), _zero(rational))
    return total / 2


def lyapunov_J_exact(S: "System", x_exact: Any) -> Any:
    """J = 1/4 ||e||^2 exactly."""
    _, e, rational = _error(S, x_exact)
    total = sum((v * v for v in e), _zero(rational))
    return total / 4


def nn_phi_exact(S: "System", eta_exact: Any) -> tuple[tuple[int, ...], ...]:
    """phi_i(eta_i) of (phi_eq) for every agent, exactly: all minimisers (rows of U_i.points).

    Uses :func:`nnverify.geometry.nearest.phi` (exact tie decisions for exact U_i and eta).
    """
    E = exact_state(S, eta_exact, name="eta_exact")
    return tuple(tuple(phi(U, list(E[i]))) for i, U in enumerate(S.action_sets))
