"""Tests of the report machinery: document model, Markdown/PDF writers, end-to-end reports."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest

from nnverify.errors import InvalidInput
from nnverify.report.doc import Document, Table
from nnverify.report.markdown import render_markdown
from nnverify.report.pdf import render_pdf

HAVE_SIM = importlib.util.find_spec("nnverify.loop.simulation") is not None


def _png(path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1], [0, 1])
    fig.savefig(path, dpi=60)
    plt.close(fig)
    return path


def test_markdown_and_pdf_carry_the_same_content(tmp_path):
    import pypdf

    doc = Document("Report δ ‖z‖ ≤ Σ δ_i")
    doc.heading("Setup")
    doc.para("Paragraph with **bold** and symbols λ₂ ≥ 0.")
    doc.bullets(["first item", "second | item"])
    doc.table(["key", "value | pipe"], [[f"row {k}", f"{k / 3:.4f}"] for k in range(60)], caption="a long table")
    doc.figure(_png(tmp_path / "f.png"), "a figure")
    doc.code("nnverify report --seed 0")
    md = render_markdown(doc, base=tmp_path)
    assert md.startswith("# Report δ ‖z‖ ≤ Σ δ_i\n")
    assert "| row 59 | 19.6667 |" in md and "value \\| pipe" in md
    assert "![Report figure 1](f.png)" in md and "*Report figure 1. a figure*" in md
    pages = render_pdf(doc, tmp_path / "r.pdf")
    reader = pypdf.PdfReader(tmp_path / "r.pdf")
    assert len(reader.pages) == pages >= 2  # the 60-row table breaks across pages
    text = "".join(p.extract_text() for p in reader.pages)
    for needle in ("Setup", "row 59", "19.6667", "λ₂", "Report figure 1. a figure", "nnverify report --seed 0"):
        assert needle in text, needle
    assert sum(len(p.images) for p in reader.pages) == 1


def test_document_validation(tmp_path):
    with pytest.raises(InvalidInput):
        Table(("a", "b"), (("1",),))
    doc = Document("x")
    doc.figure(tmp_path / "missing.png", "gone")
    with pytest.raises(InvalidInput, match="missing.png"):
        render_pdf(doc, tmp_path / "r.pdf")


def test_figures_validate_input(tmp_path):
    from nnverify.study.figures import (
        plot_bounds_per_sample,
        plot_error_statistics,
        plot_trajectory,
    )

    with pytest.raises(InvalidInput):
        plot_trajectory([0, 1], np.zeros((3, 2, 2)))
    with pytest.raises(InvalidInput):
        plot_trajectory([0, 1], np.zeros((2, 2, 2)), edges=[(0, 5)])
    with pytest.raises(InvalidInput):
        plot_error_statistics(object())
    with pytest.raises(InvalidInput):
        plot_bounds_per_sample([1.0, 2.0], paper=[1.0])
    with pytest.raises(InvalidInput):
        plot_trajectory([0, 1], np.zeros((2, 2, 2)), path=tmp_path / "no" / "such" / "dir.png")


def test_figures_write_pngs(tmp_path):
    import matplotlib.pyplot as plt

    from nnverify.study.figures import (
        plot_bounds_per_sample,
        plot_error_statistics,
        plot_trajectory,
    )
    from nnverify.study.montecarlo import error_statistics

    rng = np.random.default_rng(0)
    X = np.cumsum(rng.normal(size=(5, 3, 2)), axis=0)
    plt.close(plot_trajectory(np.arange(5.0), X, edges=[(0, 1), (1, 2)], shape=X[0], path=tmp_path / "t.png"))
    s = error_statistics(np.linspace(0, 1, 4), rng.exponential(size=(7, 4)))
    plt.close(plot_error_statistics(s, bounds={"paper": 1.0, "corrected": None}, path=tmp_path / "s.png"))
    f = rng.exponential(size=9)
    plt.close(plot_bounds_per_sample(f, paper=np.ones(9), corrected=[None] * 9, worst_lower=f * 1.5,
                                     worst_upper=f * 2, path=tmp_path / "b.png"))
    for name in ("t.png", "s.png", "b.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_voronoi_figure_of_triangle_sets(tmp_path):
    import matplotlib.pyplot as plt

    from nnverify.geometry.actionset import action_set
    from nnverify.study.figures import plot_voronoi_cells
    from nnverify.study.design import triangle_actions

    sets = [action_set(triangle_actions(d, t), exact=False) for d, t in ((0.5, 0.0), (0.2, 1.0))]
    plt.close(plot_voronoi_cells(sets, path=tmp_path / "v.png"))
    assert (tmp_path / "v.png").stat().st_size > 1000
    with pytest.raises(InvalidInput):
        plot_voronoi_cells([action_set([[0.0], [1.0], [-1.0]], exact=False)])


@pytest.mark.skipif(not HAVE_SIM, reason="nnverify.loop.simulation not available yet")
@pytest.mark.slow
def test_paper_report_end_to_end(tmp_path):
    import pypdf

    from nnverify.report.write import write_report

    res = write_report(tmp_path / "paper", samples=4, seed=5, workers=2, audit=False)
    out = tmp_path / "paper"
    md = (out / "report.md").read_text(encoding="utf-8")
    # every figure the Markdown names exists beside it, and is a PNG
    names = re.findall(r"!\[Report figure \d+\]\(([^)]+)\)", md)
    assert len(names) == len(res.figures) == 7
    for n in names:
        assert (out / n).read_bytes()[:4] == b"\x89PNG"
    for heading in ("## Findings", "## Setup", "## (A1) and the Voronoi bound", "## The bounds",
                    "## Simulation against bounds: consensus", "## Simulation against bounds: formation",
                    "## The audit", "## How to reproduce"):
        assert heading in md, heading
    # the numbers in the report are the study's
    c = res.studies["consensus"].counts
    assert (f"| simulations: final error > paper bound | {c['final_exceeds_paper']} | {c['with_paper_bound']} |"
            in md)
    assert "master seed | 5" in md
    reader = pypdf.PdfReader(out / "report.pdf")
    assert len(reader.pages) == res.pages >= 3
    text = "".join(p.extract_text() for p in reader.pages)
    assert "How to reproduce" in text and "Reached versus allowed" in text
    assert sum(len(p.images) for p in reader.pages) == 7
    js = res.as_json()
    assert js["seed"] == 5 and js["samples"] == 4 and js["version"]
    json.dumps(js)


def test_bounds_figure_names_an_identical_corrected_series_once():
    import matplotlib.pyplot as plt

    from nnverify.study.figures import plot_bounds_per_sample

    f = np.array([0.1, 0.2, 0.3])
    up = np.array([0.5, 0.6, np.nan])
    fig = plot_bounds_per_sample(f, corrected=up.copy(), worst_upper=up, worst_lower=f)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "worst-case upper (= corrected)" in legend and "corrected" not in legend
    plt.close(fig)
    fig = plot_bounds_per_sample(f, corrected=up * 1.5, worst_upper=up, worst_lower=f)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "corrected" in legend and "worst-case upper" in legend
    plt.close(fig)
