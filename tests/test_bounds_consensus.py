"""Tests of nnverify.bounds.consensus and the `nnverify bound` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.bounds.consensus import (
    BoundReport,
    compare_sqrt_with_sum,
    consensus_bounds,
    corrected_bound,
    paper_bound,
)
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import complete_graph, path_graph
from nnverify.loop.system import make_system
from nnverify.loop.system import in_psi

REPO = Path(__file__).resolve().parents[1]
SPEC_KEYS = ["problem", "agents", "edges", "dimension", "lambda2", "delta_i", "paper_bound", "corrected_bound",
             "worst_case", "witness", "paper_bound_holds"]
CROSS = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]


def _cross(k):
    s = flint.fmpq(2) ** k if k >= 0 else flint.fmpq(1, 2 ** (-k))
    return [[c * s for c in row] for row in [[flint.fmpq(a), flint.fmpq(b)] for a, b in CROSS]]


def _violating_system():
    # path of 8 agents with large cells at the ends: found by the prop1 search (proofs.prop1)
    return make_system(path_graph(8), agent_actions=[_cross(k) for k in (2, 2, 1, -3, 1, -1, 2, 3)])


def test_json_has_spec_keys_in_order_and_values():
    S = make_system(complete_graph(3), CROSS)
    j = consensus_bounds(S).as_json()
    assert list(j)[: len(SPEC_KEYS)] == SPEC_KEYS
    assert j["problem"] == "consensus" and j["agents"] == 3 and j["edges"] == 3 and j["dimension"] == 2
    assert j["lambda2"] == pytest.approx(3.0)
    assert j["delta_i"] == pytest.approx([np.sqrt(0.5)] * 3)
    assert j["paper_bound"] == pytest.approx(3 * np.sqrt(0.5))
    assert j["corrected_bound"] == pytest.approx(np.sqrt(1.5 / 3), rel=1e-8)
    assert j["worst_case"]["lower"] <= j["worst_case"]["upper"] <= j["corrected_bound"]
    assert j["worst_case"]["upper"] == pytest.approx(np.sqrt(1 / 3), rel=1e-9)
    assert j["paper_bound_holds"] is True
    assert len(j["witness"]) == 3 and "version" in j
    json.dumps(j)


def test_paper_bound_violated_is_detected_exactly():
    S = _violating_system()
    r = consensus_bounds(S, mode="fast")
    assert r.paper_bound_holds is False
    assert r.worst_case["lower"] > r.paper_bound
    assert in_psi(S, r.result.witness_exact, closed=True, exact=True)
    assert r.worst_case["lower"] <= r.corrected_bound


def test_corrected_bound_and_paper_bound_functions():
    S = make_system(path_graph(4), CROSS)
    lam2 = 2 - np.sqrt(2)
    assert paper_bound(S) == pytest.approx(4 * np.sqrt(0.5))
    c = corrected_bound(S)
    assert c >= np.sqrt(4 * 0.5 / lam2) and c == pytest.approx(np.sqrt(4 * 0.5 / lam2), rel=1e-8)


def test_compare_sqrt_with_sum_exact_ties():
    # sqrt(8) = sqrt(2) + sqrt(2): equal, decided exactly
    assert compare_sqrt_with_sum(flint.fmpq(8), [flint.fmpq(2), flint.fmpq(2)]) == 0
    assert compare_sqrt_with_sum(flint.fmpq(8) + flint.fmpq(1, 10**30), [flint.fmpq(2), flint.fmpq(2)]) == 1
    assert compare_sqrt_with_sum(flint.fmpq(8) - flint.fmpq(1, 10**30), [flint.fmpq(2), flint.fmpq(2)]) == -1


@settings(max_examples=10)
@given(st.integers(2, 6), st.lists(st.integers(-2, 2), min_size=6, max_size=6), st.sampled_from(["fast", "auto"]))
def test_enclosure_ordering_properties(n, exps, mode):
    S = make_system(path_graph(n), agent_actions=[_cross(k) for k in exps[:n]])
    r = consensus_bounds(S, mode=mode)
    wc = r.worst_case
    assert 0 <= wc["lower"] <= wc["upper"] <= r.corrected_bound * (1 + 1e-12)
    if r.paper_bound_holds is True:
        assert wc["upper"] <= r.paper_bound * (1 + 1e-12)
    if r.paper_bound_holds is False:
        assert wc["lower"] > r.paper_bound * (1 - 1e-12)


def test_bad_input():
    with pytest.raises(InvalidInput):
        consensus_bounds("system.json")
    with pytest.raises(InvalidInput):
        consensus_bounds(make_system(path_graph(2), CROSS), mode="quick")
    with pytest.raises(InvalidInput):
        corrected_bound(42)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "nnverify", *args], capture_output=True, text=True, cwd=REPO)


def _write(tmp_path, S, name="s.json"):
    from nnverify.loop.system import system_to_json

    p = tmp_path / name
    p.write_text(json.dumps(system_to_json(S)))
    return p


def test_cli_bound_exit_codes(tmp_path):
    ok = _cli("bound", str(REPO / "examples" / "k3.json"), "--json")
    assert ok.returncode == 0, ok.stderr
    j = json.loads(ok.stdout)
    assert list(j)[: len(SPEC_KEYS)] == SPEC_KEYS and j["paper_bound_holds"] is True
    bad = _write(tmp_path, _violating_system())
    r = _cli("bound", str(bad), "--json", "--mode", "fast")
    assert r.returncode == 1, r.stderr
    assert json.loads(r.stdout)["paper_bound_holds"] is False
    human = _cli("bound", str(bad), "--mode", "fast")
    assert human.returncode == 1 and "VIOLATED" in human.stdout
    missing = _cli("bound", str(tmp_path / "nope.json"))
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    (tmp_path / "broken.json").write_text("{not json")
    broken = _cli("bound", str(tmp_path / "broken.json"))
    assert broken.returncode == 2 and "Traceback" not in broken.stderr


def test_cli_bound_bad_initial_error(tmp_path):
    r = _cli("bound", str(REPO / "examples" / "triangle_formation.json"), "--problem", "formation",
             "--initial-error", "-1")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_report_type():
    assert isinstance(consensus_bounds(make_system(path_graph(2), CROSS)), BoundReport)


def test_cli_bound_exits_1_when_a1_fails(tmp_path):
    """SPEC: exit 1 when the analysis ran and something does not hold, e.g. (A1) fails."""
    import json
    import subprocess
    import sys

    p = tmp_path / "fail.json"
    p.write_text(json.dumps({"dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2]],
                             "actions": [[0, 0], [1, 0], [0, 1]]}))
    out = subprocess.run([sys.executable, "-m", "nnverify", "bound", str(p), "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert data["paper_bound_holds"] is None and data["a1_fails_for_agents"] == [0, 1, 2]
    assert "(A1) fails" in out.stderr and "Traceback" not in out.stderr


def test_cli_bound_period_adds_sampled_data_and_rejects_bad_periods():
    r = _cli("bound", str(REPO / "examples" / "k3.json"), "--json", "--period", "0.05")
    assert r.returncode == 0, r.stderr
    sd = json.loads(r.stdout)["sampled_data"]
    assert sd["period"] == 0.05 and sd["method"] == "finite-time-psi" and sd["upper"] > 0
    h = _cli("bound", str(REPO / "examples" / "k3.json"), "--period", "0.05")
    assert h.returncode == 0 and "sampled data, h = 0.05" in h.stdout
    for bad in ("0", "-1", "nan", "inf"):
        b = _cli("bound", str(REPO / "examples" / "k3.json"), "--json", "--period", bad)
        assert b.returncode == 2 and "--period" in b.stderr and "Traceback" not in b.stderr
