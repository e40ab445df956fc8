"""Tests of nnverify.audit (quick audit) and the `nnverify audit` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from nnverify.audit.run import run_audit
from nnverify.errors import InvalidInput

REPO = Path(__file__).resolve().parents[1]
KINDS = {"holds", "fails", "holds-under"}


@pytest.fixture(scope="module")
def quick():
    return run_audit(seed=0, quick=True, only=["lemma1", "lemma2", "lemma3", "prop1"])


@pytest.mark.slow
def test_quick_audit_verdicts(quick):
    ids = {v.id for v in quick.claims}
    assert {"lemma1", "lemma2", "lemma3", "prop1"} <= ids
    assert not quick.errors
    by = {v.id: v for v in quick.claims}
    for v in quick.claims:
        assert v.verdict in KINDS
        if v.verdict == "fails":
            assert v.counterexample
        if v.verdict == "holds-under":
            assert v.condition
    assert by["lemma1"].verdict == "holds" and by["lemma2"].verdict == "holds"
    assert by["lemma3"].verdict == "fails" and by["prop1"].verdict == "fails"
    assert by["lemma3.corrected"].verdict == "holds-under"
    assert by["prop1.corrected"].verdict == "holds"
    assert set(quick.paper_claims_fail) == {"lemma3", "prop1"}


@pytest.mark.slow
def test_audit_json_shape(quick):
    j = quick.as_json()
    assert {"claims", "seed", "version"} <= set(j)
    json.dumps(j, default=str)
    for c in j["claims"]:
        assert {"id", "statement", "verdict", "condition", "counterexample", "method"} <= set(c)


def test_seed_validation():
    with pytest.raises(InvalidInput):
        run_audit(seed=-1)
    with pytest.raises(InvalidInput):
        run_audit(seed="0")


@pytest.mark.slow
def test_cli_audit_json_exit_code():
    r = subprocess.run([sys.executable, "-m", "nnverify", "audit", "--quick", "--json", "--only", "lemma3"],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 1, r.stderr
    j = json.loads(r.stdout)
    assert j["seed"] == 0 and any(c["id"] == "lemma3" and c["verdict"] == "fails" for c in j["claims"])
    t = subprocess.run([sys.executable, "-m", "nnverify", "audit", "--quick", "--only", "lemma2"],
                       capture_output=True, text=True, cwd=REPO)
    assert t.returncode == 0 and "lemma2" in t.stdout
