"""Self-stressed collinear-triangle equilibria: witness candidates for the formation worst case.

Derivation (a state of Psi with y = 0 exactly). Let p, q, s be a triangle of the graph placed on
a line with q between p and s: x_p = 0, x_q = lambda L u, x_s = L u (||u|| = 1, 0 < lambda < 1).
The edge weights

    w_pq = 1 - lambda,   w_qs = lambda,   w_ps = -lambda (1 - lambda)

are a self-stress of the three collinear points: at q, w_pq (x_q - x_p) + w_qs (x_q - x_s) =
(1 - lambda) lambda L u - lambda (1 - lambda) L u = 0; at p, w_pq (x_p - x_q) + w_ps (x_p - x_s) =
-(1 - lambda) lambda L u + lambda (1 - lambda) L u = 0; at s likewise. Extended by 0 on every other
edge, w is a self-stress of the whole framework, R(x)^T w = 0. If in addition the formation error
is e(x) = t w, then y = (B ⊗ I) D_z e = R(x)^T e = 0, so -y_i = 0 lies in int V_{U_i}(0) for every
agent ((A1)): x is an equilibrium in Psi, whatever the action sets are. With A = d_pq^2,
C = d_qs^2, P = d_ps^2 the conditions e = t w on the triangle read

    lambda^2 L^2 - A = t (1 - lambda),   (1 - lambda)^2 L^2 - C = t lambda,   L^2 - P = -t lambda (1 - lambda),

and eliminating L^2 = P - t lambda (1 - lambda) gives t = t_1(lambda) = t_2(lambda) with

    t_1 = (lambda^2 P - A) / ((1 - lambda)(1 + lambda^3)),
    t_2 = ((1 - lambda)^2 P - C) / (lambda (1 + (1 - lambda)^3)),

a single equation in lambda in (0, 1), solved by bisection on the sign changes of t_1 - t_2 over a
fixed grid (counts). Stresses of edge-disjoint triangles add (each vanishes at every vertex), so
several triangles may be collapsed at once; ||e||^2 is then the sum of their ||t w||^2. The rest of
the framework keeps its desired lengths (e_k = 0): the state is realised by trilateration with the
target lengths d^2 + e (two placed neighbours per new agent), or by Gauss-Newton when the graph has
no such order. These are critical points of J = ||e||^2 / 4 (grad_x J = R(x)^T e = y = 0): saddles
with J > 0, near which Psi holds its largest-||e|| equilibria; a few perturbed copies are polished by
the witness optimiser. Nothing here is trusted: every candidate is re-checked exactly (rational
state, strict cell membership, ||e||^2 <= r^2) by :func:`nnverify.bounds.formation_witness.exact_check`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from nnverify.bounds.formation_geom import (
    FormationData,
    error,
    gauss_newton_realisation,
)
from nnverify.bounds.formation_witness import graph_triangles, optimise
from nnverify.tolerances import (
    REALISATION_RTOL,
    STRESS_KICK,
    STRESS_POLISH_FROM,
    WITNESS_MARGIN,
)

__all__ = ["StressPoint", "collinear_stress_roots", "spawned", "stress_candidates", "stress_points"]

#: grid cells and bisection steps of the lambda equation (counts)
_GRID = 256
_BISECT = 60
#: at most this many triangle combinations are realised
_MAX_POINTS = 6
#: node budget of the search over unions of collapsed triangles
_NODES = 4000


@dataclass(frozen=True)
class StressPoint:
    """A float state x with e(x) ~ t w for a self-stress w of collinear triangles (y ~ 0)."""

    x: np.ndarray  # flat (N m)
    e_target: np.ndarray  # (M,) the designed e = sum of t w over the collapsed triangles
    triangles: tuple[tuple[int, int, int], ...]  # (p, q, s) with q the middle agent


def _t1(lam: np.ndarray | float, A: float, P: float):
    return (lam * lam * P - A) / ((1.0 - lam) * (1.0 + lam ** 3))


def _t2(lam: np.ndarray | float, C: float, P: float):
    return ((1.0 - lam) ** 2 * P - C) / (lam * (1.0 + (1.0 - lam) ** 3))


def collinear_stress_roots(A: float, C: float, P: float) -> list[tuple[float, float]]:
    """The (lambda, t) with e = t w on a collinear triangle (q middle; A, C, P as in the module doc).

    Only roots with L^2 = P - t lambda (1 - lambda) > 0 are returned.

    Examples
    --------
    >>> [(round(l, 6), round(t, 6)) for l, t in collinear_stress_roots(1.0, 1.0, 3.0)]
    [(0.5, -0.444444)]
    """
    lam = (np.arange(1, _GRID) / _GRID).astype(float)
    g = _t1(lam, A, P) - _t2(lam, C, P)
    pos = g >= 0
    out: list[tuple[float, float]] = []
    for k in np.nonzero(pos[:-1] != pos[1:])[0]:
        a, b = float(lam[k]), float(lam[k + 1])
        pa = bool(pos[k])
        for _ in range(_BISECT):
            c = 0.5 * (a + b)
            if (float(_t1(c, A, P) - _t2(c, C, P)) >= 0) == pa:
                a = c
            else:
                b = c
        root = 0.5 * (a + b)
        t = float(_t1(root, A, P))
        if P - t * root * (1.0 - root) > 0 and np.isfinite(t):
            out.append((root, t))
    return out


def _triangle_options(F: FormationData) -> list[list[tuple[np.ndarray, tuple[int, int, int]]]]:
    """Per triangle of the graph: every (e restricted to it, (p, q, s)) of its collinear self-stresses."""
    index = {(min(a, b), max(a, b)): k for k, (a, b) in enumerate(zip(F.tails.tolist(), F.heads.tolist()))}
    options = []
    for tri in graph_triangles(F):
        opts = []
        for q in tri:
            p, s = [v for v in tri if v != q]
            kpq, kqs, kps = index[(min(p, q), max(p, q))], index[(min(q, s), max(q, s))], index[(min(p, s), max(p, s))]
            for lam, t in collinear_stress_roots(float(F.d2[kpq]), float(F.d2[kqs]), float(F.d2[kps])):
                e = np.zeros(F.n_edges)
                e[kpq], e[kqs], e[kps] = t * (1.0 - lam), t * lam, -t * lam * (1.0 - lam)
                opts.append((e, (p, q, s)))
        options.append(opts)
    return options


def _combinations(F: FormationData, r: float, *,
                  budget: int = _NODES) -> list[tuple[np.ndarray, tuple[tuple[int, int, int], ...]]]:
    """Edge-disjoint unions of collapsed triangles with ||e|| <= r, largest ||e|| first.

    Depth-first over the triangles (take one of its options or none), at most ``budget`` nodes.
    """
    options = _triangle_options(F)
    found: list[tuple[np.ndarray, tuple[tuple[int, int, int], ...]]] = []
    nodes = 0
    r_sq = r * r

    def visit(t: int, e: np.ndarray, used: frozenset, picked: tuple) -> None:
        nonlocal nodes
        if nodes >= budget:
            return
        nodes += 1
        if t == len(options):
            if picked:
                found.append((e, picked))
            return
        for opt, tri in options[t]:
            support = frozenset(int(k) for k in np.nonzero(opt)[0])
            total = e + opt
            if not (support & used) and float(total @ total) <= r_sq:
                visit(t + 1, total, used | support, picked + (tri,))
        visit(t + 1, e, used, picked)

    visit(0, np.zeros(F.n_edges), frozenset(), ())
    found.sort(key=lambda c: -float(c[0] @ c[0]))
    return found


def _trilaterate(F: FormationData, l2: np.ndarray, orient: np.ndarray | None) -> np.ndarray | None:
    """Points with ||x_i - x_j||^2 = l2_k placed one agent at a time from two placed neighbours."""
    nbr: dict[int, dict[int, int]] = {i: {} for i in range(F.n)}
    for k, (a, b) in enumerate(zip(F.tails.tolist(), F.heads.tolist())):
        nbr[a][b] = k
        nbr[b][a] = k
    a0, b0 = int(F.tails[0]), int(F.heads[0])
    P = np.zeros((F.n, 2))
    P[b0] = [np.sqrt(max(l2[0], 0.0)), 0.0]
    placed = [a0, b0]
    while len(placed) < F.n:
        nxt = next(((v, [u for u in placed if u in nbr[v]]) for v in range(F.n)
                    if v not in placed and sum(u in nbr[v] for u in placed) >= 2), None)
        if nxt is None:
            return None
        v, (a, b) = nxt[0], nxt[1][:2]
        ab = P[b] - P[a]
        L = float(np.linalg.norm(ab))
        if L <= 0:
            return None
        u = ab / L
        w = np.array([-u[1], u[0]])
        s = (l2[nbr[v][a]] - l2[nbr[v][b]] + L * L) / (2.0 * L)
        h = np.sqrt(max(l2[nbr[v][a]] - s * s, 0.0))
        side = 1.0
        if orient is not None:
            ab0, av0 = orient[b] - orient[a], orient[v] - orient[a]
            side = 1.0 if ab0[0] * av0[1] - ab0[1] * av0[0] >= 0 else -1.0
        P[v] = P[a] + s * u + side * h * w
        placed.append(v)
    return P.reshape(-1)


def stress_points(F: FormationData, r: float, *, x0: np.ndarray | None = None,
                  max_points: int = _MAX_POINTS) -> list[StressPoint]:
    """Realised collinear self-stressed states with ||e|| <= r, largest designed ||e|| first (m = 2).

    Parameters
    ----------
    F : FormationData
    r : float
        Only unions with designed ||e|| <= r are realised.
    x0 : array, optional, keyword-only
        Orientation template: each trilaterated agent is put on the side of its two anchors that it
        has in ``x0`` (else on the left).
    max_points : int, keyword-only
        At most this many unions are realised (a count).
    """
    if F.m != 2:
        return []
    orient = None if x0 is None else np.asarray(x0, dtype=float).reshape(F.n, F.m)
    tol = REALISATION_RTOL * (1.0 + float(np.max(F.d2)))
    out = []
    for e, tris in _combinations(F, r)[:max_points]:
        l2 = F.d2 + e
        x = _trilaterate(F, l2, orient)
        if x is None or float(np.linalg.norm(error(F, x) - e)) > tol:
            start = x if x is not None else (np.asarray(x0, dtype=float).reshape(-1) if x0 is not None else None)
            if start is None:
                continue
            x, res = gauss_newton_realisation(replace(F, d2=l2), start)
            if not np.isfinite(res) or res > tol:
                continue
        out.append(StressPoint(x=x, e_target=e, triangles=tris))
    return out


def spawned(gen: np.random.Generator) -> np.random.Generator:
    """An independent child generator that leaves ``gen``'s own stream untouched (when it has a seed sequence)."""
    try:
        return gen.spawn(1)[0]
    except (TypeError, ValueError, AttributeError):  # a bit generator without a seed sequence
        return gen


def stress_candidates(F: FormationData, cells: list[Any], r: float, centre: np.ndarray, x0: np.ndarray | None,
                      gen: np.random.Generator, stop: float, *, points: int, kicks: int,
                      maxiter: int) -> list[np.ndarray]:
    """Float witness candidates: the realised stress points and, when the best designed one has
    STRESS_POLISH_FROM * stop <= ||e|| < stop, ``kicks`` kicked copies of each polished by
    :func:`nnverify.bounds.formation_witness.optimise` (the saddle's gradient vanishes, so the
    optimiser needs a kick to move). Counts only; the exact check decides.
    """
    pts = stress_points(F, r * (1 - WITNESS_MARGIN), x0=x0, max_points=points)
    cand = [p.x for p in pts]
    top = max((float(np.sqrt(p.e_target @ p.e_target)) for p in pts), default=0.0)
    if top >= stop or top < STRESS_POLISH_FROM * stop or kicks <= 0:
        return cand  # already enough, or too far below for a polish to bridge
    scale = STRESS_KICK * float(np.sqrt(np.max(F.d2)))
    starts = [p.x + scale * gen.standard_normal(p.x.size) for p in pts for _ in range(kicks)]
    return cand + optimise(F, cells, r, starts, margin=WITNESS_MARGIN, maxiter=maxiter, centre=centre,
                           stages=(1.0,), stop_at=stop)
