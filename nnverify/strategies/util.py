"""Private helpers of nnverify.strategies: argument checks, dyadic numbers, small geometry."""

from __future__ import annotations

import functools
from typing import Any

import flint
import numpy as np
from hypothesis import strategies as st
from hypothesis.strategies import SearchStrategy

from nnverify.errors import InvalidInput
from nnverify.loop.graphs import Graph
from nnverify.loop.graphs import is_infinitesimally_rigid


# --- argument checking ---------------------------------------------------------------------------
def _int_arg(value: Any, name: str, minimum: int, *, strategy_ok: bool = True) -> SearchStrategy[int] | int:
    if strategy_ok and isinstance(value, SearchStrategy):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidInput(f"{name} must be an integer{' or a strategy' if strategy_ok else ''}, got {value!r}")
    if value < minimum:
        raise InvalidInput(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _bounds(lo: Any, hi: Any, lo_name: str, hi_name: str, minimum: int) -> tuple[int, int]:
    lo = _int_arg(lo, lo_name, minimum, strategy_ok=False)
    hi = _int_arg(hi, hi_name, minimum, strategy_ok=False)
    if lo > hi:
        raise InvalidInput(f"{lo_name}={lo} must be <= {hi_name}={hi}")
    return lo, hi


def _choice(value: Any, name: str, allowed: tuple) -> SearchStrategy | Any:
    if isinstance(value, SearchStrategy):
        return value
    if not any(value is a for a in allowed):
        raise InvalidInput(f"{name} must be one of {allowed} (or a strategy), got {value!r}")
    return value


def _draw(draw, value: Any) -> Any:
    return draw(value) if isinstance(value, SearchStrategy) else value


# --- numbers ----------------------------------------------------------------------------------
@functools.lru_cache(maxsize=256)
def _dyadic(max_coordinate: int, denominator_bits: int) -> SearchStrategy[flint.fmpq]:
    @st.composite
    def one(draw):
        j = draw(st.integers(0, denominator_bits))
        k = draw(st.integers(-max_coordinate * 2**j, max_coordinate * 2**j))
        return flint.fmpq(k, 2**j)

    return one()


@functools.lru_cache(maxsize=256)
def _point(m: int, max_coordinate: int, bits: int) -> SearchStrategy[tuple]:
    return st.tuples(*[_dyadic(max_coordinate, bits)] * m)


def _dot(a, b):
    return sum((x * y for x, y in zip(a, b)), flint.fmpq(0))


def _det(rows: list[tuple]) -> flint.fmpq:
    return flint.fmpq_mat([list(r) for r in rows]).det()


def _relabel_orient(draw, n: int, edges: list[tuple[int, int]], random_orientation: bool) -> list[tuple[int, int]]:
    perm = draw(st.permutations(range(n)))
    out = [(perm[i], perm[j]) for i, j in edges]
    if random_orientation:
        flips = draw(st.lists(st.booleans(), min_size=len(out), max_size=len(out)))
        out = [(j, i) if f else (i, j) for (i, j), f in zip(out, flips)]
    return out


def _configuration(G: Graph, m: int, rigid: bool = False) -> SearchStrategy[tuple]:
    """Rational positions p (N x m) with p_i != p_j on every edge (infinitesimally rigid if asked)."""

    def ok(P):
        if not all(P[i] != P[j] for i, j in G.edges):
            return False
        return not rigid or is_infinitesimally_rigid(G, [list(p) for p in P])

    return st.lists(_point(m, 4, 1), min_size=G.n_agents, max_size=G.n_agents).filter(ok).map(tuple)


def _sqrt_all(d2: list[flint.fmpq], exact: bool) -> list[Any]:
    if not exact:
        return [float(np.sqrt(int(v.p) / int(v.q))) for v in d2]
    import sympy as sp

    return [sp.sqrt(sp.Rational(int(v.p), int(v.q))) for v in d2]
