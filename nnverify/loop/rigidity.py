"""Rigidity of frameworks (G, p) in R^d, and positions on a circle (helpers of nnverify.loop.graphs).

The rigidity matrix R(p) in R^{M x dN} has, in row k for edge (i, j), the block p_i - p_j in
the columns of agent i and p_j - p_i in those of agent j (R(p) = D_z^T (B^T ⊗ I_d) at z of p).
With N >= d + 1, the framework is infinitesimally rigid iff rank R(p) = dN - d(d+1)/2; for
N <= d + 1 iff rank R(p) = N(N-1)/2 (complete graph, affinely independent points). A graph is
(generically) rigid iff the rank is attained at generic positions; the edges are independent
at p iff R(p) has full row rank M.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.numbers.exact import fmpq_from_float, is_rational, to_fmpq, to_sympy

from nnverify.loop._types import Graph, as_graph
from nnverify.numbers.exact import parse_coordinate

__all__ = [
    "chord_distances",
    "circle_positions",
    "edges_independent",
    "is_infinitesimally_rigid",
    "is_rigid",
    "rigidity_matrix",
    "rigidity_rank",
    "target_rank",
]


def _graph(G: object) -> "Graph":
    return as_graph(G)  # an nnverify Graph, or a networkx graph converted


def _rows(G: "Graph", positions: Any, *, name: str = "positions") -> list[list[Any]]:
    """Validate positions as N rows of one common dimension d >= 1; keep the entries."""
    if isinstance(positions, np.ndarray):
        if positions.ndim != 2:
            raise InvalidInput(f"{name}: expected shape (N, d), got {positions.shape}")
        positions = positions.tolist()
    if not isinstance(positions, (list, tuple)):
        raise InvalidInput(f"{name}: expected a list of N points, got {type(positions).__name__}")
    if len(positions) != G.n_agents:
        raise InvalidInput(f"{name}: has {len(positions)} points but the graph has {G.n_agents} agents")
    rows = []
    d = None
    for i, p in enumerate(positions):
        if isinstance(p, np.ndarray):
            p = p.tolist()
        if not isinstance(p, (list, tuple)):
            raise InvalidInput(f"{name}[{i}] is not a point (list of coordinates)")
        if d is None:
            d = len(p)
            if d < 1:
                raise InvalidInput(f"{name}[0] has no coordinates")
        if len(p) != d:
            raise InvalidInput(f"{name}[{i}] has {len(p)} coordinates but {name}[0] has {d}")
        for j, c in enumerate(p):
            if isinstance(c, bool) or c is None:
                raise InvalidInput(f"{name}[{i}][{j}] is {c!r}, not a number")
            if isinstance(c, (float, np.floating)) and not math.isfinite(float(c)):
                raise InvalidInput(f"{name}[{i}][{j}] is {c!r}, not a finite number")
        rows.append(list(p))
    return rows


def target_rank(n_agents: int, dim: int) -> int:
    """rank R(p) of an infinitesimally rigid framework of N points in R^d."""
    if n_agents >= dim + 1:
        return dim * n_agents - dim * (dim + 1) // 2
    return n_agents * (n_agents - 1) // 2


def _matrix(G: "Graph", rows: list[list[Any]]) -> list[list[Any]]:
    d = len(rows[0])
    zero = rows[0][0] * 0
    R = []
    for i, j in G.edges:
        r = [zero] * (d * G.n_agents)
        for c in range(d):
            diff = rows[i][c] - rows[j][c]
            r[d * i + c] = diff
            r[d * j + c] = -diff
        R.append(r)
    return R


def rigidity_matrix(G: "Graph", positions: Any) -> np.ndarray:
    """Float rigidity matrix R(p) in R^{M x dN} (row k: p_i - p_j at agent i, p_j - p_i at j).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> rigidity_matrix(path_graph(2), [[0.0, 0.0], [1.0, 0.0]]).tolist()
    [[-1.0, 0.0, 1.0, 0.0]]
    """
    G = _graph(G)
    rows = _rows(G, positions)
    try:
        P = np.array([[float(c) if not isinstance(c, flint.fmpq) else int(c.p) / int(c.q) for c in r] for r in rows])
    except (TypeError, ValueError):
        raise InvalidInput("positions: entries must be real numbers") from None
    return np.array(_matrix(G, P.tolist()), dtype=float).reshape(G.n_edges, -1) + 0.0  # no -0.0


def _kind(rows: list[list[Any]], exact: bool | None) -> str:
    rational = all(is_rational(c) or (hasattr(c, "is_Rational") and c.is_Rational) for r in rows for c in r)
    floats = any(isinstance(c, (float, np.floating)) for r in rows for c in r)
    if exact is None:
        return "rational" if rational else ("float" if floats else "sympy")
    if exact is False:
        return "float"
    if rational or floats and all(isinstance(c, (float, np.floating, int, flint.fmpq, Fraction)) for r in rows for c in r):
        return "rational"
    return "sympy"


def rigidity_rank(G: "Graph", positions: Any, *, exact: bool | None = None, rtol: float | None = None) -> int:
    """rank R(p).

    Parameters
    ----------
    positions : array-like (N, d)
        Floats, ints, fmpq, Fractions or sympy numbers.
    exact : bool or None, keyword-only
        ``None``: exact when every entry is rational (ints, fmpq, Fraction), float otherwise
        (sympy irrationals: exact with sympy). ``True``: exact (floats as their binary values).
        ``False``: floating-point SVD rank.
    rtol : float or None, keyword-only
        Float path only: singular values below ``rtol * s_max`` count as zero (default
        ``max(M, dN) * eps``, numpy's choice).
    """
    G = _graph(G)
    rows = _rows(G, positions)
    kind = _kind(rows, exact)
    if kind == "rational":
        q = [[to_fmpq(float(c)) if isinstance(c, np.floating) else to_fmpq(c) for c in r] for r in rows]
        return int(flint.fmpq_mat(_matrix(G, q)).rank())
    if kind == "sympy":
        import sympy as sp

        s = [[to_sympy(c) for c in r] for r in rows]
        return int(sp.Matrix(_matrix(G, s)).rank(simplify=True))
    R = rigidity_matrix(G, rows)
    if R.size == 0:
        return 0
    sv = np.linalg.svd(R, compute_uv=False)
    tol = (rtol if rtol is not None else max(R.shape) * np.finfo(float).eps) * (sv[0] if sv.size else 0.0)
    return int(np.sum(sv > tol))


def is_infinitesimally_rigid(G: "Graph", positions: Any, *, exact: bool | None = None) -> bool:
    """True iff rank R(p) = dN - d(d+1)/2 (N >= d + 1), resp. N(N-1)/2 (N <= d + 1)."""
    G = _graph(G)
    rows = _rows(G, positions)
    return rigidity_rank(G, rows, exact=exact) == target_rank(G.n_agents, len(rows[0]))


def edges_independent(G: "Graph", positions: Any, *, exact: bool | None = None) -> bool:
    """True iff R(p) has full row rank M (the edge lengths are independent at p)."""
    G = _graph(G)
    return rigidity_rank(G, positions, exact=exact) == G.n_edges


def is_rigid(
    G: "Graph",
    positions: Any = None,
    dim: int = 2,
    *,
    trials: int = 3,
    rng: np.random.Generator | int | None = None,
) -> bool:
    """Rigidity of G in R^dim: generic (positions None) or infinitesimal at ``positions``.

    Generic rigidity is decided by the exact rank of R(p) at random integer positions in
    [-2^20, 2^20]^d: a full rank at any trial proves rigidity; a deficient rank at every one of
    ``trials`` independent draws means G is not rigid except with probability at most
    (M / 2^21)^trials (Schwartz-Zippel, the minors have degree <= M).

    Parameters
    ----------
    G : Graph
    positions : array-like (N, d) or None
        With positions, return :func:`is_infinitesimally_rigid` (which implies rigidity).
    dim : int
        d, used when ``positions`` is None.
    trials : int, keyword-only
    rng : Generator, int or None, keyword-only
    """
    G = _graph(G)
    if positions is not None:
        return is_infinitesimally_rigid(G, positions)
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise InvalidInput(f"is_rigid: dim must be an integer >= 1, got {dim!r}")
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise InvalidInput(f"is_rigid: trials must be an integer >= 1, got {trials!r}")
    gen = np.random.default_rng(rng)
    target = target_rank(G.n_agents, int(dim))
    if G.n_edges < target:
        return False
    for _ in range(int(trials)):
        P = gen.integers(-(2**20), 2**20 + 1, size=(G.n_agents, int(dim)))
        q = [[int(c) for c in r] for r in P]
        if int(flint.fmpz_mat(_matrix(G, q)).rank()) == target:
            return True
    return False


def circle_positions(
    n_agents: int,
    *,
    radius: Any = 1,
    phase: float = 0.0,
    exact: bool = False,
    max_denominator: int = 1000,
) -> Any:
    """N equidistant points on a circle, p_k = r (cos(phase + 2 pi k / N), sin(...)).

    Parameters
    ----------
    n_agents : int
        N >= 1.
    radius : number, keyword-only
        r > 0 (rational when ``exact``).
    phase : float, keyword-only
    exact : bool, keyword-only
        ``False``: float array (N, 2). ``True``: rational points lying *exactly* on the circle
        of radius r (rational parametrisation ((1-t^2)/(1+t^2), 2t/(1+t^2)) with t a rational
        approximation of tan(theta/2), denominators <= ``max_denominator``), as a tuple of
        tuples of ``fmpq``; squared distances between them are then rational.
    """
    if isinstance(n_agents, bool) or not isinstance(n_agents, (int, np.integer)) or n_agents < 1:
        raise InvalidInput(f"circle_positions: n_agents must be an integer >= 1, got {n_agents!r}")
    if isinstance(max_denominator, bool) or not isinstance(max_denominator, int) or max_denominator < 1:
        raise InvalidInput(f"circle_positions: max_denominator must be an integer >= 1, got {max_denominator!r}")
    try:
        ph = float(phase)
    except (TypeError, ValueError):
        raise InvalidInput(f"circle_positions: phase must be a number, got {phase!r}") from None
    if not math.isfinite(ph):
        raise InvalidInput(f"circle_positions: phase must be finite, got {phase!r}")
    theta = ph + 2.0 * np.pi * np.arange(int(n_agents)) / int(n_agents)
    if not exact:
        r = float(radius)
        if not (r > 0 and math.isfinite(r)):
            raise InvalidInput(f"circle_positions: radius must be finite and > 0, got {radius!r}")
        return r * np.column_stack([np.cos(theta), np.sin(theta)])
    r = to_fmpq(radius) if not isinstance(radius, float) else fmpq_from_float(radius)
    if not r > 0:
        raise InvalidInput(f"circle_positions: radius must be > 0, got {radius!r}")
    out = []
    for th in theta:
        phi = math.remainder(float(th), 2 * math.pi)  # in [-pi, pi]
        sign = 1
        if abs(phi) > math.pi / 2:
            phi = phi - math.copysign(math.pi, phi)
            sign = -1
        fr = Fraction(math.tan(phi / 2)).limit_denominator(max_denominator)
        t = flint.fmpq(fr.numerator, fr.denominator)
        den = 1 + t * t
        out.append((sign * r * (1 - t * t) / den, sign * r * 2 * t / den))
    return tuple(out)


def chord_distances(G: "Graph", *, radius: Any = 1, exact: bool = False) -> Any:
    """Desired distances of agents equally spaced on a circle (the paper's formation set-up).

    For agents at p_k = r (cos(2 pi k / N), sin(2 pi k / N)), edge (i, j) has length
    d_k = 2 r sin(pi |i - j| / N).

    Parameters
    ----------
    G : Graph
    radius : number > 0, keyword-only
        r (a rational, int or numeric string when ``exact``).
    exact : bool, keyword-only
        False: float array (M,); True: tuple of sympy expressions (e.g. ``sqrt(3)``).

    Examples
    --------
    >>> from nnverify.loop.graphs import complete_graph
    >>> chord_distances(complete_graph(3), exact=True)
    (sqrt(3), sqrt(3), sqrt(3))
    """
    G = _graph(G)
    n = G.n_agents
    if not exact:
        try:
            r = float(radius)
        except (TypeError, ValueError):
            raise InvalidInput(f"chord_distances: radius must be a number, got {radius!r}") from None
        if not (r > 0 and math.isfinite(r)):
            raise InvalidInput(f"chord_distances: radius must be finite and > 0, got {radius!r}")
        return np.array([2 * r * math.sin(math.pi * abs(i - j) / n) for i, j in G.edges])
    import sympy as sp


    r = to_sympy(parse_coordinate(radius, where="chord_distances: radius"))
    if not bool(r > 0):
        raise InvalidInput(f"chord_distances: radius must be > 0, got {radius!r}")
    return tuple(sp.nsimplify(2 * r * sp.sin(sp.pi * abs(i - j) / n)) for i, j in G.edges)
