"""Shared machinery of the Proposition 2 obligations (bounds-B): instances, exact re-checks.

An *instance* is a concrete formation system and state, held exactly: graph (N, edges),
rational d_k^2, rational action sets U_i (2-D here) and a rational state x. Counterexamples are
reported as JSON-friendly dicts of exact strings ("p/q") and re-checked from that dict alone by
:func:`recheck_instance` (independent of the search that found them, and of core-B: delta_i^2
is recomputed here by exact enumeration of the vertices of V_{U_i}(0)).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

Q = flint.fmpq


def qstr(q: flint.fmpq) -> str:
    return str(q.p) if q.q == 1 else f"{q.p}/{q.q}"


def qparse(s: str | int) -> flint.fmpq:
    if isinstance(s, int):
        return Q(s)
    if "/" in s:
        a, b = s.split("/")
        return Q(int(a), int(b))
    return Q(int(s))


def q_of_float(v: float, max_den: int | None = None) -> flint.fmpq:
    from fractions import Fraction

    fr = Fraction(float(v)) if max_den is None else Fraction(float(v)).limit_denominator(max_den)
    return Q(fr.numerator, fr.denominator)


@dataclass
class Instance:
    """A formation system and a state, exactly."""

    n: int
    edges: list[tuple[int, int]]
    d2: list[flint.fmpq]
    actions: list[list[list[flint.fmpq]]]  # per agent, rows (zero included)
    x: list[list[flint.fmpq]]  # N rows of 2

    def as_json(self) -> dict[str, Any]:
        return {
            "graph": {"agents": self.n, "edges": [list(e) for e in self.edges]},
            "distances_squared": [qstr(v) for v in self.d2],
            "agent_actions": [[[qstr(c) for c in row] for row in U] for U in self.actions],
            "state": [[qstr(c) for c in row] for row in self.x],
        }

    @staticmethod
    def from_json(obj: dict[str, Any]) -> "Instance":
        g = obj["graph"]
        return Instance(
            n=int(g["agents"]),
            edges=[(int(a), int(b)) for a, b in g["edges"]],
            d2=[qparse(s) for s in obj["distances_squared"]],
            actions=[[[qparse(c) for c in row] for row in U] for U in obj["agent_actions"]],
            x=[[qparse(c) for c in row] for row in obj["state"]],
        )


def exact_quantities(inst: Instance) -> dict[str, Any]:
    """e, z, y = (B ⊗ I) D_z e, ||e||^2, ||D_z e||^2, c_1, c_2^2, exactly."""
    m = len(inst.x[0])
    z, e = [], []
    for k, (i, j) in enumerate(inst.edges):
        zk = [inst.x[i][a] - inst.x[j][a] for a in range(m)]
        z.append(zk)
        e.append(sum((c * c for c in zk), Q(0)) - inst.d2[k])
    y = [[Q(0)] * m for _ in range(inst.n)]
    for k, (i, j) in enumerate(inst.edges):
        for a in range(m):
            y[i][a] += e[k] * z[k][a]
            y[j][a] -= e[k] * z[k][a]
    c1 = min(inst.d2)
    return {
        "z": z, "e": e, "y": y,
        "e_sq": sum((v * v for v in e), Q(0)),
        "dze_sq": sum((e[k] * e[k] * sum((c * c for c in z[k]), Q(0)) for k in range(len(e))), Q(0)),
        "c1": c1,
        "c2_sq": sum((v - c1 for v in inst.d2), Q(0)),
    }


def cell_rows(U: list[list[flint.fmpq]]) -> list[tuple[list[flint.fmpq], flint.fmpq]]:
    """Half-spaces <u, eta> <= ||u||^2/2 of V_U(0), one per nonzero action."""
    out = []
    for u in U:
        if any(c != 0 for c in u):
            out.append((list(u), sum((c * c for c in u), Q(0)) / 2))
    return out


def strictly_in_cell(U: list[list[flint.fmpq]], eta: list[flint.fmpq]) -> bool:
    return all(sum((a * t for a, t in zip(u, eta)), Q(0)) < b for u, b in cell_rows(U))


def in_psi(inst: Instance, y: list[list[flint.fmpq]]) -> bool:
    """Every agent's request -y_i lies in int V_{U_i}(0) (exact)."""
    return all(strictly_in_cell(U, [-c for c in y[i]]) for i, U in enumerate(inst.actions))


def exact_delta_sq(U: list[list[flint.fmpq]]) -> flint.fmpq:
    """delta^2 = max ||v||^2 over the vertices of V_U(0) (2-D, exact enumeration).

    Raises ValueError when the cell is unbounded (no vertex or a feasible direction at infinity).
    """
    rows = cell_rows(U)
    if len(U[0]) != 2:
        raise ValueError("exact_delta_sq: 2-D action sets only")
    if len(rows) < 3:
        raise ValueError("unbounded Voronoi cell: fewer than 3 nonzero actions in 2-D, (A1) fails")
    best = None
    for (a, b), (c, d) in itertools.combinations(rows, 2):
        det = a[0] * c[1] - a[1] * c[0]
        if det == 0:
            continue
        v = [(b * c[1] - a[1] * d) / det, (a[0] * d - b * c[0]) / det]
        if all(sum((p * t for p, t in zip(u, v)), Q(0)) <= h for u, h in rows):
            n2 = v[0] * v[0] + v[1] * v[1]
            best = n2 if best is None or n2 > best else best
    # boundedness: the rows' directions must not fit in a closed half-plane
    import math

    angs = sorted(math.atan2(float(u[1]), float(u[0])) for u, _ in rows)
    gaps = [angs[i + 1] - angs[i] for i in range(len(angs) - 1)] + [angs[0] + 2 * math.pi - angs[-1]]
    if best is None or max(gaps) >= math.pi - 1e-12:
        raise ValueError("unbounded Voronoi cell: (A1) fails")
    return best


def arb_sqrt_sum(values: list[flint.fmpq]) -> flint.arb:
    return sum((flint.arb(v).sqrt() for v in values), flint.arb(0))


# --- random instances ---------------------------------------------------------------------------
def triangle_set(delta: float, theta: float) -> list[list[flint.fmpq]]:
    """delta R(theta){0, (sin a, cos a)}: the section IV triangle, rounded to rationals."""
    pts = [[0.0, 0.0]] + [[np.sin(a), np.cos(a)] for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    c, s = np.cos(theta), np.sin(theta)
    out = []
    for p in pts:
        v = delta * np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])
        out.append([q_of_float(t, 10**9) for t in v])
    return out


def graph_families(quick: bool) -> list[tuple[str, int, list[tuple[int, int]]]]:
    """(name, N, edges): trees, cycles, minimally rigid, over-braced; small first."""
    fams: list[tuple[str, int, list[tuple[int, int]]]] = []

    def add(name, n, edges):
        fams.append((name, n, edges))

    sizes = (3, 4, 5) if quick else (3, 4, 5, 6, 7)
    for n in sizes:
        add(f"path{n}", n, [(i, i + 1) for i in range(n - 1)])
        add(f"star{n}", n, [(0, i) for i in range(1, n)])
        add(f"cycle{n}", n, [(i, (i + 1) % n) for i in range(n)])
        strip = [(0, 1)] + [e for v in range(2, n) for e in ((v - 2, v), (v - 1, v))]
        add(f"strip{n}", n, strip)
        if n >= 4:
            add(f"K{n}", n, [(i, j) for i in range(n) for j in range(i + 1, n)])
            add(f"strip{n}+brace", n, strip + [(0, n - 1)] if (0, n - 1) not in strip else strip)
    fams.sort(key=lambda f: (f[1], len(f[2])))
    return fams


def edge_arrays(edges: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    return np.array([e[0] for e in edges]), np.array([e[1] for e in edges])


def incidence(n: int, edges: list[tuple[int, int]]) -> np.ndarray:
    B = np.zeros((n, len(edges)))
    for k, (i, j) in enumerate(edges):
        B[i, k], B[j, k] = 1.0, -1.0
    return B


def random_shape(n: int, rng: np.random.Generator, kind: str) -> np.ndarray:
    if kind == "circle":
        ang = 2 * np.pi * np.arange(n) / n
        return np.column_stack([np.cos(ang), np.sin(ang)])
    return rng.uniform(-1.0, 1.0, size=(n, 2))
