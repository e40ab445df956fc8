"""The report's audit section: a table of verdicts, a key of evidence kinds, one card per failure."""

from __future__ import annotations

import subprocess
import sys

import pytest

from nnverify.audit import run_audit
from nnverify.report.doc import Document
from nnverify.report.markdown import render_markdown
from nnverify.report.pdf import render_pdf
from nnverify.report.sections import audit_data, audit_section


@pytest.fixture(scope="module")
def aud():
    res = run_audit(seed=0, quick=True, only=["lemma3", "prop2.dze_lower", "prop2.edot", "prop2.jdot"])
    return audit_data(res, seconds=1.0)


def test_audit_section_has_one_card_per_failure(aud, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import pypdf

    assert set(aud["failed"]) == {"lemma3", "lemma3.proof_kernel", "prop2.dze_lower", "prop2.edot"}
    assert aud["fails"] == ["lemma3"]  # false as stated: only the theorem-severity failures
    doc = Document("t")
    audit_section(doc, aud, seed=0, fig_dir=tmp_path)
    md = render_markdown(doc, base=tmp_path)
    for cid in aud["failed"]:
        assert f"### {cid}: " in md, cid
        assert (tmp_path / "audit_scripts" / f"{cid.replace('.', '_')}.py").is_file()
    assert "### prop2.jdot" not in md  # holds: in the table, no card
    assert "**exhaustive search**" in md and "target_positions" in md and "severity slip" in md
    assert md.count("![Report figure") == 4
    script = tmp_path / "audit_scripts" / "prop2_dze_lower.py"
    r = subprocess.run([sys.executable, "-I", str(script)], capture_output=True, text=True, timeout=60, check=False)
    assert r.stdout.strip().splitlines()[-1] == "VIOLATED"
    render_pdf(doc, tmp_path / "a.pdf")
    text = " ".join(" ".join(p.extract_text() for p in pypdf.PdfReader(tmp_path / "a.pdf").pages).split())
    assert "nnverify audit --explain ID" in text and "nnverify audit --json" in text and "`" not in text
    assert "lemma3.proof_kernel" in text.split() and "||" not in text  # one notation: ‖·‖


def test_audit_section_without_audit():
    doc = Document("t")
    audit_section(doc, {"ran": False, "error": "disabled"}, seed=0)
    assert "not run" in render_markdown(doc, base=__import__("pathlib").Path("."))
