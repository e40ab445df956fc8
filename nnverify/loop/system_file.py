"""System files (SPEC section 3) and the API constructor behind nnverify.loop.system.make_system."""

from __future__ import annotations

import dataclasses
import json
import re
import sys
from pathlib import Path
from typing import Any

import flint
import numpy as np

from nnverify.geometry.actionset import ActionSet, action_set, parse_action_set, read_json_file
from nnverify.errors import InvalidInput
from nnverify.schemas import check_structure
from nnverify.numbers.exact import JsonDecimal, is_rational, json_repr, parse_coordinate, to_float
from nnverify.loop._types import Graph, as_graph
from nnverify.loop._values import api_number, exact_like, parse_api_state, readonly
from nnverify.loop._types import System
from nnverify.numbers.sign import exact_sign

KNOWN_KEYS = ("name", "dimension", "agents", "edges", "actions", "agent_actions", "distances", "x0")


def _warn(message: str) -> None:
    print(f"nnverify: warning: {message}", file=sys.stderr)


def _int(value: Any, where: str) -> int:
    if isinstance(value, JsonDecimal) and re.fullmatch(r"-?[0-9]+", str(value)):
        return int(value)
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    raise InvalidInput(f"{where} is {json_repr(value) if not isinstance(value, JsonDecimal) else str(value)}, not an integer")


def _set_source(U: ActionSet, source: str) -> ActionSet:
    return dataclasses.replace(U, source=source)


def _parse_set(obj: Any, *, where: str, key_path: str) -> ActionSet:
    name = None
    path = key_path
    if isinstance(obj, dict):
        if "actions" not in obj:
            raise InvalidInput(f"{where}: {key_path} is an object without an 'actions' list")
        name = obj.get("name")
        if name is not None and (not isinstance(name, str) or isinstance(name, JsonDecimal)):
            raise InvalidInput(f"{where}: {key_path}.name must be a string")
        obj, path = obj["actions"], f"{key_path}.actions"
    try:
        U = parse_action_set(obj, where=where, key_path=path, name=name)
    except InvalidInput as exc:
        msg = str(exc)
        if path not in msg:
            msg = msg.replace(f"{where}: ", f"{where}: {path}: ", 1)
            raise InvalidInput(msg) from None
        raise
    return _set_source(U, f"{where}: {key_path}")


def _positive(d: Any, where: str) -> None:
    if is_rational(d):
        if not d > 0:
            raise InvalidInput(f"{where} = {d} is not > 0 (desired distances must be positive)")
        return
    pos = exact_sign(d) > 0  # exact (field element) or certified (enclosure); Undecided otherwise
    if not pos:
        raise InvalidInput(f"{where} = {d} is not > 0 (desired distances must be positive)")


def _parse_points(obj: Any, n: int, m: int, *, where: str, key: str) -> tuple[tuple[Any, ...], ...]:
    if not isinstance(obj, list):
        raise InvalidInput(f"{where}: '{key}' must be a list of {n} points, got {json_repr(obj)}")
    if len(obj) != n:
        raise InvalidInput(f"{where}: '{key}' has {len(obj)} points but 'agents' is {n}")
    rows = []
    for i, p in enumerate(obj):
        if not isinstance(p, list):
            raise InvalidInput(f"{where}: {key}[{i}] is {json_repr(p)}, not a list of coordinates")
        if len(p) != m:
            raise InvalidInput(f"{where}: {key}[{i}] has {len(p)} coordinates but 'dimension' is {m}")
        rows.append(tuple(parse_coordinate(c, where=f"{where}: {key}[{i}][{j}]") for j, c in enumerate(p)))
    return tuple(rows)


def load_system(path: str | Path):
    """Load a system file (SPEC section 3) with exact number semantics.

    Parameters
    ----------
    path
        JSON object with ``agents`` (N), ``edges`` (pairs, edge k oriented from its first to its
        second entry), exactly one of ``actions`` (one set for all agents) and ``agent_actions``
        (N sets; each a list of points or an object with ``actions``), and optionally
        ``dimension`` (m; inferred from the action sets when absent), ``distances`` (one exact
        d_k > 0 per edge, formation), ``x0`` (N points) and ``name``.

    Returns
    -------
    System
        With exact copies ``x0_exact`` and ``distances_exact``.

    Raises
    ------
    InvalidInput
        Every violation, with a message naming the file and the entry, e.g.
        ``"sys.json: edges[2] = [1, 1] is a self-loop"``. Unknown top-level keys are ignored
        with a warning on stderr.

    Notes
    -----
    The document is checked against the shipped JSON Schema (``nnverify schema system``)
    before the exact parsing.
    """

    where = str(path)
    data = read_json_file(path)
    check_structure(data, "system", where=where, explain=lambda: _system_from_data(data, where))
    return _system_from_data(data, where)


def _system_from_data(data: Any, where: str) -> System:
    """The body of :func:`load_system` on parsed JSON (exact number semantics)."""
    if not isinstance(data, dict):
        raise InvalidInput(f"{where}: the top level must be a JSON object (SPEC section 3)")
    for k in data:
        if k not in KNOWN_KEYS:
            _warn(f"{where}: unknown key {k!r} ignored")
    for k in ("agents", "edges"):
        if k not in data:
            raise InvalidInput(f"{where}: missing the required key '{k}'")
    has_a, has_aa = "actions" in data, "agent_actions" in data
    if has_a == has_aa:
        raise InvalidInput(
            f"{where}: give exactly one of 'actions' (one set for all agents) and 'agent_actions' "
            f"(one set per agent); {'both are' if has_a else 'neither is'} present"
        )
    name = data.get("name", Path(where).stem)
    if name is not None and (not isinstance(name, str) or isinstance(name, JsonDecimal)):
        raise InvalidInput(f"{where}: 'name' must be a string, got {json_repr(name) if not isinstance(name, JsonDecimal) else 'the number ' + str(name)}")
    n = _int(data["agents"], f"{where}: 'agents'")
    if n < 2:
        raise InvalidInput(f"{where}: 'agents' must be >= 2, got {n}")
    edges_obj = data["edges"]
    if not isinstance(edges_obj, list):
        raise InvalidInput(f"{where}: 'edges' must be a list of pairs [i, j], got {json_repr(edges_obj)}")
    edges = []
    for k, e in enumerate(edges_obj):
        if not isinstance(e, list) or len(e) != 2:
            raise InvalidInput(f"{where}: edges[{k}] = {json_repr(e) if not isinstance(e, list) else e!s} is not a pair [i, j]")
        edges.append((_int(e[0], f"{where}: edges[{k}][0]"), _int(e[1], f"{where}: edges[{k}][1]")))
    graph = Graph(n, edges, where=where)
    if has_a:
        U = _parse_set(data["actions"], where=where, key_path="actions")
        sets = (U,) * n
        set_keys = ["actions"] * n
    else:
        aa = data["agent_actions"]
        if not isinstance(aa, list):
            raise InvalidInput(f"{where}: 'agent_actions' must be a list of {n} action sets, got {json_repr(aa)}")
        if len(aa) != n:
            raise InvalidInput(f"{where}: 'agent_actions' has {len(aa)} action sets but 'agents' is {n}")
        sets = tuple(_parse_set(a, where=where, key_path=f"agent_actions[{i}]") for i, a in enumerate(aa))
        set_keys = [f"agent_actions[{i}]" for i in range(n)]
    if "dimension" in data:
        m = _int(data["dimension"], f"{where}: 'dimension'")
        if m < 1:
            raise InvalidInput(f"{where}: 'dimension' must be >= 1, got {m}")
    else:
        m = sets[0].dimension
    for U, key in zip(sets, set_keys):
        if U.dimension != m:
            raise InvalidInput(f"{where}: {key} has points of dimension {U.dimension} but 'dimension' is {m}")
    distances = distances_exact = None
    if "distances" in data:
        dobj = data["distances"]
        if not isinstance(dobj, list):
            raise InvalidInput(f"{where}: 'distances' must be a list of {graph.n_edges} numbers, got {json_repr(dobj)}")
        if len(dobj) != graph.n_edges:
            raise InvalidInput(f"{where}: 'distances' has {len(dobj)} entries but there are {graph.n_edges} edges (one d_k per edge)")
        vals = []
        for k, d in enumerate(dobj):
            v = parse_coordinate(d, where=f"{where}: distances[{k}]")
            _positive(v, f"{where}: distances[{k}]")
            vals.append(v)
        distances_exact = tuple(vals)
        distances = readonly(np.array([to_float(v) for v in vals], dtype=float))
    x0 = x0_exact = None
    if "x0" in data:
        x0_exact = _parse_points(data["x0"], n, m, where=where, key="x0")
        x0 = readonly(np.array([[to_float(c) for c in r] for r in x0_exact], dtype=float).reshape(n, m))
    return System(graph, sets, m, distances, distances_exact, x0, x0_exact, name, where)


# --- API constructor ---------------------------------------------------------------------------
def _api_distances(distances: Any, M: int):
    obj = distances.tolist() if isinstance(distances, np.ndarray) and distances.dtype.kind != "O" else distances
    if isinstance(obj, np.ndarray):
        obj = list(obj)
    if not isinstance(obj, (list, tuple)) or len(obj) != M:
        raise InvalidInput(f"distances: expected {M} numbers (one d_k per edge)")
    exact = all(exact_like(c) for c in obj)
    vals = [api_number(c, f"distances[{k}]", exact) for k, c in enumerate(obj)]
    for k, v in enumerate(vals):
        if exact:
            _positive(v, f"distances[{k}]")
        elif not v > 0:
            raise InvalidInput(f"distances[{k}] = {v!r} is not > 0 (desired distances must be positive)")
    floats = readonly(np.array([to_float(v) for v in vals], dtype=float))
    return floats, (tuple(vals) if exact else None)


def build_system_api(graph: Any, actions: Any, *, agent_actions: Any, distances: Any, x0: Any, name: str | None):

    graph = as_graph(graph, "graph")  # an nnverify Graph, or a networkx graph converted (labels kept)
    n = graph.n_agents
    if (actions is None) == (agent_actions is None):
        raise InvalidInput("make_system: give exactly one of actions (shared) and agent_actions (one per agent)")
    if actions is not None:
        U = actions if isinstance(actions, ActionSet) else action_set(actions, name="actions")
        sets = (U,) * n
        keys = ["actions"] * n
    else:
        if isinstance(agent_actions, (str, bytes)) or not hasattr(agent_actions, "__len__"):
            raise InvalidInput(f"agent_actions: expected a sequence of {n} action sets")
        if len(agent_actions) != n:
            raise InvalidInput(f"agent_actions: has {len(agent_actions)} action sets but the graph has {n} agents")
        sets = tuple(a if isinstance(a, ActionSet) else action_set(a, name=f"agent_actions[{i}]") for i, a in enumerate(agent_actions))
        keys = [f"agent_actions[{i}]" for i in range(n)]
    m = sets[0].dimension
    for U, key in zip(sets, keys):
        if U.dimension != m:
            raise InvalidInput(f"{key}: has dimension {U.dimension} but {keys[0]} has dimension {m}")
    dist = dist_exact = None
    if distances is not None:
        dist, dist_exact = _api_distances(distances, graph.n_edges)
    xf = xe = None
    if x0 is not None:
        xf, xe = parse_api_state(x0, n, m, where="x0")
    if name is not None and not isinstance(name, str):
        raise InvalidInput(f"name must be a string, got {type(name).__name__}")
    return System(graph, sets, m, dist, dist_exact, xf, xe, name, None)


# --- writing -------------------------------------------------------------------------------------
def _num_json(c: Any) -> Any:
    if isinstance(c, flint.fmpq):
        return int(c.p) if int(c.q) == 1 else f"{int(c.p)}/{int(c.q)}"
    if isinstance(c, (float, np.floating)):
        return float(c)
    if isinstance(c, (int, np.integer)):
        return int(c)
    return str(c)


def _set_json(U: ActionSet) -> list[list[Any]]:
    rows = U.exact_points if U.exact_points is not None else U.points.tolist()
    return [[_num_json(c) for c in r] for r in rows]


def system_to_json(S: Any) -> dict[str, Any]:
    """SPEC section 3 JSON object of a system (exact values as exact strings/ints).

    Exact rationals are written as ints or ``"p/q"`` strings, algebraic values as sympy
    strings, binary floats as JSON numbers (re-read as the decimal their repr spells).
    """

    if not isinstance(S, System):
        raise InvalidInput(f"system_to_json: expected a System, got {type(S).__name__}")
    out: dict[str, Any] = {}
    if S.name is not None:
        out["name"] = S.name
    out["dimension"] = S.dimension
    out["agents"] = S.n_agents
    out["edges"] = [list(e) for e in S.graph.edges]
    if S.shared_actions:
        out["actions"] = _set_json(S.action_sets[0])
    else:
        out["agent_actions"] = [_set_json(U) for U in S.action_sets]
    if S.distances is not None:
        src = S.distances_exact if S.distances_exact is not None else S.distances.tolist()
        out["distances"] = [_num_json(c) for c in src]
    if S.x0 is not None:
        src = S.x0_exact if S.x0_exact is not None else S.x0.tolist()
        out["x0"] = [[_num_json(c) for c in r] for r in src]
    return out


def save_system(S: Any, path: str | Path) -> None:
    """Write ``system_to_json(S)`` to ``path``."""
    obj = system_to_json(S)
    body = ",\n".join(f" {json.dumps(k)}: {json.dumps(v)}" for k, v in obj.items())
    Path(path).write_text("{\n" + body + "\n}\n", encoding="utf-8")
