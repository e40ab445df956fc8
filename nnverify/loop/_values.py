"""Numbers of a system given through the API (the bottom of :mod:`nnverify.loop`, under the types).

States x and desired distances d_k arrive as array-likes of floats or of exact numbers (ints,
fmpq, Fractions, decimal text, sympy); these helpers validate them and keep both the float array
and, when every entry is exact, the exact rows. They import nothing of :mod:`nnverify.loop`, so
:class:`nnverify.loop._types.System` can use them without a circle.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.numbers.exact import to_exact, fmpq_from_float, is_rational, json_repr, parse_coordinate, to_fmpq, to_float
from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal

__all__ = ["api_number", "exact_like", "flatten", "parse_api_state", "readonly", "squared_distances_exact"]


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only (the arrays a :class:`System` holds are never changed)."""
    a.setflags(write=False)
    return a


def exact_like(c: Any) -> bool:
    """True for an entry given exactly (int, fmpq, Fraction, decimal text, number-field element,
    TransReal, sympy number)."""
    if isinstance(c, bool):
        return False
    if isinstance(c, (int, np.integer, flint.fmpq, Fraction, str, FieldElem, TransReal)):
        return True
    return type(c).__module__.startswith("sympy")


def flatten(obj: Any) -> list[Any]:
    """The entries of a nested list/tuple/array, in order."""
    if isinstance(obj, np.ndarray):
        return obj.ravel().tolist() if obj.dtype.kind != "O" else list(obj.ravel())
    if isinstance(obj, (list, tuple)):
        return [c for o in obj for c in flatten(o)] if any(isinstance(o, (list, tuple, np.ndarray)) for o in obj) else list(obj)
    return [obj]


def api_number(c: Any, where: str, exact: bool) -> Any:
    """One entry given through the API: an exact number when ``exact``, else a finite float."""
    if exact:
        if isinstance(c, np.integer):
            c = int(c)
        if isinstance(c, Fraction):
            return flint.fmpq(c.numerator, c.denominator)
        return parse_coordinate(c, where=where)
    if isinstance(c, bool) or c is None:
        raise InvalidInput(f"{where} is {json_repr(c)}, not a number")
    if not isinstance(c, (int, float, np.integer, np.floating)):
        # an exact entry mixed with floats: use its float value
        c = to_float(api_number(c, where, True))
    v = float(c)
    if not math.isfinite(v):
        raise InvalidInput(f"{where} is {c!r}, not a finite number")
    return v


def parse_api_state(x0: Any, n: int, m: int, *, where: str):
    """(float (N, m) array, exact rows or None) from an array-like state."""
    if isinstance(x0, np.ndarray):
        if x0.shape != (n, m):
            raise InvalidInput(f"{where}: expected shape (N, m) = ({n}, {m}), got {x0.shape}")
        x0 = x0.tolist() if x0.dtype.kind != "O" else [list(r) for r in x0]
    if not isinstance(x0, (list, tuple)) or len(x0) != n:
        raise InvalidInput(f"{where}: expected {n} points of dimension {m}")
    for i, p in enumerate(x0):
        if not isinstance(p, (list, tuple, np.ndarray)) or len(p) != m:
            raise InvalidInput(f"{where}[{i}]: expected a point of dimension {m}")
    exact = all(exact_like(c) for c in flatten(x0))
    rows = tuple(tuple(api_number(c, f"{where}[{i}][{j}]", exact) for j, c in enumerate(p)) for i, p in enumerate(x0))
    floats = readonly(np.array([[to_float(c) for c in r] for r in rows], dtype=float).reshape(n, m))
    return floats, (rows if exact else None)


def squared_distances_exact(S: Any) -> tuple[Any, ...]:
    """d_k^2 exactly: fmpq for rational (or float) d_k, an exact number-field element otherwise."""
    if S.distances is None:
        raise InvalidInput(f"{S.label}: no desired distances (a formation needs 'distances')")
    src = S.distances_exact if S.distances_exact is not None else tuple(fmpq_from_float(float(d)) for d in S.distances)
    out = []
    for d in src:
        if is_rational(d):
            q = to_fmpq(d)
            out.append(q * q)
        else:
            out.append(to_exact(d) ** 2)
    return tuple(out)
