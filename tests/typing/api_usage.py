"""Type-checked (not run) use of the public API: mypy must see the real signatures, not Any.

Checked by the mypy step of .ci/run (configuration in pyproject.toml, [tool.mypy]).
"""

from __future__ import annotations

import networkx as nx
import numpy as np

import nnverify as nv


def tour() -> float:
    U: nv.ActionSet = nv.load_action_set("examples/triangle.json")
    a1: nv.A1Result = nv.check_a1(U)
    d: nv.DeltaResult = nv.delta(U, exact=True)
    G: nv.Graph = nv.as_graph(nx.cycle_graph(5))
    lam: float = nv.lambda2(nx.cycle_graph(5))
    S: nv.System = nv.load_system("examples/k3.json")
    run: nv.SimulationResult = nv.simulate(S)
    xs: np.ndarray = run.state_at(np.linspace(0.0, 1.0, 5))
    y: np.ndarray = run.y
    return lam + float(d.value) + float(a1.margin) + G.n_agents + float(xs.sum() + y.sum())
