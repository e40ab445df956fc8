"""The Hypothesis strategies of :mod:`nnverify.strategies` (see the package docstring for the
conventions: keyword-only parameters, eager bound checks, dyadic coordinates that are the same
points in float and exact form, shrinking towards small systems).

Usage::

    from nnverify import strategies as nst
"""

from __future__ import annotations

from typing import Any

import flint
import numpy as np

try:
    from hypothesis import strategies as st
    from hypothesis.strategies import SearchStrategy
except ImportError as exc:  # pragma: no cover
    raise ImportError("nnverify.strategies needs Hypothesis (pip install hypothesis)") from exc

from nnverify.strategies.util import (
    _bounds,
    _choice,
    _configuration,
    _det,
    _dot,
    _draw,
    _dyadic,
    _int_arg,
    _point,
    _relabel_orient,
    _sqrt_all,
)
from nnverify.geometry.actionset import ActionSet, action_set
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import Graph
from nnverify.loop.system import System
from nnverify.strategies.psi import check_consensus_system, state_in_psi
from nnverify.loop.system import make_system
from nnverify.numbers.exact import to_fmpq

__all__ = [
    "action_sets",
    "connected_graphs",
    "consensus_psi_states",
    "initial_states",
    "paper_action_sets",
    "rigid_graphs",
    "systems",
]


# --- action sets ------------------------------------------------------------------------------
def action_sets(
    *,
    dimension: int | SearchStrategy[int] = 2,
    min_size: int = 2,
    max_size: int = 8,
    satisfies_a1: bool | None | SearchStrategy = True,
    exact: bool | SearchStrategy[bool] = True,
    max_coordinate: int = 4,
    denominator_bits: int = 2,
) -> SearchStrategy[ActionSet]:
    """Finite action sets U = {0, u_1, ..., u_p} of (A1).

    Parameters
    ----------
    dimension : int >= 1, or strategy
        m.
    min_size, max_size : int
        Bounds on card(U), the number of distinct actions with zero included (min_size >= 1).
        With ``satisfies_a1=True`` at least m + 2 actions are needed (a simplex around 0), and
        the lower bound is raised to that.
    satisfies_a1 : True, False, None, or strategy
        True: 0 in int conv(U) (built constructively: a simplex with 0 in its interior, as a
        strictly positive combination of m + 1 affinely independent points, plus free points).
        False: every point lies in a closed half-space {u : <c, u> <= 0}, c != 0 (points on
        its boundary hyperplane are allowed, so near-misses occur). None: unconstrained.
    exact : bool or strategy
        True: a rational :class:`ActionSet` (``arithmetic == "rational"``); False: the same
        points as a float set.
    max_coordinate : int >= 1
        Bound on |coordinate| of the free points; the vertex v_0 of the simplex around 0 may
        reach 2 * m * max_coordinate (and, when the dyadic space is too small to hold
        ``min_size`` points, multiples of a drawn point are added).
    denominator_bits : int >= 0
        Coordinates are k / 2^j with j <= denominator_bits.

    Examples
    --------
    >>> from hypothesis import given
    >>> @given(action_sets(dimension=2, satisfies_a1=True))
    ... def test(U):
    ...     assert U.size >= 4
    >>> test()
    """
    dimension = _int_arg(dimension, "dimension", 1)
    lo, hi = _bounds(min_size, max_size, "min_size", "max_size", 1)
    satisfies_a1 = _choice(satisfies_a1, "satisfies_a1", (True, False, None))
    exact = _choice(exact, "exact", (True, False))
    K = _int_arg(max_coordinate, "max_coordinate", 1, strategy_ok=False)
    bits = _int_arg(denominator_bits, "denominator_bits", 0, strategy_ok=False)
    if satisfies_a1 is True and isinstance(dimension, int) and hi < dimension + 2:
        raise InvalidInput(
            f"max_size={hi} is too small for satisfies_a1=True in dimension {dimension}: (A1) needs "
            f"at least m + 2 = {dimension + 2} actions (zero and a simplex around it)"
        )

    @st.composite
    def build(draw):
        m = _draw(draw, dimension)
        if isinstance(m, bool) or not isinstance(m, int) or m < 1:
            raise InvalidInput(f"dimension drew {m!r}; it must be an integer >= 1")
        a1 = _draw(draw, satisfies_a1)
        ex = _draw(draw, exact)
        least = max(lo, m + 2) if a1 is True else lo
        if least > hi:
            raise InvalidInput(f"max_size={hi} is too small for (A1) in dimension {m} (needs {m + 2})")
        size = draw(st.integers(least, hi))
        zero = tuple(flint.fmpq(0) for _ in range(m))
        pts: list[tuple] = [zero]
        if a1 is True:
            # w_1..w_m linearly independent, v_0 = -sum c_j w_j with c_j in {1, 2}: 0 is a strictly
            # positive convex combination of the affinely independent v_0, w_1, ..., w_m
            W = draw(st.lists(_point(m, K, bits), min_size=m, max_size=m).filter(lambda R: _det(R) != 0))
            c = draw(st.lists(st.integers(1, 2), min_size=m, max_size=m))
            v0 = tuple(-sum((cj * w[t] for cj, w in zip(c, W)), flint.fmpq(0)) for t in range(m))
            pts += [tuple(w) for w in W] + [v0]
        direction = None
        if a1 is False:
            direction = draw(_point(m, K, 0).filter(lambda p: any(x != 0 for x in p)))
        attempts = 0
        while len(pts) < size and attempts < 3 * size + 5:
            attempts += 1
            u = draw(_point(m, K, bits))
            if direction is not None:
                s = _dot(direction, u)
                if s > 0:  # move u into {<c, u> <= 0} along -c by ceil(s / |c|^2) (|c|^2 integer)
                    t = flint.fmpq((s / _dot(direction, direction)).ceil())
                    u = tuple(x - t * cx for x, cx in zip(u, direction))
            if u not in pts:
                pts.append(u)
        if len(pts) < lo:
            # a small space of dyadic points is exhausted: add multiples k*b of a point b that
            # is already allowed (they stay in the half-space when a1 is False)
            if len(pts) > 1:
                b = pts[1]
            elif direction is not None:
                b = tuple(-x for x in direction)
            else:
                b = tuple(flint.fmpq(1 if t == 0 else 0) for t in range(m))
            k = 2
            while len(pts) < lo:
                cand = tuple(k * x for x in b)
                if cand not in pts:
                    pts.append(cand)
                k += 1
        rows = [list(p) for p in pts]
        if ex:
            return action_set(rows, exact=True)
        return action_set(np.array([[int(x.p) / int(x.q) for x in r] for r in rows], dtype=float), exact=False)

    return build()


def paper_action_sets(
    *,
    min_delta: float = 0.05,
    max_delta: float = 1.0,
    exact: bool = False,
) -> SearchStrategy[ActionSet]:
    """The action sets of the paper's Monte Carlo study (section IV).

    U_i = delta_i R(theta_i) {0, (sin 0, cos 0), (sin 2pi/3, cos 2pi/3), (sin 4pi/3, cos 4pi/3)}:
    an equilateral triangle of directions, rotated by theta_i and scaled so that the Voronoi
    bound of Lemma 1 is exactly delta_i (V_U(0) is the triangle with vertices at distance
    delta_i from 0).

    Parameters
    ----------
    min_delta, max_delta : float
        0 < min_delta <= max_delta; delta_i is drawn in [min_delta, max_delta].
    exact : bool
        False: float set, theta uniform in [0, 2 pi). True: exact algebraic set (sympy), theta
        a multiple of pi/12 and delta_i a dyadic rational k/64.
    """
    try:
        lo, hi = float(min_delta), float(max_delta)
    except (TypeError, ValueError):
        raise InvalidInput(f"min_delta and max_delta must be numbers, got {min_delta!r}, {max_delta!r}") from None
    if not (0 < lo <= hi < float("inf")):
        raise InvalidInput(f"need 0 < min_delta <= max_delta < inf, got min_delta={min_delta!r}, max_delta={max_delta!r}")
    if not isinstance(exact, bool):
        raise InvalidInput(f"exact must be a bool, got {exact!r}")
    if exact and int(np.floor(hi * 64)) < int(np.ceil(lo * 64)):
        raise InvalidInput(f"no dyadic k/64 lies in [min_delta, max_delta] = [{lo}, {hi}]")

    @st.composite
    def build(draw):
        if not exact:
            d = draw(st.floats(lo, hi, allow_nan=False))
            th = draw(st.floats(0, 2 * np.pi, exclude_max=True, allow_nan=False))
            a = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
            dirs = np.column_stack([np.sin(a), np.cos(a)])
            R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            return action_set(np.vstack([[0.0, 0.0], d * dirs @ R.T]), exact=False, name="paper triangle")
        import sympy as sp

        d = sp.Rational(draw(st.integers(int(np.ceil(lo * 64)), int(np.floor(hi * 64)))), 64)
        th = sp.pi * draw(st.integers(0, 23)) / 12
        pts = [[0, 0]]
        for a in (sp.Integer(0), 2 * sp.pi / 3, 4 * sp.pi / 3):
            u = (sp.sin(a), sp.cos(a))
            pts.append([sp.nsimplify(d * (sp.cos(th) * u[0] - sp.sin(th) * u[1])),
                        sp.nsimplify(d * (sp.sin(th) * u[0] + sp.cos(th) * u[1]))])
        return action_set(pts, exact=True, name="paper triangle")

    return build()


# --- graphs --------------------------------------------------------------------------------------
def connected_graphs(
    *,
    min_agents: int = 2,
    max_agents: int = 8,
    max_extra_edges: int | None = None,
    random_orientation: bool = True,
) -> SearchStrategy[Graph]:
    """Connected simple graphs with N in [min_agents, max_agents].

    A random spanning tree (each new agent attaches to an earlier one) plus extra edges, with
    agents relabelled by a random permutation and, optionally, each edge's orientation (which
    fixes the sign of z_k) drawn at random. Shrinks towards paths/stars on few agents.

    Parameters
    ----------
    min_agents, max_agents : int
        2 <= min_agents <= max_agents.
    max_extra_edges : int or None
        Bound on the edges beyond the spanning tree (None: up to the complete graph).
    random_orientation : bool
    """
    lo, hi = _bounds(min_agents, max_agents, "min_agents", "max_agents", 2)
    if max_extra_edges is not None:
        _int_arg(max_extra_edges, "max_extra_edges", 0, strategy_ok=False)
    if not isinstance(random_orientation, bool):
        raise InvalidInput(f"random_orientation must be a bool, got {random_orientation!r}")

    @st.composite
    def build(draw):
        n = draw(st.integers(lo, hi))
        edges = [(draw(st.integers(0, v - 1)), v) for v in range(1, n)]
        present = {frozenset(e) for e in edges}
        rest = [(i, j) for i in range(n) for j in range(i + 1, n) if frozenset((i, j)) not in present]
        cap = len(rest) if max_extra_edges is None else min(len(rest), max_extra_edges)
        if rest and cap:
            edges += draw(st.lists(st.sampled_from(rest), unique=True, max_size=cap))
        return Graph(n, _relabel_orient(draw, n, edges, random_orientation))

    return build()


def rigid_graphs(
    *,
    min_agents: int = 2,
    max_agents: int = 8,
    dim: int = 2,
    minimal: bool = True,
    random_orientation: bool = True,
) -> SearchStrategy[Graph]:
    """Generically rigid graphs in R^dim (Henneberg constructions), N in [min_agents, max_agents].

    Starts from the complete graph on min(N, dim + 1) agents and adds agents one at a time by a
    Henneberg type-I step (join the new agent to ``dim`` existing agents) or a type-II step
    (remove an edge (a, b), join the new agent to a, b and dim - 1 others). Both steps preserve
    generic rigidity, and with ``minimal=True`` the edge count stays dim*N - dim(dim+1)/2
    (Laman's 2N - 3 in the plane). With ``minimal=False`` extra edges are added (adding edges
    keeps rigidity). Agents are relabelled at random.

    Parameters
    ----------
    min_agents, max_agents : int
        2 <= min_agents <= max_agents.
    dim : int >= 1
    minimal : bool
    random_orientation : bool
    """
    lo, hi = _bounds(min_agents, max_agents, "min_agents", "max_agents", 2)
    d = _int_arg(dim, "dim", 1, strategy_ok=False)
    for name, v in (("minimal", minimal), ("random_orientation", random_orientation)):
        if not isinstance(v, bool):
            raise InvalidInput(f"{name} must be a bool, got {v!r}")

    @st.composite
    def build(draw):
        n = draw(st.integers(lo, hi))
        k0 = min(n, d + 1)
        edges = [(i, j) for i in range(k0) for j in range(i + 1, k0)]
        for v in range(k0, n):
            if draw(st.booleans()) and edges:  # type II: edge split
                a, b = edges.pop(draw(st.integers(0, len(edges) - 1)))
                others = [u for u in range(v) if u not in (a, b)]
                extra = draw(st.lists(st.sampled_from(others), unique=True, min_size=d - 1, max_size=d - 1)) if d > 1 else []
                edges += [(a, v), (b, v)] + [(u, v) for u in extra]
            else:  # type I: vertex addition
                nb = draw(st.lists(st.integers(0, v - 1), unique=True, min_size=d, max_size=d))
                edges += [(u, v) for u in sorted(nb)]
        if not minimal:
            present = {frozenset(e) for e in edges}
            rest = [(i, j) for i in range(n) for j in range(i + 1, n) if frozenset((i, j)) not in present]
            if rest:
                edges += draw(st.lists(st.sampled_from(rest), unique=True, max_size=len(rest)))
        return Graph(n, _relabel_orient(draw, n, edges, random_orientation))

    return build()


# --- systems and states --------------------------------------------------------------------------
def systems(
    *,
    problem: str = "consensus",
    min_agents: int = 2,
    max_agents: int = 6,
    dimension: int = 2,
    graphs: SearchStrategy[Graph] | None = None,
    actions: SearchStrategy[ActionSet] | None = None,
    shared_actions: bool | None = None,
    exact: bool = True,
    realizable: bool = True,
    rigid_shape: bool = False,
    with_x0: bool | str = False,
) -> SearchStrategy[Any]:
    """Whole systems :class:`~nnverify.loop.system.System` for the consensus or the formation law.

    Parameters
    ----------
    problem : {"consensus", "formation"}
        Formation systems carry desired distances d_k > 0.
    min_agents, max_agents : int
        Bounds on N (ignored when ``graphs`` is given).
    dimension : int >= 1
        m.
    graphs : strategy of Graph or None
        Default: :func:`connected_graphs` (consensus), :func:`rigid_graphs` in dimension m
        (formation).
    actions : strategy of ActionSet or None
        Default: ``action_sets(dimension=m, satisfies_a1=True, exact=exact, max_size=7)``.
    shared_actions : bool or None
        True: one set for every agent; False: one drawn set per agent; None: either.
    exact : bool
        Exact rational action sets, distances and x0 (else floats of the same values).
    realizable : bool
        Formation only. True: d_k = ||p_i - p_j|| for a drawn configuration p with rational
        coordinates (so a desired shape exists; d_k are square roots of rationals, exact as
        sympy). False: arbitrary positive rational d_k (the shape may not exist).
    rigid_shape : bool
        Formation with ``realizable`` only. A generically rigid graph can still be
        infinitesimally flexible at the drawn configuration p (collinear points, or e.g.
        K_{3,3} on a conic); True keeps only configurations at which (G, p) is infinitesimally
        rigid (rank R(p) = mN - m(m+1)/2, checked exactly), as local results such as
        Proposition 2 need.
    with_x0 : bool or "shape"
        True: attach an initial state drawn by :func:`initial_states` (formation: within 1 per
        coordinate of the drawn configuration when ``realizable``). "shape" (formation with
        ``realizable``): x0 is the drawn configuration p itself, so e(x0) = 0 exactly.
    """
    if problem not in ("consensus", "formation"):
        raise InvalidInput(f"problem must be 'consensus' or 'formation', got {problem!r}")
    lo, hi = _bounds(min_agents, max_agents, "min_agents", "max_agents", 2)
    m = _int_arg(dimension, "dimension", 1, strategy_ok=False)
    for name, v in (("exact", exact), ("realizable", realizable), ("rigid_shape", rigid_shape)):
        if not isinstance(v, bool):
            raise InvalidInput(f"{name} must be a bool, got {v!r}")
    if not (isinstance(with_x0, bool) or with_x0 == "shape"):
        raise InvalidInput(f"with_x0 must be True, False or 'shape', got {with_x0!r}")
    if with_x0 == "shape" and not (problem == "formation" and realizable):
        raise InvalidInput("with_x0='shape' needs problem='formation' and realizable=True")
    if shared_actions not in (True, False, None):
        raise InvalidInput(f"shared_actions must be True, False or None, got {shared_actions!r}")
    for name, v in (("graphs", graphs), ("actions", actions)):
        if v is not None and not isinstance(v, SearchStrategy):
            raise InvalidInput(f"{name} must be a Hypothesis strategy or None, got {type(v).__name__}")
    if graphs is None:
        graphs = (connected_graphs(min_agents=lo, max_agents=hi) if problem == "consensus"
                  else rigid_graphs(min_agents=lo, max_agents=hi, dim=m))
    if actions is None:
        actions = action_sets(dimension=m, satisfies_a1=True, exact=exact, max_size=max(7, m + 2))

    @st.composite
    def build(draw):

        G = draw(graphs)
        shared = draw(st.booleans()) if shared_actions is None else shared_actions
        if shared:
            kw: dict[str, Any] = {"actions": draw(actions)}
        else:
            kw = {"agent_actions": [draw(actions) for _ in range(G.n_agents)]}
        dim = (kw["actions"] if shared else kw["agent_actions"][0]).dimension
        shape = None
        if problem == "formation":
            if realizable:
                shape = draw(_configuration(G, dim, rigid_shape))
                d2 = [sum(((a - b) ** 2 for a, b in zip(shape[i], shape[j])), flint.fmpq(0)) for i, j in G.edges]
                kw["distances"] = _sqrt_all(d2, exact)
            else:
                q = draw(st.lists(_dyadic(4, 2).filter(lambda v: v > 0), min_size=G.n_edges, max_size=G.n_edges))
                kw["distances"] = q if exact else [int(v.p) / int(v.q) for v in q]
        S = make_system(G, kw.pop("actions", None), **kw)
        if with_x0 == "shape":
            S = S.with_x0([list(p) for p in shape] if exact else [[int(c.p) / int(c.q) for c in p] for p in shape])
        elif with_x0:
            x0 = draw(initial_states(S, exact=exact, center=shape, radius=1 if shape is not None else None))
            S = S.with_x0(x0)
        return S

    return build()


def initial_states(
    system: Any,
    *,
    exact: bool = False,
    max_magnitude: int = 10,
    center: Any = None,
    radius: Any = None,
    denominator_bits: int = 3,
) -> SearchStrategy[Any]:
    """Initial states x(0) of shape (N, m) for ``system``.

    Parameters
    ----------
    system : System
    exact : bool
        True: a tuple of N tuples of ``fmpq`` (for the ``*_exact`` functions and the exact
        simulator); False: a float ``numpy.ndarray`` (N, m) of the same kind of values.
    max_magnitude : int >= 1
        |coordinate| bound when ``center`` is None.
    center : array-like (N, m) or None
        Draw x = center + offset with |offset coordinates| <= ``radius``.
    radius : number > 0 or None
        Required with ``center``.
    denominator_bits : int >= 0
        Coordinates (offsets) are k / 2^j with j <= denominator_bits.
    """

    if not isinstance(system, System):
        raise InvalidInput(f"system must be an nnverify System, got {type(system).__name__}")
    if not isinstance(exact, bool):
        raise InvalidInput(f"exact must be a bool, got {exact!r}")
    K = _int_arg(max_magnitude, "max_magnitude", 1, strategy_ok=False)
    bits = _int_arg(denominator_bits, "denominator_bits", 0, strategy_ok=False)
    n, m = system.n_agents, system.dimension
    base = None
    if center is not None:

        if radius is None:
            raise InvalidInput("initial_states: radius is required with center")
        rows = center.tolist() if isinstance(center, np.ndarray) else center
        if len(rows) != n or any(len(r) != m for r in rows):
            raise InvalidInput(f"initial_states: center must have shape (N, m) = ({n}, {m})")
        base = [[to_fmpq(c) for c in r] for r in rows]
        try:
            r = to_fmpq(radius)
        except InvalidInput:
            raise InvalidInput(f"initial_states: radius must be a rational number > 0, got {radius!r}") from None
        if not r > 0:
            raise InvalidInput(f"initial_states: radius must be > 0, got {radius!r}")
        K_off = r
    elif radius is not None:
        raise InvalidInput("initial_states: radius is only meaningful with center")

    @st.composite
    def build(draw):
        if base is None:
            rows = [[draw(_dyadic(K, bits)) for _ in range(m)] for _ in range(n)]
        else:
            rows = []
            for i in range(n):
                row = []
                for t in range(m):
                    j = draw(st.integers(0, bits))
                    lim = int((K_off * 2**j).floor())
                    row.append(base[i][t] + flint.fmpq(draw(st.integers(-lim, lim)), 2**j))
                rows.append(row)
        if exact:
            return tuple(tuple(r) for r in rows)
        return np.array([[int(c.p) / int(c.q) for c in r] for r in rows], dtype=float)

    return build()


def consensus_psi_states(
    system: Any,
    *,
    exact: bool = True,
    boundary_bias: bool = True,
    max_magnitude: int = 10,
) -> SearchStrategy[Any]:
    """States x in the consensus invariant set Psi of the proof of Proposition 1.

    Psi = {x : eta_i = -((L ⊗ I_m) x)_i in int V_{U_i}(0) for every agent i}, i.e. every
    agent's nearest action is 0 and is unique. These are the equilibria of (eq:cl_nnc_x) that a
    bound on ||z|| must cover, and that random simulations rarely reach near the boundary of
    Psi. In eta-coordinates Psi is the product of the open Voronoi cells intersected with the
    zero-sum subspace; a state is drawn as eta = f s* a along a random zero-sum direction a, with
    s* the exit parameter of the ray and f in (0, 1), then x solves L x = -eta exactly and is
    translated along the consensus manifold. Every point of Psi has this form (take a = eta(x),
    f = 1 / s*(a)); the strategy draws a among dyadic directions and f among k / 1024 and
    1 - 2^-40, so its draws come arbitrarily close to every point of Psi, boundary included.

    Parameters
    ----------
    system : System
        Connected graph; action sets satisfying (A1) (otherwise the cells are unbounded and s*
        is capped so that |eta| stays moderate).
    exact : bool
        True: tuple of N tuples of ``fmpq``, in Psi exactly (checked by construction for
        rational sets; algebraic sets are re-checked with :func:`nnverify.loop.system.in_psi` with ``exact=True``).
        False: the float rounding of such a state (near the boundary of Psi the rounding may
        leave it).
    boundary_bias : bool
        Also draw f = 1 - 2^-40, states within a relative 1e-12 of the boundary of Psi.
    max_magnitude : int >= 1
        Bound on the translation coordinates and on the direction coordinates.
    """

    S = check_consensus_system(system)
    for name, v in (("exact", exact), ("boundary_bias", boundary_bias)):
        if not isinstance(v, bool):
            raise InvalidInput(f"{name} must be a bool, got {v!r}")
    K = _int_arg(max_magnitude, "max_magnitude", 1, strategy_ok=False)
    n, m = S.n_agents, S.dimension
    fracs = st.integers(1, 2**10 - 1).map(lambda k: flint.fmpq(k, 2**10))
    if boundary_bias:
        fracs = st.one_of(fracs, st.just(1 - flint.fmpq(1, 2**40)))
    cap = flint.fmpq(K * 10)

    @st.composite
    def build(draw):
        a = [[draw(_dyadic(K, 2)) for _ in range(m)] for _ in range(n)]
        f = draw(fracs)
        shift = [draw(_dyadic(K, 2)) for _ in range(m)]
        x = state_in_psi(S, a, f, shift, cap=cap)
        if x is None:  # pragma: no cover - exact re-check failed after retries (algebraic sets)
            from hypothesis import reject

            reject()
        if exact:
            return tuple(tuple(r) for r in x)
        return np.array([[int(c.p) / int(c.q) for c in r] for r in x], dtype=float)

    return build()
