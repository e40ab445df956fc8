"""Regenerate the example system files examples/*_system.json and examples/*_formation.json.

Run: ``.venv/bin/python examples/make_system_examples.py``. Every number is written exactly
(ints, "p/q" strings, sympy strings), so the files mean the same thing to every reader.
"""

from __future__ import annotations

from pathlib import Path

import flint

from nnverify.loop.graphs import (
    Graph,
    chord_distances,
    circle_positions,
    complete_graph,
    cycle_graph,
    triangle_strip_graph,
)
from nnverify.loop.system import make_system, save_system

HERE = Path(__file__).resolve().parent


def paper_triangle(delta: str, theta: str) -> list[list[object]]:
    """delta * R(theta) {0, (sin a, cos a) for a = 0, 2pi/3, 4pi/3} (section IV); its delta is delta."""
    import sympy as sp

    d, th = sp.sympify(delta), sp.sympify(theta)
    pts: list[list[object]] = [[0, 0]]
    for a in (sp.Integer(0), 2 * sp.pi / 3, 4 * sp.pi / 3):
        x = d * (sp.cos(th) * sp.sin(a) - sp.sin(th) * sp.cos(a))
        y = d * (sp.sin(th) * sp.sin(a) + sp.cos(th) * sp.cos(a))
        pts.append([sp.radsimp(sp.expand(x)), sp.radsimp(sp.expand(y))])
    return pts


def main() -> None:
    # 4 agents on a cycle, rational per-agent action sets (consensus)
    q = flint.fmpq
    cross = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
    diag = [[0, 0], [q(1, 2), q(1, 2)], [q(-1, 2), q(1, 2)], [q(-1, 2), q(-1, 2)], [q(1, 2), q(-1, 2)]]
    tri = [[0, 0], [2, 0], [-1, 1], [-1, -1]]
    S = make_system(cycle_graph(4), agent_actions=[cross, diag, tri, cross],
                    x0=[[0, 0], [5, 1], [3, q(-7, 2)], [-2, q(3, 2)]], name="cycle4")
    save_system(S, HERE / "cycle4_system.json")

    # the paper's Monte Carlo set-up: 7 agents on a circle, rigid triangle strip, rotated
    # triangles with delta_i summing to 1 (exact algebraic coordinates)
    deltas = ["1/10", "1/7", "1/5", "1/14", "3/20", "1/10", "33/140"]
    thetas = ["0", "pi/6", "pi/4", "pi/3", "pi/2", "2*pi/3", "5*pi/4"]
    assert sum(flint.fmpq(*map(int, d.split("/"))) for d in deltas) == 1
    x0 = [[c + q((-1) ** k * (k + 1), 40) for c in p] for k, p in enumerate(circle_positions(7, radius=3, exact=True))]
    S = make_system(triangle_strip_graph(7), agent_actions=[paper_triangle(d, t) for d, t in zip(deltas, thetas)],
                    x0=x0, name="paper7")
    save_system(S, HERE / "paper7_system.json")

    # equilateral triangle formation with unit sides, paper's triangle actions scaled by 1/10
    S = make_system(complete_graph(3), paper_triangle("1/10", "0"), distances=[1, 1, 1],
                    x0=[[0, 0], [q(11, 10), q(1, 10)], [q(1, 2), q(4, 5)]], name="triangle_formation")
    save_system(S, HERE / "triangle_formation.json")

    # 5 agents on the unit circle (rational points exactly on it), triangle strip, distances
    # d_k = sqrt of rational squared chord lengths
    P = circle_positions(5, exact=True, max_denominator=50)
    G = triangle_strip_graph(5)
    d2 = [sum(((a - b) ** 2 for a, b in zip(P[i], P[j])), q(0)) for i, j in G.edges]
    dist = [f"sqrt({int(v.p)}/{int(v.q)})" for v in d2]
    x0 = [[c + q(1, 20) * ((k + j) % 3 - 1) for j, c in enumerate(p)] for k, p in enumerate(P)]
    S = make_system(G, [[c / 20 for c in r] for r in [[q(v) for v in row] for row in cross]],
                    distances=dist, x0=x0, name="strip5_formation")
    save_system(S, HERE / "strip5_formation.json")

    # the paper's formation set-up (Fig. 3): 4 agents whose desired shape is the square
    # inscribed in the unit circle, triangle strip (minimally rigid), rotated triangles with
    # delta_i summing to 1, initial state near the circle
    G = triangle_strip_graph(4)
    x0 = [[c + q((-1) ** (k + j) * (k + 2), 50) for j, c in enumerate(p)]
          for k, p in enumerate(circle_positions(4, exact=True))]
    S = make_system(G, agent_actions=[paper_triangle(d, t) for d, t in
                                      zip(["1/4", "1/5", "3/10", "1/4"], ["pi/12", "pi/2", "5*pi/6", "pi"])],
                    distances=list(chord_distances(G, exact=True)), x0=x0, name="paper4_formation")
    save_system(S, HERE / "paper4_formation.json")

    # K_{3,3} with alternating sides on the regular hexagon of radius 1: generically minimally
    # rigid (9 = 2*6 - 3 edges), but the desired shape lies on a conic and is infinitesimally
    # flexible (rank R(p) = 8): a formation whose desired shape is not infinitesimally rigid.
    # Chords are 1 (neighbours) and 2 (opposite), so all distances are rational.
    G = Graph(6, [(i, j) for i in (0, 2, 4) for j in (1, 3, 5)])
    d = chord_distances(G, exact=True)
    x0 = [[c + q((-1) ** (k + j), 20) for j, c in enumerate(p)] for k, p in enumerate(circle_positions(6, exact=True))]
    S = make_system(G, [[c / 10 for c in r] for r in [[q(v) for v in row] for row in cross]],
                    distances=list(d), x0=x0, name="k33_circle_formation")
    save_system(S, HERE / "k33_circle_formation.json")


if __name__ == "__main__":
    main()
