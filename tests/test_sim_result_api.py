"""python-control-style SimulationResult: plot(ax, kind), to_dataframe, vectorised state_at, time last."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify as nv
from nnverify.errors import InvalidInput

EX = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def run():
    return nv.simulate(nv.load_system(EX / "k3.json"))


@pytest.fixture(scope="module")
def sampled():
    return nv.simulate(nv.load_system(EX / "k3.json"), method="sampled", step=0.05, t_end=3)


@given(st.lists(st.floats(0, 5, allow_nan=False), min_size=1, max_size=8))
@settings(max_examples=30)
def test_state_at_vectorised_equals_the_scalar_calls(run, ts):
    X = run.state_at(np.array(ts))
    assert X.shape == (len(ts),) + run.final_state.shape
    for k, t in enumerate(ts):
        assert np.array_equal(X[k], run.state_at(t))


def test_state_at_shapes_and_knots(run):
    assert run.state_at(0.0).shape == run.final_state.shape
    assert run.state_at(np.zeros((2, 3))).shape == (2, 3) + run.final_state.shape
    assert np.allclose(run.state_at(run.times), run.states)  # exact at the knots
    assert np.array_equal(run.state_at(1e9), run.states[-1])
    with pytest.raises(InvalidInput):
        run.state_at([0.1, -1.0])
    with pytest.raises(InvalidInput):
        run.state_at(np.nan)


def test_time_last_view(run):
    N, m = run.final_state.shape
    assert run.y.shape == (N, m, len(run.times)) and run.t is run.times
    assert np.array_equal(run.states_time_last[:, :, 3], run.states[3])
    assert np.shares_memory(run.y, run.states)
    with pytest.raises(ValueError):
        run.y[0, 0, 0] = 1.0


@pytest.mark.parametrize("kind", ["phase", "error"])
def test_plot_returns_the_axes_and_chooses_no_backend(run, kind):
    import matplotlib

    backend = matplotlib.get_backend()
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    assert run.plot(ax, kind=kind) is ax
    assert matplotlib.get_backend() == backend
    assert len(ax.lines) + len(ax.collections) > 0
    if kind == "error":
        x, y = ax.lines[0].get_data()
        assert np.allclose(y, run.error_curve(x))
        assert ax.get_ylabel() == "||z(t)||"


def test_plot_default_axes_and_bad_kind(run):
    import matplotlib.pyplot as plt

    plt.figure()
    try:
        assert run.plot() is plt.gca()
    finally:
        plt.close("all")
    with pytest.raises(InvalidInput, match="kind"):
        run.plot(kind="bode")


def test_to_dataframe(run, sampled):
    pytest.importorskip("pandas")
    for r in (run, sampled):
        df = r.to_dataframe()
        K1, N, _ = r.states.shape
        assert len(df) == K1 * N and list(df.columns) == ["t", "agent", "x_1", "x_2", "action", "error"]
        assert np.array_equal(df["x_2"].to_numpy().reshape(K1, N), r.states[:, :, 1])
        assert df["action"].isna().sum() == N * (K1 - r.actions.shape[0])
        assert np.allclose(df["error"].to_numpy()[::N], r.error_curve(r.times))


def test_to_dataframe_without_pandas_says_how_to_get_it(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="pip install pandas"):
        run.to_dataframe()
