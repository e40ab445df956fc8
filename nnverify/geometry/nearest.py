"""The nearest-neighbor map phi_i of (phi_eq): set-valued, selected, and batched.

.. math:: \\phi_i(\\eta) = \\operatorname{argmin}_{v \\in \\mathcal U_i} \\|v - \\eta\\|

is set-valued: on the bisector of two actions both are minimisers.  :func:`phi` returns the whole
set (exactly, when the action set and the query are exact).  :func:`select` and
:func:`select_with_ties` are the batched, single-valued selections a simulation uses.

Selection rule
--------------
Among the minimisers the *smallest index* of ``U.points`` is selected.  Row 0 of ``U.points`` is
the zero action, so 0 wins every tie it takes part in.  Why: with this rule the set of requests
eta mapped to 0 is exactly the *closed* Voronoi cell V_U(0) = {eta : ||eta|| <= ||eta - u_j|| for
all j}, the set that (eq:bndVoronoi) bounds by delta and on which the paper's set Psi ("every
agent applies 0") is built.  On the cell boundary the Krasovskii regularisation K(phi) used in
(eq:diff_incl_Z) contains 0, so the choice is one of the velocities the differential inclusion
allows; any other tie-break would make the selected closed loop move off a boundary point where
the inclusion also allows it to rest, and would depend on the numbering of the non-zero actions.

Float tolerance
---------------
For float inputs, action k ties with the float minimiser u_a of the query eta when

.. math:: \\|u_k - \\eta\\|^2 - \\|u_a - \\eta\\|^2 \\le \\mathrm{tie\\_atol}\\,(1 + 2\\max_j\\|u_j\\|\\,\\|\\eta\\| + \\|u_a\\|^2),

with ``tie_atol`` from :mod:`nnverify.tolerances` (keyword ``atol``).  Exact inputs take no
tolerance: ties are decided in exact rational (``flint.fmpq``) or algebraic (sympy) arithmetic.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any, Literal

import flint
import numpy as np

from nnverify import tolerances
from nnverify.geometry.actionset import ActionSet, action_set
from nnverify.errors import InvalidInput
from nnverify.numbers.exact import is_rational, parse_coordinate, to_fmpq
from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal
from nnverify.geometry.nearest_batch import brute_select, resolve_workers, tree_select
from nnverify.geometry.nearest_exact import exact_minimisers, float_candidates

__all__ = ["phi", "select", "select_with_ties"]

Method = Literal["auto", "brute", "tree"]

# threaded brute force beats a k=2 cKDTree query up to about this many actions (benchmarks/bench_phi.py)
_BRUTE_MAX_P = 128


def _as_set(U: Any) -> ActionSet:
    if isinstance(U, ActionSet):
        return U
    return action_set(U)


def _is_exact_entry(c: Any) -> bool:
    if isinstance(c, (bool, float, np.floating)):
        return False
    if isinstance(c, (int, np.integer, flint.fmpq, Fraction, str, FieldElem, TransReal)):
        return True  # the package's exact reals (number-field elements included) are exact queries
    try:
        import sympy as sp
    except ImportError:  # pragma: no cover
        return False
    return isinstance(c, sp.Basic)


def _exact_query(eta: Sequence[Any], m: int, where: str) -> list[Any]:
    out = []
    for j, c in enumerate(eta):
        if isinstance(c, np.integer):
            c = int(c)
        if isinstance(c, Fraction):
            c = flint.fmpq(c.numerator, c.denominator)
        out.append(parse_coordinate(c, where=f"{where}[{j}]"))
    if len(out) != m:
        raise InvalidInput(f"{where}: has {len(out)} coordinates, the action set has dimension {m}")
    return out


def _float_query(eta: Any, m: int, where: str, *, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(eta, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{where}: expected an array of numbers of shape "
                           f"{'(m,)' if ndim == 1 else '(n, m)'} with m = {m} (numeric strings and other "
                           "exact numbers are read exactly with exact=True)") from None
    if arr.ndim != ndim or arr.shape[-1] != m:
        want = f"({m},)" if ndim == 1 else f"(n, {m})"
        raise InvalidInput(f"{where}: expected shape {want} (m = {m} is the action set's dimension), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise InvalidInput(f"{where}: entry {list(bad)} is {arr[bad]!r}, not a finite number")
    return arr


def _norms(U: ActionSet) -> np.ndarray:
    def build() -> np.ndarray:
        nv = np.einsum("ij,ij->i", U.points, U.points)
        nv.setflags(write=False)
        return nv

    return U.memo("nearest.norms", build)


def _want_exact(U: ActionSet, eta: Any, exact: bool | None) -> bool:
    if exact is not None:
        if not isinstance(exact, bool):
            raise InvalidInput(f"exact must be True, False or None, got {exact!r}")
        return exact
    if not U.is_exact or isinstance(eta, np.ndarray) and eta.dtype.kind in "fc":
        return False
    try:
        return len(eta) > 0 and all(_is_exact_entry(c) for c in eta)
    except TypeError:
        return False


def phi(U: ActionSet | Any, eta: Sequence[Any] | np.ndarray, *, atol: float | None = None,
        exact: bool | None = None) -> tuple[int, ...]:
    """All minimisers of ||v - eta|| over U: the set phi_i(eta) of (phi_eq).

    Parameters
    ----------
    U
        The action set U_i (an :class:`~nnverify.geometry.actionset.ActionSet`, or an array-like accepted
        by :func:`~nnverify.geometry.actionset.action_set`).
    eta
        The query, shape (m,).  Exact numbers (``fmpq``, ``int``, ``Fraction``, sympy constants,
        numeric strings) or floats.
    atol
        Float tie tolerance (default ``tie_atol``); ignored on the exact path.
    exact
        None (default): exact iff U is exact and every entry of ``eta`` is an exact number.
        True: exact, reading floats as their exact binary values.  False: float path.

    Returns
    -------
    tuple of int
        Sorted indices into ``U.points``; the first is what :func:`select` picks.

    Raises
    ------
    InvalidInput
        If ``eta`` has the wrong length or a non-finite / non-numeric entry.
    NotCertified
        If an algebraic tie cannot be decided exactly.

    Examples
    --------
    >>> from nnverify import action_set
    >>> U = action_set([[0, 0], [1, 0], [0, 1]])
    >>> phi(U, ["1/2", "1/2"])   # 0, u_1 and u_2 are equidistant
    (0, 1, 2)
    >>> phi(U, [1, "1/3"])
    (1,)
    """
    U = _as_set(U)
    m = U.dimension
    if _want_exact(U, eta, exact):

        if isinstance(eta, np.ndarray):
            if eta.ndim != 1:
                raise InvalidInput(f"eta: expected shape ({m},), got {eta.shape}")
            eta = eta.tolist()
        if not isinstance(eta, (list, tuple, np.ndarray)):
            raise InvalidInput(f"eta: expected a sequence of {m} numbers, got {type(eta).__name__}")
        q = _exact_query(list(eta), m, "eta")
        rows = U.exact_points if U.exact_points is not None else U.exact_rational_points()
        rational = (U.arithmetic != "algebraic") and all(is_rational(c) for c in q)
        qf = np.array([float(to_fmpq(c)) if is_rational(c) else float(c) for c in q])
        cand = float_candidates(U.points, qf) if np.all(np.isfinite(qf)) else None
        return exact_minimisers(rows, q, rational=rational, candidates=cand)
    e = _float_query(eta, m, "eta", ndim=1)
    tol = tolerances.resolve(atol, "tie_atol")
    nv = _norms(U)
    s = nv - 2.0 * (U.points @ e)
    a = int(s.argmin())
    thr = s[a] + tol * (1.0 + 2.0 * float(np.sqrt(nv.max()) * np.sqrt(e @ e)) + nv[a])
    return tuple(int(k) for k in np.flatnonzero(s <= thr))


def select_with_ties(U: ActionSet | Any, eta: Any, *, atol: float | None = None, method: Method = "auto",
                     workers: int = -1, exact: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Batched selection from phi_i of (phi_eq) and a flag for queries with several minimisers.

    Parameters
    ----------
    U
        The action set U_i.
    eta
        Queries, shape (n, m).  A float array takes the float path; with ``exact=True`` (or a
        nested list of exact numbers and an exact U) every row is decided exactly by :func:`phi`.
    atol
        Float tie tolerance (default ``tie_atol``, see the module docstring).
    method
        "auto" (brute force for at most 128 actions, else cKDTree), "brute" or "tree".
    workers
        Threads (``-1``: every core).  Results do not depend on it.
    exact
        As in :func:`phi`.

    Returns
    -------
    idx : numpy.ndarray of int, shape (n,)
        Smallest index (into ``U.points``) among the (tolerance-)minimisers, so 0 wins its ties.
    tied : numpy.ndarray of bool, shape (n,)
        True where phi_i(eta) has more than one element.

    Raises
    ------
    InvalidInput
        Wrong shape, non-finite entries, unknown ``method`` or bad ``workers``.
    """

    U = _as_set(U)
    m = U.dimension
    if method not in ("auto", "brute", "tree"):
        raise InvalidInput(f"method must be 'auto', 'brute' or 'tree', got {method!r}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or not (workers == -1 or workers >= 1):
        raise InvalidInput(f"workers must be -1 or a positive integer, got {workers!r}")
    if _want_batch_exact(U, eta, exact):
        rows = list(eta)
        idx = np.empty(len(rows), dtype=np.intp)
        tied = np.empty(len(rows), dtype=bool)
        for i, r in enumerate(rows):
            if not isinstance(r, (list, tuple, np.ndarray)):
                raise InvalidInput(f"eta[{i}]: expected a sequence of {m} numbers, got {type(r).__name__}")
            ks = phi(U, r, exact=True)
            idx[i], tied[i] = ks[0], len(ks) > 1
        return idx, tied
    e = np.ascontiguousarray(_float_query(eta, m, "eta", ndim=2))
    tol = tolerances.resolve(atol, "tie_atol")
    nv = _norms(U)
    w = resolve_workers(int(workers))
    p = U.size
    use_tree = (method == "tree" or (method == "auto" and p > _BRUTE_MAX_P)) and p >= 2
    if not use_tree:
        return brute_select(U.points, nv, e, tol, workers=w)
    def build_tree() -> Any:
        from scipy.spatial import cKDTree

        return cKDTree(U.points)

    tree = U.memo("nearest.tree", build_tree)
    return tree_select(tree, U.points, nv, e, tol, workers=w)


def _want_batch_exact(U: ActionSet, eta: Any, exact: bool | None) -> bool:
    if exact is not None:
        if not isinstance(exact, bool):
            raise InvalidInput(f"exact must be True, False or None, got {exact!r}")
        return exact
    if not U.is_exact or isinstance(eta, np.ndarray) and eta.dtype.kind in "fciub":
        return False
    try:
        return len(eta) > 0 and all(
            isinstance(r, (list, tuple, np.ndarray)) and len(r) > 0 and all(_is_exact_entry(c) for c in r)
            for r in eta
        )
    except TypeError:
        return False


def select(U: ActionSet | Any, eta: Any, *, atol: float | None = None, method: Method = "auto",
           workers: int = -1, exact: bool | None = None) -> np.ndarray:
    """Deterministic single-valued selection from phi_i of (phi_eq), batched over rows of ``eta``.

    The smallest index among the (tolerance-)minimisers is returned, so the zero action (row 0)
    wins every tie it is part of (see the module docstring for why).  Parameters as in
    :func:`select_with_ties`.

    Returns
    -------
    numpy.ndarray of int, shape (n,)
        Indices into ``U.points``.

    Examples
    --------
    >>> import numpy as np
    >>> from nnverify import action_set
    >>> U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    >>> select(U, np.array([[0.9, 0.1], [0.5, 0.0], [-0.2, -2.0]])).tolist()
    [1, 0, 4]
    """
    return select_with_ties(U, eta, atol=atol, method=method, workers=workers, exact=exact)[0]
