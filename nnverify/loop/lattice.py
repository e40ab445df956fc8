"""A minimally rigid formation family on a 2-D triangular lattice patch (for large-N bounds).

The agents are the N lattice points nearest the origin of the unit triangular lattice
(a, b) -> (a + b/2, b sqrt(3)/2), taken in order of distance (ties by angle). Agent 1 is joined to
agent 0, and every later agent v to two earlier agents u, w that are lattice neighbours of v and
of each other (the earliest such pair): a Henneberg type-I vertex addition whose new triangle
(u, v, w) is an equilateral lattice triangle, so the framework at the lattice positions is
infinitesimally and minimally rigid (M = 2N - 3, every d_k = 1). Unlike the triangle strip, whose
smallest singular value of the rigidity matrix falls like N^-2, the patch's falls only about like
N^-1.2 (about 3.4e-2, 9.8e-3, 2.4e-3 at N = 100, 300, 1000), because no chain of triangles is
longer than the patch's radius ~ sqrt(N).
"""

from __future__ import annotations

import math

import numpy as np

from nnverify.errors import InvalidInput
from nnverify.loop._types import Graph, _as_index

__all__ = ["lattice_patch_graph"]

_NEIGHBOURS = ((1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1))


def _patch_points(n: int) -> list[tuple[int, int]]:
    radius = math.isqrt(n) + 2
    pts = [(a, b) for a in range(-radius, radius + 1) for b in range(-radius, radius + 1)]

    def key(p: tuple[int, int]) -> tuple[int, float]:
        a, b = p
        return a * a + a * b + b * b, math.atan2(b * math.sqrt(3) / 2, a + b / 2) % (2 * math.pi)

    return sorted(pts, key=key)[:n]


def lattice_patch_graph(n_agents: int) -> tuple[Graph, np.ndarray]:
    """The minimally rigid triangular-lattice patch on N agents and its target positions.

    Parameters
    ----------
    n_agents : int
        N >= 2.

    Returns
    -------
    (Graph, ndarray)
        The graph (M = 2N - 3 edges (u, v) with u < v, every edge a lattice edge of length 1) and
        the (N, 2) float lattice positions, agent 0 at the origin.

    Raises
    ------
    InvalidInput
        If N < 2.
    """
    n = _as_index(n_agents, where="lattice_patch_graph: n_agents")
    if n < 2:
        raise InvalidInput(f"lattice_patch_graph: n_agents must be >= 2, got {n}")
    pts = _patch_points(n)
    index = {p: i for i, p in enumerate(pts)}
    edges = [(0, 1)]
    for v in range(2, n):
        a, b = pts[v]
        near = [index[(a + da, b + db)] for da, db in _NEIGHBOURS if index.get((a + da, b + db), n) < v]
        pairs = [(max(u, w), min(u, w), max(u, w)) for u in near for w in near
                 if u < w and (pts[u][0] - pts[w][0], pts[u][1] - pts[w][1]) in _NEIGHBOURS]
        # the distance order keeps the patch convex-ish, so an earlier lattice triangle always exists
        _, u, w = min(pairs)
        edges += [(u, v), (w, v)]
    pos = np.array([[a + b / 2, b * math.sqrt(3) / 2] for a, b in pts], dtype=float)
    return Graph(n, edges), pos
