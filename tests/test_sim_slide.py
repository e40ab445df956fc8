"""The float sliding-arc integrator's shortcuts compute the same numbers (nnverify.loop.sim_slide).

``_solve`` calls numpy.linalg.solve's gufunc directly and ``_Arc.weights`` remembers the weights
of the last states of an arc; both must give exactly (bit for bit) what the plain computation
gives, and a singular system must still raise numpy's LinAlgError.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.loop import sim_api, sim_slide
from nnverify.loop.sim_events import EventOptions, run
from nnverify.study.design import StudyDesign
from nnverify.study.sample import build_sample

_floats = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=1, max_value=6).flatmap(
    lambda n: st.tuples(st.lists(_floats, min_size=n * n, max_size=n * n), st.lists(_floats, min_size=n, max_size=n))))
def test_solve_is_numpy_solve_bit_for_bit(data):
    a, b = data
    n = len(b)
    M = np.array(a, dtype=float).reshape(n, n) + 2e3 * n * np.eye(n)  # strictly diagonally dominant: regular
    rhs = np.array(b, dtype=float)
    got, ref = sim_slide._solve(M, rhs), np.linalg.solve(M, rhs)
    assert got.dtype == ref.dtype and got.shape == ref.shape
    assert got.tobytes() == ref.tobytes()


@pytest.mark.parametrize("M", [np.zeros((3, 3)), np.array([[1.0, 2.0], [2.0, 4.0]])])
def test_solve_raises_linalgerror_on_a_singular_matrix(M):
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(M, np.ones(M.shape[0]))  # the reference behaviour
    with pytest.raises(np.linalg.LinAlgError):
        sim_slide._solve(M, np.ones(M.shape[0]))


def test_remembered_weights_are_the_computed_ones():
    S, x0, _meta = build_sample("paper", "formation", 207, 0, StudyDesign())
    model, _r = sim_api.build_model(S, "formation", exact=False)
    opts = EventOptions(t_end=None, max_events=10000, tie_atol=1e-12, geometry_atol=1e-9, time_atol=1e-12,
                        slide_step=0.5, slide_max_steps=200000)
    tr = run(model, [list(map(float, v)) for v in x0], opts)
    checked = 0
    for k, md in enumerate(tr.modes):
        if not md.sliding_agents:
            continue
        arc = sim_slide._Arc(model, md)
        xs = [np.array(tr.states[j], dtype=float).reshape(-1) for j in range(max(0, k - 20), k + 1)]
        for x in xs + xs[::-1]:  # every state asked twice, in between others
            w = arc.weights(x)
            assert w.tobytes() == arc._weights(x).tobytes()
            assert len(arc._wmemo) <= sim_slide._WMEMO
        checked += 1
    assert checked >= 3
