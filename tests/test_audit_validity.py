"""The validity map (nnverify.audit.validity): where Lemma 3 and Proposition 1 break."""

from __future__ import annotations

import json

import pytest

from nnverify.audit import validity_map


@pytest.fixture(scope="module")
def vm():
    return validity_map(range(2, 8), restarts=2, formation_sizes=range(3, 8))


def _row(vm, fam, n):
    return next(r for r in vm.rows if r.family == fam and r.agents == n)


def test_lemma3_column_is_lambda2_at_least_one(vm):
    for r in vm.rows:
        assert r.lemma3_holds == (r.lambda2 > 1 - 1e-9) or abs(r.lambda2 - 1) < 1e-9
    assert _row(vm, "star", 6).lemma3_holds  # lambda_2 = 1 exactly: decided exactly, holds
    assert not _row(vm, "path", 4).lemma3_holds
    strip7 = _row(vm, "strip", 7)
    assert strip7.study_design and not strip7.lemma3_holds and strip7.lambda2 == pytest.approx(0.914, abs=1e-3)


def test_prop1_column(vm):
    assert all(r.prop1.startswith("holds (proved: N <= 5)") for r in vm.rows if r.agents <= 5)
    assert _row(vm, "path", 6).prop1 == "fails (certified)" and _row(vm, "path", 6).ratio_ends > 1
    assert _row(vm, "complete", 7).prop1 == "holds (proved: lambda_2 >= 1)"
    # a proven row never shows a certified violation
    assert all(max(r.ratio_uniform, r.ratio_ends) <= 1 + 1e-9 for r in vm.rows if r.prop1.startswith("holds"))


def test_formation_rows(vm):
    by = {(r.family, r.agents): r for r in vm.formation}
    # equal chords on the circle: c_2 = 0 exactly, the bound is undefined (paths, cycles, triangles)
    assert by[("path", 5)].c2_zero and by[("cycle", 6)].c2_zero and by[("strip", 3)].c2_zero
    assert by[("path", 5)].paper_bound is None and by[("path", 5)].prop2_bound.startswith("undefined")
    s7 = by[("strip", 7)]
    assert s7.study_design and not s7.c2_zero and s7.paper_bound > 0
    for r in vm.formation:
        if r.prop2_bound == "fails (certified)":
            assert r.worst_lower > r.paper_bound


def test_json(vm):
    j = json.loads(json.dumps(vm.as_json()))
    assert j["study_design"] == {"family": "strip", "agents": [3, 4, 5, 6, 7]}
    assert {"family", "agents", "lambda2", "lemma3_holds", "prop1", "ratio_uniform", "ratio_ends",
            "study_design"} <= set(j["rows"][0])


def test_validity_section_renders(vm, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from nnverify.report.doc import Document
    from nnverify.report.markdown import render_markdown
    from nnverify.report.sections import validity_section

    doc = Document("v")
    validity_section(doc, vm.as_json(), tmp_path)
    md = render_markdown(doc, base=tmp_path)
    assert "first fails (certified) at: path N = 6" in md and (tmp_path / "validity_map.png").is_file()
    assert "N = 7 has λ₂ = 0.914 < 1" in md and "The bound δ/c_2 of Proposition 2's proof" in md
