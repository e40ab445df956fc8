"""The sparse engine's one-system path (all sliding groups in one banded system) and bit codes.

The path relies on two claims: the sliding equations of all groups form one block-diagonal
system whose solution restricted to a group is that group's own (groups are not adjacent), so
pivoting all groups at once follows each group's own sequence of supports; and the bit-code
reductions equal the boolean ones.  Both are checked against the per-group code and the scalar
reference (engine="dense"), event for event.  (The cases the path declines -- singular
systems, the whole graph sliding -- are covered by test_sim_sparse's singular-system test,
which sees the per-group code's scalar fallback.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_sim_sparse import _same_run, _system

from nnverify.loop import sim_api, sim_sparse
from nnverify.loop.graphs import triangle_strip_graph
from nnverify.loop.sim_sparse_bits import RowCodes
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions


def _run(S, seed, *, global_system: bool, monkeypatch, **kw):
    """simulate(engine="sparse") with the one-system path on or off; (result, trace stats)."""
    stats = {}

    def spy(*a, **k):
        tr = sim_sparse.run_sparse(*a, **k)
        stats.update(tr.stats)
        return tr

    monkeypatch.setattr(sim_sparse, "GLOBAL_SYSTEM", global_system)
    monkeypatch.setattr(sim_api, "run_sparse", spy)
    r = simulate(S, rng=seed, t_end=math.inf, engine="sparse", **kw)
    return r, stats


@pytest.mark.parametrize("family", ("strip", "path", "cycle", "henneberg"))
@pytest.mark.parametrize("seed", range(3))
def test_one_system_path_is_used_and_equals_the_per_group_code(family, seed, monkeypatch):
    S = _system(family, 12, seed)
    a, sa = _run(S, seed, global_system=False, monkeypatch=monkeypatch)
    b, sb = _run(S, seed, global_system=True, monkeypatch=monkeypatch)
    assert sa["global_events"] == 0 and sb["global_events"] > 0, "the one-system path was not exercised"
    _same_run(a, b)
    _same_run(simulate(S, rng=seed, t_end=math.inf, engine="dense"), b)


def test_several_groups_pivot_each_on_its_own_violation(monkeypatch):
    """Equal small radii on a long strip: many separate sliding groups at once, several of them
    inconsistent at the same event (the per-group pivot selection by component labels)."""
    import nnverify.loop.sim_sparse_global as sg

    calls = []
    orig = sg.GlobalSystem.labels
    monkeypatch.setattr(sg.GlobalSystem, "labels", lambda self, free: calls.append(1) or orig(self, free))
    N = 40
    S = make_system(triangle_strip_graph(N), agent_actions=[triangle_actions(1.0 / N, 0.0)] * N)
    for seed in range(2):
        a, _ = _run(S, seed, global_system=False, monkeypatch=monkeypatch)
        b, sb = _run(S, seed, global_system=True, monkeypatch=monkeypatch)
        assert sb["global_events"] > 0
        _same_run(a, b)
    assert calls, "no event had violations in several agents: the test lost its purpose"


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(family=st.sampled_from(("path", "cycle", "strip", "henneberg")), N=st.integers(4, 14),
       seed=st.integers(0, 10 ** 6), kind=st.sampled_from(("triangle", "equal", "cross")))
def test_one_system_path_equals_the_dense_engine_property(family, N, seed, kind):
    S = _system(family, N, seed, kind)
    _same_run(simulate(S, rng=seed, t_end=math.inf, engine="dense"),
              simulate(S, rng=seed, t_end=math.inf, engine="sparse"))


def test_cut_runs_agree_with_the_per_group_code(monkeypatch):
    S = _system("strip", 20, 3)
    full, _ = _run(S, 3, global_system=True, monkeypatch=monkeypatch)
    for kw in ({"max_events": max(1, full.n_events // 3)},):
        a, _ = _run(S, 3, global_system=False, monkeypatch=monkeypatch, **kw)
        b, _ = _run(S, 3, global_system=True, monkeypatch=monkeypatch, **kw)
        assert a.status == b.status == "max_events"
        _same_run(a, b)


@given(p=st.integers(1, 16), rows=st.integers(0, 40), seed=st.integers(0, 2 ** 32 - 1))
def test_row_codes_equal_the_boolean_reductions(p, rows, seed):
    rng = np.random.default_rng(seed)
    M = rng.random((rows, p)) < rng.random()
    rc = RowCodes(p)
    c = rc.code(M)
    assert np.array_equal(rc.pop[c], M.sum(axis=1))
    nz = M.any(axis=1)
    assert np.array_equal(rc.low[c][nz], np.argmax(M, axis=1)[nz])
    assert np.array_equal(rc.mask(c), M)
    Q = rng.random((rows, p)) < 0.5
    cq = rc.code(Q)
    assert np.array_equal(cq == c, np.all(Q == M, axis=1))
    assert np.array_equal((cq & ~c) == 0, np.all(~Q | M, axis=1))
    assert np.array_equal(rc.code(M[:, ::-1][:, ::-1]), c)  # non-contiguous input


def test_row_codes_refuse_wide_sets():
    with pytest.raises(ValueError, match="at most"):
        RowCodes(17)


def test_cli_simulate_on_a_swarm_file_uses_the_sparse_engine(tmp_path, capsys, monkeypatch):
    """`nnverify simulate` on a system file of 60 agents runs the sparse engine (engine "auto")
    through the one-system path, and reports the scalar reference's run."""
    import json

    from nnverify.cli.main import main
    from nnverify.loop.system_file import load_system

    N = 60
    acts = [[float(v) for v in a] for a in triangle_actions(1.0 / N, 0.0)]
    edges = [[i, i + 1] for i in range(N - 1)] + [[i, i + 2] for i in range(N - 2)]
    path = tmp_path / "strip60.json"
    path.write_text(json.dumps({"name": "strip60", "dimension": 2, "agents": N, "edges": edges,
                                "agent_actions": [acts] * N}))
    stats = {}

    def spy(*a, **k):
        tr = sim_sparse.run_sparse(*a, **k)
        stats.update(tr.stats)
        return tr

    monkeypatch.setattr(sim_api, "run_sparse", spy)
    code = main(["simulate", str(path), "--seed", "3", "--t-end", "1e6", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and stats["global_events"] > 0
    ref = simulate(load_system(path), rng=3, t_end=1e6, engine="dense")
    assert out["reached_psi"] is True and ref.reached_psi
    assert (out["switches"], out["sliding_intervals"]) == (ref.switches, ref.sliding_intervals)
    assert out["t_reached"] == pytest.approx(ref.t_reached, rel=1e-9)
