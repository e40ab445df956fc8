"""Claim cards, severities, realisability and the standalone confirmation scripts (proofs/_cards, _scripts)."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

from nnverify.audit.run import run_audit
from proofs import _cards, _scripts, lemma3, prop1, prop2_minimal
from proofs._framework import Context, Inconclusive

REPO = Path(__file__).resolve().parents[1]
FAST_FAILS = ["lemma3", "prop1", "prop2"]  # with their steps: every failing claim of the audit


@pytest.fixture(scope="module")
def audit():
    return run_audit(seed=0, quick=True, only=FAST_FAILS)


def _run(script: str) -> str:
    r = subprocess.run([sys.executable, "-I", "-c", script], capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip().splitlines()[-1]


def test_scripts_import_nothing_of_nnverify():
    for cid in _scripts.SCRIPT_IDS:
        text = _scripts.PREAMBLE + _scripts._CHECKS[cid]
        assert "nnverify" not in text and "proofs" not in text
        imports = {ln.split()[1] for ln in text.splitlines() if ln.startswith(("import ", "from "))}
        assert imports <= {"json", "math", "fractions"}, imports


@pytest.mark.slow
def test_every_failed_claim_has_a_card_with_a_confirming_script(audit):
    assert not audit.errors, audit.errors
    failed = audit.failed
    assert {"lemma3", "lemma3.proof_kernel", "prop1", "prop1.vdot", "prop1.psi", "prop2", "prop2.edot",
            "prop2.c2_positive", "prop2.lemma3_use", "prop2.dze_lower"} <= set(failed)
    for cid in failed:
        card = audit.cards[cid]
        assert card["severity"] in ("theorem", "proof-step", "slip"), cid
        assert card["quote"] and card["label"] and card["evidence"], cid
        if card["severity"] != "theorem":
            assert card["survives"], cid
        ce = card["counterexample"]
        assert isinstance(ce["agents"], int) and ce["agents"] >= 2 and ("state" in ce), cid
        assert _run(ce["script"]) == "VIOLATED", cid
    assert audit.severity("lemma3") == audit.severity("prop1") == "theorem"
    assert audit.severity("prop2.edot") == audit.severity("lemma3.proof_kernel") == "slip"
    assert audit.severity("prop2") == "proof-step"  # as stated, some delta-bar exists; delta/c_2 fails
    assert set(audit.false_theorems) == {"lemma3", "prop1"}


@pytest.mark.slow
def test_scripts_say_not_violated_on_harmless_instances(audit):
    """The scripts can fail: a non-violating variant of each instance prints NOT VIOLATED."""
    def variant(cid):
        ce = copy.deepcopy(audit.cards[cid]["counterexample"])
        ce.pop("script")
        if cid in ("lemma3", "lemma3.proof_kernel"):
            ce["state"] = [["1"]] + [["0"]] * (ce["agents"] - 1) if cid.endswith("kernel") else \
                [["0"]] * ce["agents"]
        elif cid.startswith("prop1"):
            ce["state"] = [["0", "0"]] * ce["agents"]
        elif cid == "prop2.c2_positive":
            ce.update(agents=3, edges=[[0, 1], [1, 2]], target_positions=[["0", "0"], ["1", "0"], ["3", "0"]],
                      state=[["0", "0"], ["1", "0"], ["3", "0"]])
        elif cid == "prop2.edot":
            ce["zdot"] = ["0", "1"]
        else:  # formation: the state at the targets has e = 0
            ce["state"] = ce["target_positions"]
        return _scripts.script_for(cid, ce)

    for cid in audit.failed:
        assert _run(variant(cid)) == "NOT VIOLATED", cid


@pytest.mark.slow
def test_formation_instances_are_realised_by_their_targets(audit):
    for cid in audit.failed:
        if _cards.INFO[cid].problem == "formation":
            ce = audit.cards[cid]["counterexample"]
            prop2_minimal.check_realisable(ce, cid)  # raises if not
            p = [[prop2_minimal.qparse(c) for c in r] for r in ce["target_positions"]]
            d2 = prop2_minimal.realised_d2([tuple(e) for e in ce["edges"]], p)
            if "distances_squared" in ce:
                assert [prop2_minimal.qparse(v) for v in ce["distances_squared"]] == d2


def test_unrealisable_instance_is_a_defect():
    # the triangle with d^2 = (1, 4, 3/4) violates the triangle inequality: no positions realise it
    ce = {"agents": 3, "edges": [[0, 1], [1, 2], [0, 2]], "distances_squared": ["1", "4", "3/4"],
          "target_positions": [["0", "0"], ["1", "0"], ["0", "2"]]}
    with pytest.raises(Inconclusive):
        prop2_minimal.check_realisable(ce, "t")
    ce.pop("target_positions")
    with pytest.raises(Inconclusive):
        prop2_minimal.check_realisable(ce, "t")


def test_lemma3_minimal_counterexample():
    v = lemma3.decide_lemma3(Context(seed=0, quick=True))
    ce = v.counterexample
    assert v.verdict == "fails" and ce["agents"] == 4
    assert v.details["exhausted_connected_graphs_per_N"] == {2: 1, 3: 2, 4: 6}
    for n in (2, 3):
        assert all(lemma3._lemma3_holds_on(n, g) for g in lemma3.connected_graphs(n))
    assert max(abs(int(r[0])) for r in ce["state"]) <= 2
    assert _run(_scripts.script_for("lemma3", ce)) == "VIOLATED"


def test_prop1_small_n_proof_and_minimal_instance():
    small = prop1.small_n_proof(5)
    assert small["graphs_checked"] == 1 + 2 + 6 + 21
    assert small["pinv_order_exact"] and small["tree_flow_identity"]
    cx = prop1.minimal_instance(6)
    assert cx is not None and cx["agents"] == 6
    assert cx["z_norm"] > cx["paper_bound"]
    assert prop1.minimal_instance(5) is None  # N = 5 cannot fail (the proof); the construction agrees


def test_card_without_severity_is_a_defect():
    from proofs._framework import Verdict

    v = Verdict("unknown.claim", "s", "fails", method="m", counterexample={"agents": 2})
    with pytest.raises(Inconclusive):
        _cards.build_card(v, run=False)


@pytest.mark.slow
def test_cli_explain_prints_the_card():
    r = subprocess.run([sys.executable, "-m", "nnverify", "audit", "--quick", "--explain", "prop2.dze_lower"],
                       capture_output=True, text=True, cwd=REPO, check=False)
    assert r.returncode == 1, r.stderr
    assert "severity: proof-step" in r.stdout and "target_positions" in r.stdout
    assert r.stdout.strip().splitlines()[-1].startswith("print(")  # ends with the script
    j = subprocess.run([sys.executable, "-m", "nnverify", "audit", "--quick", "--only", "prop2.edot", "--json"],
                       capture_output=True, text=True, cwd=REPO, check=False)
    claims = json.loads(j.stdout)["claims"]
    c = next(c for c in claims if c["id"] == "prop2.edot")
    assert c["severity"] == "slip" and "VIOLATED" in c["counterexample"]["script"]
    bad = subprocess.run([sys.executable, "-m", "nnverify", "audit", "--quick", "--explain", "nope"],
                         capture_output=True, text=True, cwd=REPO, check=False)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
