"""Tests of the Monte Carlo study: design, seeding, statistics, worker independence, CLI errors."""

from __future__ import annotations

import importlib.util
import io
import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.study.montecarlo import StudyDesign, draw_sample, error_statistics, run_montecarlo
from nnverify.study.design import circle_points, sample_rng, triangle_actions
from nnverify.study.progress import phase, progress_bar
from nnverify.study.stats import exceedance_counts

HAVE_SIM = importlib.util.find_spec("nnverify.loop.simulation") is not None
needs_sim = pytest.mark.skipif(not HAVE_SIM, reason="nnverify.loop.simulation not available yet")


# --- design -------------------------------------------------------------------------------------
@given(st.integers(0, 2**32), st.integers(0, 10_000), st.sampled_from(["consensus", "formation"]))
def test_sample_follows_section_iv_design(seed, index, problem):
    s = draw_sample(problem, index, seed=seed)
    assert 3 <= s.n_agents <= 7
    assert math.isclose(float(s.deltas.sum()), 1.0, rel_tol=0, abs_tol=1e-12)
    assert np.all(s.deltas > 0)
    assert np.all((s.thetas >= 0) & (s.thetas < 2 * np.pi))
    assert len(s.edges) == 2 * s.n_agents - 3  # minimally rigid triangle strip
    for P, d in zip(s.action_points, s.deltas):
        assert P.shape == (4, 2)
        assert np.allclose(P[0], 0)
        assert np.allclose(np.linalg.norm(P[1:], axis=1), d)  # triangle of radius delta_i
    assert np.allclose(np.linalg.norm(s.shape, axis=1), 1.0)
    if problem == "formation":
        i = np.array([e[0] for e in s.edges])
        j = np.array([e[1] for e in s.edges])
        assert np.allclose(np.linalg.norm(s.shape[i] - s.shape[j], axis=1), s.distances)
        z = s.x0[i] - s.x0[j]
        e0 = np.einsum("ij,ij->i", z, z) - s.distances**2
        assert np.linalg.norm(e0) < np.min(s.distances**2)  # ||e(0)|| < c_1 of Prop. 2
    else:
        assert np.all(np.abs(s.x0 - s.shape) <= StudyDesign().perturbation)


def test_samples_are_addressed_by_index_not_by_order():
    a = draw_sample("consensus", 17, seed=5)
    for k in range(5):
        draw_sample("consensus", k, seed=5)
    b = draw_sample("consensus", 17, seed=5)
    assert np.array_equal(a.x0, b.x0) and np.array_equal(a.deltas, b.deltas)
    c = draw_sample("consensus", 17, seed=6)
    assert not np.array_equal(a.x0, c.x0)
    d = draw_sample("formation", 17, seed=5)
    assert not (a.n_agents == d.n_agents and np.array_equal(a.deltas, d.deltas))


def test_sample_rng_matches_seedsequence_spawn():
    # index-addressed derivation equals numpy's own spawn of the problem's child sequence
    root = np.random.SeedSequence(entropy=123, spawn_key=(0,))
    spawned = root.spawn(4)[3]
    assert np.random.default_rng(spawned).random() == sample_rng(123, "consensus", 3).random()


def test_triangle_actions_rotation():
    P = triangle_actions(0.5, np.pi / 2)
    # R(pi/2) (sin 0, cos 0) = R(pi/2) (0, 1) = (-1, 0)
    assert np.allclose(P[1], [-0.5, 0.0])
    assert np.allclose(circle_points(4)[1], [0.0, 1.0])


@pytest.mark.parametrize(
    "call",
    [
        lambda: draw_sample("rendezvous", 0, seed=0),
        lambda: draw_sample("consensus", -1, seed=0),
        lambda: draw_sample("consensus", 0, seed=-3),
        lambda: draw_sample("consensus", 0, seed=1.5),
        lambda: StudyDesign(n_min=2),
        lambda: StudyDesign(n_min=5, n_max=4),
        lambda: StudyDesign(perturbation=float("nan")),
        lambda: StudyDesign(start_fraction=1.5),
        lambda: StudyDesign(graph="cycle"),
        lambda: triangle_actions(0.0, 0.0),
        lambda: triangle_actions(1.0, float("inf")),
        lambda: circle_points(0),
        lambda: error_statistics([0, 1], [[1.0, 2.0, 3.0]]),
        lambda: error_statistics([1, 0], [[1.0, 2.0]]),
        lambda: error_statistics([0, 1], [[1.0, float("nan")]]),
        lambda: error_statistics([0, 1], [[1.0, 2.0]], band=(90, 10)),
        lambda: exceedance_counts([1, 2], [1]),
    ],
)
def test_bad_input_raises_invalid_input(call):
    with pytest.raises(InvalidInput):
        call()


# --- statistics ---------------------------------------------------------------------------------
def _percentile_by_hand(values: list[float], q: float) -> float:
    """numpy's default ('linear') percentile, written out: rank (K-1) q/100, interpolate."""
    v = sorted(values)
    r = (len(v) - 1) * q / 100.0
    lo = math.floor(r)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (r - lo)


@given(st.integers(1, 12), st.integers(2, 6), st.integers(0, 2**31))
def test_statistics_agree_with_direct_computation(K, n, seed):
    rng = np.random.default_rng(seed)
    curves = rng.exponential(size=(K, n))
    t = np.cumsum(rng.uniform(0.1, 1.0, size=n))
    s = error_statistics(t, curves)
    for j in range(n):
        col = [float(curves[k, j]) for k in range(K)]
        assert math.isclose(s.minimum[j], min(col)) and math.isclose(s.maximum[j], max(col))
        assert math.isclose(s.mean[j], sum(col) / K, rel_tol=1e-12)
        assert math.isclose(s.lower[j], _percentile_by_hand(col, 2.5), rel_tol=1e-12)
        assert math.isclose(s.upper[j], _percentile_by_hand(col, 97.5), rel_tol=1e-12)
        assert s.minimum[j] <= s.lower[j] <= s.median[j] <= s.upper[j] <= s.maximum[j]
    # the band holds the central 95 %: at most ceil(2.5 % K) + 1 samples on either side
    below = (curves < s.lower[None, :]).sum(axis=0)
    assert np.all(below <= math.ceil(0.025 * K) + 1)
    assert s.samples == K
    js = s.as_json()
    assert js["band_percentiles"] == [2.5, 97.5] and len(js["mean"]) == n


def test_exceedance_counts_skip_missing_bounds():
    assert exceedance_counts([1.0, 2.0, 3.0, 4.0], [0.5, None, float("nan"), 5.0]) == 1
    assert exceedance_counts([1.0, 1.0], [1.0, 0.999]) == 1


# --- progress bar -------------------------------------------------------------------------------
def test_progress_bar_is_tqdm_and_silent_off_a_terminal():
    buf = io.StringIO()  # not a TTY: tqdm's disable=None keeps it silent (clean CI logs)
    with progress_bar(50, "mc", stream=buf) as p:
        for _ in range(50):
            p.update()
    assert buf.getvalue() == ""

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    with progress_bar(50, "mc", stream=tty) as p:
        p.update(50)
    assert "mc" in tty.getvalue() and "/50" in tty.getvalue()
    quiet = Tty()
    with progress_bar(5, stream=quiet, enabled=False) as p:
        p.update(5)
    assert quiet.getvalue() == ""
    with phase("waiting", stream=tty, refresh=0.01):
        pass
    assert "waiting" in tty.getvalue()


def test_results_identical_for_any_executor_and_worker_count():
    from concurrent.futures import ThreadPoolExecutor

    kw = dict(samples=4, seed=3, bounds=False)
    ref = run_montecarlo("consensus", workers=1, **kw)
    two = run_montecarlo("consensus", workers=2, **kw)
    with ThreadPoolExecutor(2) as ex:
        thr = run_montecarlo("consensus", executor=ex, **kw)
    for r in (two, thr):
        assert [o.final_error for o in r.outcomes] == [o.final_error for o in ref.outcomes]
    with pytest.raises(InvalidInput, match="Executor"):
        run_montecarlo("consensus", executor=object(), **kw)


# --- CLI bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv",
    [
        ["montecarlo", "--samples", "0"],
        ["montecarlo", "--samples", "many"],
        ["montecarlo", "--seed", "-1"],
        ["montecarlo", "--workers", "0"],
        ["montecarlo", "--problem", "flocking"],
        ["montecarlo", "--t-end", "nan"],
        ["montecarlo", "--system", "/nonexistent/system.json", "--samples", "2"],
    ],
)
def test_cli_bad_input_exits_2(argv, capsys):
    from nnverify.cli.main import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("nnverify: error:") and "Traceback" not in err


def test_cli_formation_on_consensus_system_exits_2(tmp_path, capsys):
    from nnverify.cli.main import main

    f = tmp_path / "k3.json"
    f.write_text(json.dumps({"dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
                             "actions": [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]}))
    assert main(["montecarlo", "--system", str(f), "--problem", "formation", "--samples", "2"]) == 2
    assert "distances" in capsys.readouterr().err


# --- whole studies (small K) --------------------------------------------------------------------
def _same(a, b):
    assert a.samples == b.samples and np.array_equal(a.times, b.times)
    assert np.array_equal(a.curves, b.curves)
    for x, y in zip(a.outcomes, b.outcomes):
        assert x.as_json() == y.as_json()
    assert a.counts == b.counts


@needs_sim
@pytest.mark.slow
def test_results_identical_for_any_number_of_workers():
    from nnverify.study.montecarlo import run_studies

    one = run_studies(["consensus", "formation"], samples=5, seed=11, workers=1, validate=1)
    two = run_studies(["consensus", "formation"], samples=5, seed=11, workers=2, validate=1)
    again = run_studies(["consensus", "formation"], samples=5, seed=11, workers=3, validate=1)
    for p in ("consensus", "formation"):
        _same(one[p], two[p])
        _same(two[p], again[p])
        strip = lambda v: None if v is None else [  # noqa: E731 - wall times differ between runs
            {k: x for k, x in row.items() if k != "event_seconds"} for row in v["samples"]]
        assert strip(one[p].validation) == strip(two[p].validation)
    other = run_studies(["consensus"], samples=5, seed=12, workers=1, bounds=False)["consensus"]
    assert not np.array_equal(other.curves, one["consensus"].curves)


@needs_sim
def test_consensus_study_agrees_with_direct_computation():
    """Curves, statistics and counts equal a sample-by-sample recomputation from the public API."""
    from nnverify.bounds.consensus import consensus_bounds
    from nnverify.study.montecarlo import run_montecarlo, sample_system
    from nnverify.loop.simulation import simulate

    K = 5
    r = run_montecarlo("consensus", samples=K, seed=3, workers=1)
    direct, finals, papers, lowers = [], [], [], []
    for k in range(K):
        S, x0 = sample_system("consensus", k, seed=3)
        assert np.array_equal(x0, draw_sample("consensus", k, seed=3).x0)
        sim = simulate(S, x0, problem="consensus", t_end=math.inf)
        direct.append(sim.error_curve(r.times))
        finals.append(sim.final_error)
        b = consensus_bounds(S, mode="fast").as_json()
        papers.append(b["paper_bound"])
        lowers.append(b["worst_case"]["lower"])
        # the study's settle time is the simulator's t_reached
        assert r.outcomes[k].t_reached == pytest.approx(sim.t_reached, rel=1e-12)
    direct = np.array(direct)
    np.testing.assert_allclose(r.curves, direct, rtol=1e-9, atol=1e-12)
    s = error_statistics(r.times, direct)
    for attr in ("lower", "upper", "minimum", "maximum", "mean"):
        np.testing.assert_allclose(getattr(r.statistics, attr), getattr(s, attr), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r.column("final_error"), finals, rtol=1e-12)
    np.testing.assert_allclose(r.column("paper_bound"), papers, rtol=1e-12)
    assert r.counts["final_exceeds_paper"] == sum(f > p for f, p in zip(finals, papers))
    assert r.counts["worst_lower_exceeds_paper"] == sum(w > p for w, p in zip(lowers, papers))
    # the curve starts at ||z(0)|| and ends (grid end >= every settle time here) at the final error
    np.testing.assert_allclose(r.curves[:, 0], r.column("initial_error"), rtol=1e-12)
    np.testing.assert_allclose(r.curves[:, -1], finals, rtol=1e-9)
    assert r.column("delta_deviation").max() < 1e-12  # voronoi.delta confirms delta_i = radius


@needs_sim
def test_formation_sampled_curves_match_batch_simulator():
    from nnverify.study.montecarlo import run_montecarlo, sample_system
    from nnverify.loop.simulation import batch_arrays, simulate_sampled_batch

    r = run_montecarlo("formation", samples=3, seed=1, workers=1, bounds=False, validate=0, t_end=20.0,
                       method="sampled")
    for o in r.outcomes:
        S, x0 = sample_system("formation", o.index, seed=1)
        A = batch_arrays([S], problem="formation")
        b = simulate_sampled_batch(A["incidence"], A["actions"], x0[None], step=0.01, t_end=20.0,
                                   problem="formation", distances=A["distances"])
        n = o.knots_t.size
        np.testing.assert_allclose(o.knots_err, b.errors[0, :n], rtol=1e-9, atol=1e-12)
        assert o.initial_error == pytest.approx(b.errors[0, 0], rel=1e-12)
        assert o.reached_psi == bool(b.reached_psi[0])
        # ||e(t)|| never exceeds ||e(0)|| by much (J is non-increasing for the exact solution)
        assert o.max_error <= o.initial_error * (1 + 1e-6) + 0.05


@needs_sim
def test_user_system_study(tmp_path):
    from nnverify.study.montecarlo import run_montecarlo, user_source
    from nnverify.loop.system import load_system

    f = tmp_path / "tri.json"
    f.write_text(json.dumps({
        "name": "tri", "dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
        "actions": [[0, 0], [0, "1/10"], ["sqrt(3)/20", "-1/20"], ["-sqrt(3)/20", "-1/20"]],
        "distances": [1, 1, 1]}))
    S = load_system(f)
    src = user_source(S, "formation", seed=2)
    from nnverify.loop.system import formation_error

    assert np.linalg.norm(formation_error(S, src.base)) < 1e-6  # a realisation of the distances
    r = run_montecarlo("formation", samples=3, seed=2, workers=1, system=src, validate=0)
    assert r.source.endswith("tri.json") and r.samples == 3
    assert np.all(r.column("initial_error") < 0.9)  # ||e(0)|| < 0.9 c_1, c_1 = 1
    c = run_montecarlo("consensus", samples=3, seed=2, workers=1, system=S, bounds=False)
    assert c.counts["reached_psi"] == 3
