"""Finite action sets U = {0, u_1, ..., u_p} of (A1), loaded from SPEC section 2 or from arrays.

An :class:`ActionSet` keeps both a float view (``points``) and, when the input was exact, the
exact coordinates (``exact_points``). Equal points merge into one action; the zero action is
always row 0 of ``points``; ``input_indices[k]`` lists the positions in the caller's list that
merged into action ``k``, so results can be reported against the caller's numbering.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.io import read_text_file
from nnverify.schemas import check_structure
from nnverify.numbers.exact import (
    JsonDecimal,
    fmpq_from_float,
    is_rational,
    json_repr,
    parse_coordinate,
    to_exact,
    to_float,
    to_sympy,
)
from nnverify.numbers.field import unify
from nnverify.numbers.sign import exact_sign

__all__ = ["ActionSet", "Arithmetic", "action_set", "load_action_set", "parse_action_set"]

Arithmetic = Literal["rational", "algebraic", "float"]


@dataclass(frozen=True, eq=False)
class ActionSet:
    """A finite action set U_i of (A1), zero action included.

    Attributes
    ----------
    points : numpy.ndarray
        Float coordinates, shape (size, m); row 0 is the zero action; rows are distinct.
    exact_points : tuple of tuples or None
        Exact coordinates in the same order (``flint.fmpq`` or sympy expressions), or None for
        float input (``arithmetic == "float"``).
    arithmetic : {"rational", "algebraic", "float"}
        "rational": every coordinate is an exact rational; "algebraic": some coordinate is a
        sympy expression (e.g. ``sqrt(3)/2``); "float": binary floats given through the API,
        handled with the documented tolerances.
    input_indices : tuple of tuples of int
        For each distinct action, the positions of the input points equal to it.
    name : str or None
    source : str or None
        File the set came from, for error messages.
    """

    points: np.ndarray
    exact_points: tuple[tuple[Any, ...], ...] | None
    arithmetic: Arithmetic
    input_indices: tuple[tuple[int, ...], ...]
    name: str | None = None
    source: str | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def memo(self, key: Hashable, build: Callable[[], Any] | None = None) -> Any:
        """A quantity derived from this set, computed once and kept with it.

        An ActionSet is immutable, so what is derived from it (the action norms, a k-d tree, the
        Voronoi cell V_U(0), the worst-case cell data) stays valid for its lifetime. With
        ``build``, return the value stored under ``key``, calling ``build()`` and storing its
        result the first time; without it, return the stored value or None (a peek that computes
        nothing). Keys are namespaced by the module that owns them, e.g. ``"nearest.tree"`` or
        ``("voronoi", True)``; the store is not part of the repr or of comparisons.

        Examples
        --------
        >>> U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
        >>> U.memo("doc.size", lambda: U.size), U.memo("doc.size"), U.memo("doc.missing")
        (5, 5, None)
        """
        hit = self._cache.get(key)
        if hit is None and build is not None:
            hit = self._cache[key] = build()
        return hit

    @property
    def dimension(self) -> int:
        """m, the dimension of the actions."""
        return int(self.points.shape[1])

    @property
    def size(self) -> int:
        """Number of distinct actions, zero included (card(U))."""
        return int(self.points.shape[0])

    @property
    def nonzero_points(self) -> np.ndarray:
        """u_1, ..., u_p (float), shape (size - 1, m)."""
        return self.points[1:]

    @property
    def is_exact(self) -> bool:
        """True when exact coordinates are available (rational or algebraic input)."""
        return self.exact_points is not None

    def exact_rational_points(self) -> list[list[flint.fmpq]]:
        """Exact rational coordinates; for float sets, the floats' exact binary values.

        Raises
        ------
        InvalidInput
            If the set has algebraic (non-rational) coordinates.
        """
        if self.exact_points is None:
            return [[fmpq_from_float(float(c)) for c in row] for row in self.points]
        if self.arithmetic != "rational":
            raise InvalidInput(f"{self.label}: has non-rational coordinates; use the sympy path")
        return [list(row) for row in self.exact_points]

    def field_points(self) -> list[list[Any]]:
        """Exact coordinates as the package's exact reals (fmpq, FieldElem, TransReal)."""
        if self.exact_points is None:
            return [[fmpq_from_float(float(c)) for c in row] for row in self.points]
        return [[to_exact(c) for c in row] for row in self.exact_points]

    def sympy_points(self) -> list[list[Any]]:
        """Exact coordinates as sympy expressions (floats as their exact binary values)."""
        if self.exact_points is None:
            return [[to_sympy(float(c)) for c in row] for row in self.points]
        return [[to_sympy(c) for c in row] for row in self.exact_points]

    @property
    def label(self) -> str:
        """How error messages name this set: its file, else its name, else 'action set'."""
        return self.source or self.name or "action set"

    def scaled(self, factor: float | flint.fmpq) -> ActionSet:
        """Return c*U (exact when ``factor`` and the set are exact)."""
        if self.exact_points is not None and (is_rational(factor) or not isinstance(factor, float)):
            f = factor if not isinstance(factor, int) else flint.fmpq(factor)
            pts = [[c * f for c in row] for row in self.exact_points]
            return _from_exact_rows(pts, name=self.name, source=None)
        return action_set(self.points * float(factor), name=self.name)

    def __repr__(self) -> str:
        return f"ActionSet(name={self.name!r}, m={self.dimension}, size={self.size}, arithmetic={self.arithmetic!r})"


def _from_exact_rows(rows: Sequence[Sequence[Any]], *, name: str | None, source: str | None) -> ActionSet:
    return _build(rows, exact=True, name=name, source=source, where=source or name or "action set")


def _build(rows, *, exact: bool, name, source, where: str) -> ActionSet:
    if len(rows) == 0:
        raise InvalidInput(f"{where}: the action set is empty (it must contain at least the zero action)")
    m = len(rows[0])
    if m < 1:
        raise InvalidInput(f"{where}: actions[0] has no coordinates (dimension must be >= 1)")
    for k, row in enumerate(rows):
        if len(row) != m:
            raise InvalidInput(
                f"{where}: actions[{k}] has {len(row)} coordinates but actions[0] has {m} "
                "(all points must have one common dimension)"
            )
    if exact:
        arithmetic: Arithmetic = "rational" if all(is_rational(c) for row in rows for c in row) else "algebraic"
        if arithmetic == "algebraic":  # one common number field for the whole set
            flat = unify([to_exact(c) for row in rows for c in row])
            rows = [flat[k * m:(k + 1) * m] for k in range(len(rows))]
        floats = np.array([[to_float(c) for c in row] for row in rows], dtype=float)
    else:
        arithmetic = "float"
        floats = np.asarray(rows, dtype=float)
    # merge exact duplicates; candidates grouped through their float images first
    groups: dict[tuple, list[int]] = {}
    distinct: list[int] = []
    members: list[list[int]] = []
    for k in range(len(rows)):
        key = tuple(np.round(floats[k], 9)) if arithmetic == "algebraic" else None
        if arithmetic == "algebraic":
            found = None
            for j in groups.get(key, []):
                if _exact_rows_equal(rows[distinct[j]], rows[k]):
                    found = j
                    break
            if found is None:
                groups.setdefault(key, []).append(len(distinct))
                distinct.append(k)
                members.append([k])
            else:
                members[found].append(k)
        elif arithmetic == "rational":  # float images as hash keys (hashing fmpq is slow), exact compare
            fkey = tuple(floats[k].tolist())
            cands = groups.get(fkey)
            found = None
            for j in cands or ():
                if list(rows[distinct[j]]) == list(rows[k]):
                    found = j
                    break
            if found is None:
                groups.setdefault(fkey, []).append(len(distinct))
                distinct.append(k)
                members.append([k])
            else:
                members[found].append(k)
        else:
            hkey = tuple(floats[k].tolist())
            j = groups.get(hkey)
            if j is None:
                groups[hkey] = len(distinct)  # type: ignore[assignment]
                distinct.append(k)
                members.append([k])
            else:
                members[j].append(k)  # type: ignore[index]
    zero_pos = None
    for j, k in enumerate(distinct):
        if _is_zero_row(rows[k], exact=exact, arithmetic=arithmetic):
            zero_pos = j
            break
    if zero_pos is None:
        raise InvalidInput(f"{where}: the action set does not contain the zero action (SPEC section 2 requires it)")
    perm = [zero_pos] + [j for j in range(len(distinct)) if j != zero_pos]
    pts = floats[[distinct[j] for j in perm]]
    pts[0] = 0.0
    exact_pts = tuple(tuple(rows[distinct[j]]) for j in perm) if exact else None
    idx = tuple(tuple(members[j]) for j in perm)
    pts.setflags(write=False)
    return ActionSet(points=pts, exact_points=exact_pts, arithmetic=arithmetic, input_indices=idx, name=name, source=source)


def _is_zero_row(row, *, exact: bool, arithmetic: str) -> bool:
    if not exact:
        return all(float(c) == 0.0 for c in row)
    if arithmetic == "rational":
        return all(c == 0 for c in row)
    return all(exact_sign(c) == 0 for c in row)


def _exact_rows_equal(a, b) -> bool:
    # exact: fmpq / FieldElem equality is exact, TransReal by its certified decision
    return all(exact_sign(to_exact(x) - to_exact(y)) == 0 for x, y in zip(a, b))


def action_set(points: Any, *, exact: bool | None = None, name: str | None = None) -> ActionSet:
    """Build an action set from an array-like of shape (n, m) (API entry point).

    Parameters
    ----------
    points
        Array-like of shape (n, m) with the zero action among its rows; or an existing
        :class:`ActionSet` (returned unchanged).  Entries may be floats, ints, ``fmpq``,
        ``fractions.Fraction``, sympy numbers or numeric strings.
    exact
        ``None`` (default): exact if every entry is an int, rational, sympy number or string,
        float otherwise.  ``True``: treat floats as their exact binary values.  ``False``:
        float arithmetic with the documented tolerances.
    name
        Optional label.

    Raises
    ------
    InvalidInput
        If the array is empty, ragged, not 2-D, has non-finite entries, or lacks the zero action.

    Examples
    --------
    >>> U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    >>> U.size, U.dimension, U.arithmetic
    (5, 2, 'rational')
    """
    if isinstance(points, ActionSet):
        return points
    where = name or "action set"
    if isinstance(points, np.ndarray):
        if points.ndim != 2:
            raise InvalidInput(f"{where}: expected an array of shape (n, m), got shape {points.shape}")
        if points.dtype.kind in "fc" or (points.dtype.kind in "iu" and exact is False):
            if points.dtype.kind == "c":
                raise InvalidInput(f"{where}: complex coordinates are not allowed")
            if not np.all(np.isfinite(points)):
                bad = np.argwhere(~np.isfinite(points))[0]
                raise InvalidInput(f"{where}: entry [{bad[0]}][{bad[1]}] is {points[tuple(bad)]!r}, not a finite number")
            if exact:
                rows = [[fmpq_from_float(float(c)) for c in r] for r in points]
                return _build(rows, exact=True, name=name, source=None, where=where)
            return _build(points.astype(float), exact=False, name=name, source=None, where=where)
        if points.dtype.kind in "iu":
            rows = [[flint.fmpq(int(c)) for c in r] for r in points]
            return _build(rows, exact=True, name=name, source=None, where=where)
        points = points.tolist()
    if not isinstance(points, (list, tuple)):
        raise InvalidInput(f"{where}: expected a list of points, got {type(points).__name__}")
    if len(points) == 0:
        raise InvalidInput(f"{where}: the action set is empty (it must contain at least the zero action)")
    rows_in = []
    for k, p in enumerate(points):
        if isinstance(p, np.ndarray):
            p = p.tolist()
        if not isinstance(p, (list, tuple)):
            raise InvalidInput(f"{where}: actions[{k}] is {json_repr(p)}, not a list of coordinates")
        rows_in.append(list(p))
    any_float = any(isinstance(c, (float, np.floating)) for r in rows_in for c in r)
    use_exact = (not any_float) if exact is None else exact
    if use_exact:
        rows = [
            [parse_coordinate(float(c) if isinstance(c, np.floating) else (int(c) if isinstance(c, np.integer) else c),
                              where=f"{where}: actions[{k}][{j}]") for j, c in enumerate(r)]
            for k, r in enumerate(rows_in)
        ]
        return _build(rows, exact=True, name=name, source=None, where=where)
    for k, r in enumerate(rows_in):
        for j, c in enumerate(r):
            if isinstance(c, bool) or not isinstance(c, (int, float, np.integer, np.floating)):
                raise InvalidInput(f"{where}: actions[{k}][{j}] is {json_repr(c)}, not a number")
            if not math.isfinite(float(c)):
                raise InvalidInput(f"{where}: actions[{k}][{j}] is {c!r}, not a finite number")
    try:
        return _build([[float(c) for c in r] for r in rows_in], exact=False, name=name, source=None, where=where)
    except ValueError as exc:
        if isinstance(exc, InvalidInput):
            raise
        raise InvalidInput(f"{where}: {exc}") from None


def loads_json(text: str, *, where: str) -> Any:
    """Parse JSON text keeping the exact decimal text of every number (SPEC section 1)."""

    def bad_constant(tok: str):
        raise InvalidInput(f"{where}: {tok} is not allowed (NaN and infinities are not numbers)")

    try:
        return json.loads(text, parse_float=JsonDecimal, parse_int=JsonDecimal, parse_constant=bad_constant)
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise InvalidInput(f"{where}: JSON nested too deeply") from None


def read_json_file(path: str | Path) -> Any:
    """Read a JSON file with exact numbers; errors name the file.

    The bytes come through :func:`nnverify.io.read_text_file` (regular files only, bounded size).
    """
    return loads_json(read_text_file(path, what="JSON"), where=str(path))


def parse_action_set(obj: Any, *, where: str, key_path: str = "actions", name: str | None = None) -> ActionSet:
    """Validate the ``actions`` list of SPEC section 2 (already parsed JSON) exactly."""
    if not isinstance(obj, list):
        raise InvalidInput(f"{where}: '{key_path}' must be a list of points, got {json_repr(obj) if not isinstance(obj, dict) else 'an object'}")
    if len(obj) == 0:
        raise InvalidInput(f"{where}: '{key_path}' is empty (it must contain at least the zero action)")
    rows = []
    memo: dict = {}  # repeated coordinate texts (e.g. "1/6" in every row) are parsed once
    for k, p in enumerate(obj):
        if not isinstance(p, list):
            raise InvalidInput(f"{where}: {key_path}[{k}] is {json_repr(p) if not isinstance(p, dict) else 'an object'}, not a list of coordinates")
        row = []
        for j, c in enumerate(p):
            key = (type(c), c) if isinstance(c, str) else None
            v = memo.get(key) if key is not None else None
            if v is None:
                v = parse_coordinate(c, where=f"{where}: {key_path}[{k}][{j}]")
                if key is not None:
                    memo[key] = v
            row.append(v)
        rows.append(row)
    return _build(rows, exact=True, name=name, source=where, where=where)


def load_action_set(path: str | Path) -> ActionSet:
    """Load an action-set file (SPEC section 2) with exact number semantics.

    Parameters
    ----------
    path
        JSON file ``{"name": ..., "actions": [[...], ...]}``.

    Returns
    -------
    ActionSet
        Exact (rational or algebraic) action set; duplicates merged, zero action first.

    Raises
    ------
    InvalidInput
        Missing file, non-JSON, wrong types, NaN, ragged points, no zero action, empty set,
        unparsable strings. The message names the file and the offending entry.

    Notes
    -----
    The document is checked against the shipped JSON Schema (``nnverify schema actions``)
    before the exact parsing.
    """
    data = read_json_file(path)
    where = str(path)
    check_structure(data, "actions", where=where, explain=lambda: _action_file(data, where))
    return _action_file(data, where)


def _action_file(data: Any, where: str) -> ActionSet:
    if not isinstance(data, dict):
        raise InvalidInput(f"{where}: the top level must be a JSON object with an 'actions' list")
    if "actions" not in data:
        raise InvalidInput(f"{where}: missing the required key 'actions'")
    name = data.get("name")
    if name is not None and (isinstance(name, JsonDecimal) or not isinstance(name, str)):
        raise InvalidInput(f"{where}: 'name' must be a string")
    return parse_action_set(data["actions"], where=where, name=name)
