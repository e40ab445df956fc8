"""The report's study sections: exceedance counts out of the comparable samples with
Clopper-Pearson intervals (overall and per N), the statistics figure consistent with the final
errors, per-N bound lines, the paper's unspecified choices, the runtime table and data.json."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.study.stats import clopper_pearson, error_statistics, exceedance

HAVE_SIM = importlib.util.find_spec("nnverify.loop.simulation") is not None


def test_clopper_pearson_matches_scipy_exact_interval():
    from scipy.stats import binomtest

    for k, n in [(0, 1), (0, 12), (3, 11), (245, 807), (807, 807), (1, 1000)]:
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        lo, hi = clopper_pearson(k, n)
        assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)
    assert clopper_pearson(0, 10)[0] == 0.0 and clopper_pearson(10, 10)[1] == 1.0
    # the closed form of k = 0: upper = 1 - (alpha/2)^(1/n)
    assert clopper_pearson(0, 20)[1] == pytest.approx(1 - 0.025 ** (1 / 20), rel=1e-12)
    for bad in [(-1, 3), (4, 3), (0, 0)]:
        with pytest.raises(InvalidInput):
            clopper_pearson(*bad)
    with pytest.raises(InvalidInput):
        clopper_pearson(1, 3, level=1.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_clopper_pearson_contains_the_estimate_and_nests_in_level(kn):
    k, n = kn
    lo, hi = clopper_pearson(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    lo9, hi9 = clopper_pearson(k, n, level=0.9)
    assert lo <= lo9 + 1e-12 and hi9 <= hi + 1e-12  # a higher level gives a wider interval


def test_exceedance_counts_only_comparable_samples():
    nan = math.nan
    e = exceedance([1.0, 2.0, 3.0, 4.0, nan], [1.5, 1.5, nan, 5.0, 1.0])
    assert (e.exceeded, e.compared) == (1, 3)
    assert (e.lower, e.upper) == clopper_pearson(1, 3)
    assert e.text().startswith("1 / 3 (95 % CI ")
    assert exceedance([1.0], [nan]).text() == "– / 0"
    js = e.as_json()
    assert js["ci_method"] == "Clopper-Pearson" and js["compared"] == 3
    with pytest.raises(InvalidInput):
        exceedance([1.0, 2.0], [1.0])


def test_statistics_figure_zoom_and_final_strip(tmp_path):
    from nnverify.study.figures import plot_error_statistics

    t = np.linspace(0.0, 870.0, 242)  # a uniform grid of step 3.6, as in the paper-size study
    curves = np.array([np.maximum(2.0 * np.exp(-t / (5 + k)), 0.1 + 0.01 * k) for k in range(20)])
    s = error_statistics(t, curves)
    fig = plot_error_statistics(s, bounds={"paper, N = 4 (1)": 1.0, "paper, N = 5 (0.9)": 0.9}, zoom=40.0,
                                final_values=curves[:, -1], path=tmp_path / "s.png")
    axes = fig.get_axes()
    assert len(axes) == 3  # transient, full grid, final-error strip
    assert all(ax.get_xscale() == "linear" for ax in axes)
    assert axes[0].get_xlim()[1] <= 40.0 + 3.6 and axes[1].get_xlim()[1] == 870.0
    styles = {ln.get_label(): (str(ln.get_color()), str(ln._unscaled_dash_pattern))
              for ln in axes[1].get_lines() if ln.get_label().startswith("paper")}
    assert len(styles) == 2 and len(set(styles.values())) == 2  # one line per N, distinguishable
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(InvalidInput):
        plot_error_statistics(s, zoom=-1.0)
    fig2 = plot_error_statistics(s)
    assert len(fig2.get_axes()) == 1


def test_notes_are_written_with_defined_symbols():
    from nnverify.report.study import readable_notes

    notes, defined = readable_notes(["no corrected bound: (needs s^2 > Lam (r + eps), sigma_min(R) > 0 on it)"])
    assert notes == ["no corrected bound: (needs s² > Λ (r + ε), σ_min(R) > 0 on it)"]
    assert defined
    assert readable_notes(["paper bound is infinite"]) == (["paper bound is infinite"], False)


@pytest.fixture(scope="module")
def small_report(tmp_path_factory, request):
    if not HAVE_SIM:
        pytest.skip("nnverify.loop.simulation not available")
    from nnverify.report import write

    out = tmp_path_factory.mktemp("small") / "paper"
    # an audit stand-in: the real audit takes a minute; data.json must carry whatever it returns
    fake = {"ran": False, "error": "stand-in for the test", "seconds": 0.0,
            "claims": [{"id": "prop2.edot", "verdict": "fails", "condition": None, "severity": "slip"},
                       {"id": "prop1", "verdict": "fails", "condition": None, "severity": "theorem"}],
            "validity_map": {"rows": [{"family": "path", "agents": 3}]}}
    mp = pytest.MonkeyPatch()
    mp.setattr(write, "compute_audit", lambda seed: fake)
    try:
        res = write.write_report(out, samples=8, seed=3, workers=2, audit=True)
    finally:
        mp.undo()
    return res, out, fake


@pytest.mark.slow
def test_small_report_texts(small_report):
    res, out, _ = small_report
    md = (out / "report.md").read_text(encoding="utf-8")
    f = res.studies["formation"]
    c = f.counts
    # exceedance counts out of the samples with a paper bound, with an interval
    lo, hi = clopper_pearson(c["worst_lower_exceeds_paper"], c["with_paper_bound"])
    from nnverify.study.stats import format_percent

    assert (f"exceeds the paper's bound in {c['worst_lower_exceeds_paper']} of {c['with_paper_bound']} "
            f"(95 % CI {format_percent(lo)}–{format_percent(hi)} %)") in md
    assert "N = 3" in md and "by number of agents N" in md
    per_n = re.search(r"\| count \| N = 3 \| N = 4 \| N = 5 \| N = 6 \| N = 7 \|", md)
    assert per_n, "per-N table has a column for every N = 3..7"
    # no paragraph twice word for word (tables aside)
    paras = [p.strip() for p in md.split("\n\n") if len(p.strip()) >= 80 and not p.startswith("|")]
    assert len(paras) == len(set(paras)), [p[:60] for p in paras if paras.count(p) > 1]
    # the explanation once, the per-study tables under their own headings
    assert md.count("### Reached versus allowed\n") == 1
    assert "### Reached versus allowed: consensus" in md and "### Reached versus allowed: formation" in md
    for gone in ("round-off", "bound engine's witness", "Lam ", "sigma_min", "||"):
        assert gone not in md, gone
    assert "the paper's unspecified choices and the values used" in md
    for item in ("perturbation of the initial positions", "simulation horizon", "formation desired distances",
                 "rotation angles θ_i", "radii δ_i", "Dirichlet(1, …, 1)"):
        assert item in md, item
    assert "*runtime per stage*" in md
    for stage in ("Monte Carlo studies (wall)", "statistics figures", "consensus: bounds, summed", "audit",
                  "writing (Markdown + PDF)"):
        assert f"| {stage} |" in md, stage
    # Figure 2/4 text: the grid-end envelope is tied to the final errors
    for r in res.studies.values():
        assert "At the grid end t = " in md
        if r.counts.get("settled_after_grid_end"):
            assert "had not settled by t =" in md
    assert "Every run had settled by the grid end" in md or "had not settled by t =" in md


@pytest.mark.slow
def test_small_report_data_json(small_report):
    res, out, fake = small_report
    data = json.loads((out / "data.json").read_text(encoding="utf-8"))
    assert data["validity_map"] == fake["validity_map"]
    assert [c["severity"] for c in data["audit"]["claims"]] == ["slip", "theorem"]
    for p, r in res.studies.items():
        ex = data["exceedance"][p]
        fp = ex["final_exceeds_paper"]["all"]
        assert fp["compared"] == r.counts["with_paper_bound"] and fp["exceeded"] == r.counts["final_exceeds_paper"]
        assert (fp["ci_lower"], fp["ci_upper"]) == pytest.approx(clopper_pearson(fp["exceeded"], fp["compared"]))
        n = [o.n_agents for o in r.outcomes]
        by_n = ex["worst_lower_exceeds_paper"]["by_n"]
        assert set(by_n) == {str(N) for N in set(n)}
        assert sum(v["exceeded"] for v in by_n.values()) == ex["worst_lower_exceeds_paper"]["all"]["exceeded"]
        assert sum(v["compared"] for v in by_n.values()) == ex["worst_lower_exceeds_paper"]["all"]["compared"]
    assert {"studies", "statistics_figures", "pdf", "total"} <= set(data["timings"])


@pytest.mark.slow
def test_small_report_settling_text_and_bound_lines(small_report):
    from nnverify.report.study import _settling_text, paper_bound_lines

    res, _, _ = small_report
    f = res.studies["formation"]
    # cut the grid early: the runs still moving at its end must be counted and the final errors named
    k = 3
    short = dataclasses.replace(f, times=f.times[:k], statistics=error_statistics(f.times[:k], f.curves[:, :k]))
    text = _settling_text(short, "‖e‖")
    late = sum(1 for o in f.outcomes if not ((o.t_reached if o.t_reached is not None else o.knots_t[-1]) <= f.times[k - 1]))
    assert late > 1 and f"{late} of {f.samples} runs had not settled" in text
    # here the top of the envelope at the (early) grid end is a run still moving
    top = int(np.argmax(f.curves[:, k - 1]))
    assert short.statistics.maximum[-1] == f.curves[top, k - 1]
    moving = "is a run still moving, not a final error" in text
    settled = "is the final error of a settled run" in text
    assert moving != settled
    top_settle = f.outcomes[top].t_reached if f.outcomes[top].t_reached is not None else f.outcomes[top].knots_t[-1]
    assert moving == (not top_settle <= f.times[k - 1])
    assert f"largest final error (after settling) is {f.counts['max_final_error']:.4g}" in text or settled
    # one paper-bound line per N (the bound depends on N), one line when it is the same everywhere
    lines = paper_bound_lines(f)
    paper = f.column("paper_bound")
    n = np.array([o.n_agents for o in f.outcomes])
    finite_n = sorted(set(n[np.isfinite(paper)].tolist()))
    if len({round(float(v), 12) for v in paper[np.isfinite(paper)]}) > 1:
        assert len(lines) == len(finite_n)
        for N in finite_n:
            (_name, v), = [(a, b) for a, b in lines.items() if a.startswith(f"paper, N = {N} ")]
            assert v == pytest.approx(float(paper[(n == N) & np.isfinite(paper)][0]))
    assert len(paper_bound_lines(res.studies["consensus"])) == 1


@pytest.mark.slow
def test_small_report_pdf_text(small_report):
    import pypdf

    _, out, _ = small_report
    text = "\n".join(p.extract_text() for p in pypdf.PdfReader(out / "report.pdf").pages)
    flat = " ".join(text.split())
    assert "95 % CI" in flat and "runtime per stage" in flat
    assert "nnverify.geometry.voronoi.delta" in flat  # a module name is not turned into δ
    assert "the paper's unspecified choices and the values used" in flat
    assert "round-off" not in flat and "||" not in flat
    # no page holds only a figure: every page with an image also carries text beyond its captions
    for page in pypdf.PdfReader(out / "report.pdf").pages:
        if page.images:
            body = re.sub(r"Report figure \d+\..*?(?=\n[A-Z]|\Z)", "", page.extract_text(), flags=re.S)
            assert len(body) > 300, body[:200]


class _FakeOutcome:
    def __init__(self, t_reached, final):
        self.t_reached, self.final_error, self.knots_t = t_reached, final, [0.0, t_reached]


class _FakeResult:
    """Three runs on the grid [0, 1, 2]; run 2 settles at t = 5, after the grid end."""

    def __init__(self, curves, settle, final):
        self.times = np.array([0.0, 1.0, 2.0])
        self.curves = np.array(curves, dtype=float)
        self.statistics = error_statistics(self.times, self.curves)
        self.outcomes = [_FakeOutcome(t, f) for t, f in zip(settle, final)]
        self.samples = len(settle)
        self.counts = {"max_final_error": max(final), "latest_settle_time": max(settle)}

    def column(self, name):
        return np.array([getattr(o, name) for o in self.outcomes], dtype=float)


def test_settling_text_names_what_the_envelope_top_is():
    from nnverify.report.study import _settling_text

    # the top at the grid end (0.9) is run 2, still moving; it ends at 0.3; the largest final error is 0.5
    r = _FakeResult([[2, 1, 0.5], [2, 0.5, 0.4], [3, 2, 0.9]], settle=[1.5, 1.8, 5.0], final=[0.5, 0.4, 0.3])
    text = _settling_text(r, "‖z‖")
    assert "1 of 3 runs had not settled by t = 2 (the latest settles at t = 5)" in text
    assert "at the grid end it is at 0.9 and still moving; its final error is 0.3." in text
    assert "envelope's top at the grid end, 0.9, is a run still moving" in text
    assert "largest final error (after settling) is 0.5" in text
    # the top (0.5) is a settled run's final error; the moving run is below it
    r = _FakeResult([[2, 1, 0.5], [2, 0.5, 0.4], [3, 2, 0.45]], settle=[1.5, 1.8, 5.0], final=[0.5, 0.4, 0.3])
    text = _settling_text(r, "‖z‖")
    assert "envelope's top at the grid end, 0.5, is the final error of a settled run" in text
    r = _FakeResult([[2, 1, 0.5], [2, 0.5, 0.4]], settle=[1.5, 1.8], final=[0.5, 0.4])
    assert "Every run had settled by the grid end" in _settling_text(r, "‖z‖")
