"""The PDF writer keeps commands, --flags and table cells intact (text extracted with pypdf)."""

from __future__ import annotations

import re

import pytest

from nnverify.report.doc import Document, inline_spans, plain_text, typeset
from nnverify.report.markdown import render_markdown
from nnverify.report.pdf import column_layout, render_pdf


def _text(path) -> str:
    import pypdf

    return "\n".join(p.extract_text() for p in pypdf.PdfReader(path).pages)


def _words(text: str) -> set[str]:
    return set(re.split(r"\s+", text))


def test_typeset_is_consistent_and_leaves_code_alone():
    assert typeset("||z|| <= delta/sqrt(lambda_2) in Psi") == "‖z‖ ≤ δ/√(λ₂) in Ψ"
    assert typeset("`--json` and ||e||") == "`--json` and ‖e‖"
    assert typeset("delta_sq and lambda2 stay") == "delta_sq and lambda2 stay"  # identifiers untouched
    assert inline_spans("a `b --c` **d**") == [("plain", "a "), ("code", "b --c"), ("plain", " "), ("bold", "d")]
    assert plain_text("run `nnverify audit --json`") == "run nnverify audit --json"


def test_commands_flags_and_cells_survive_the_pdf(tmp_path):
    doc = Document("Audit")
    doc.para("Counterexamples are re-checked; `nnverify audit --json` prints them and "
             "`nnverify audit --explain prop2.dze_lower` prints one card. A norm ||e|| <= delta and **bold --text**.")
    doc.bullets(["run `nnverify report --no-audit --samples 4`", "key --flag in plain text"])
    long = "lemma3.correcte" + "d"
    rows = [[long, "holds-under", "proof-step", "exhaustive search; exact check; certified enclosure"],
            ["prop2.dze_lower_corrected", "holds", "-", "symbolic proof; bounded search (examples: 150)"],
            ["prop1.psi_closed", "verdict", "theorem", "a long explanatory sentence " * 4]]
    doc.table(["claim", "verdict", "severity", "evidence"], rows, caption="verdicts")
    doc.table([f"c{k}" for k in range(9)], [[f"value_{k}_{j}" for k in range(9)] for j in range(3)])
    pdf = tmp_path / "r.pdf"
    render_pdf(doc, pdf)
    text = _text(pdf)
    flat = " ".join(text.split())
    assert "nnverify audit --json" in flat and "nnverify audit --explain prop2.dze_lower" in flat
    assert "nnverify report --no-audit --samples 4" in flat and "--flag" in flat and "bold --text" in flat
    assert "`" not in text and "**" not in text
    assert "‖e‖ ≤ δ" in flat
    words = _words(text)
    for cell in ("lemma3.corrected", "holds-under", "prop2.dze_lower_corrected", "prop1.psi_closed", "verdict",
                 "severity", "evidence", "value_8_2", "c8"):
        assert cell in words, cell  # a broken word ("verdic t") would not be a whole word
    md = render_markdown(doc, base=tmp_path)
    assert "`nnverify audit --json`" in md and "‖e‖ ≤ δ" in md


def test_column_layout_never_breaks_words_when_they_fit():
    from fpdf import FPDF

    pdf = FPDF()
    pdf.add_font("DejaVu", "", __import__("matplotlib").get_data_path() + "/fonts/ttf/DejaVuSans.ttf")
    pdf.add_font("DejaVu", "B", __import__("matplotlib").get_data_path() + "/fonts/ttf/DejaVuSans-Bold.ttf")
    header = ("id", "verdict", "a long column")
    rows = (("lemma3.corrected", "holds-under", "word " * 60),)
    size, widths, fits = column_layout(pdf, header, rows, 174.0)
    assert fits and sum(widths) <= 174.0 + 1e-6
    pdf.set_font("DejaVu", "", size)
    assert widths[0] > pdf.get_string_width("lemma3.corrected") and widths[1] > pdf.get_string_width("holds-under")
    # more words than fit: a smaller font, still whole words where possible
    size2, _, fits2 = column_layout(pdf, tuple(f"h{k}" for k in range(12)),
                                          (tuple("abcdefghijklmn" for _ in range(12)),), 174.0)
    assert size2 < 8.5 and (fits2 or size2 == 5.5)


@pytest.mark.parametrize("n", [1, 2])
def test_report_figure_numbers_do_not_clash_with_the_paper(tmp_path, n):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    doc = Document("x")
    for k in range(n):
        fig, ax = plt.subplots(figsize=(2, 1.5))
        ax.plot([0, 1], [0, k])
        fig.savefig(tmp_path / f"f{k}.png", dpi=50)
        plt.close(fig)
        doc.figure(tmp_path / f"f{k}.png", f"figure {k}")
    md = render_markdown(doc, base=tmp_path)
    assert f"*Report figure {n}. figure {n - 1}*" in md and "![Figure" not in md
