"""Error messages say what fails in the paper's terms, not in the construction's internals."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

import nnverify as nv
from nnverify.geometry import UnboundedCell

SQUARE_CORNER = [[0, 0], [1, 0], [0, 1], [1, 1]]  # not collinear; 0 is a vertex of conv(U)


@pytest.mark.parametrize("exact", [False, True])
def test_a1_failure_message_names_the_condition(exact):
    with pytest.raises(UnboundedCell) as info:
        nv.delta(SQUARE_CORNER, exact=exact)
    msg = str(info.value)
    assert "0 is not in the interior of conv(U)" in msg and "half-space" in msg
    for jargon in ("collinear", "polar", "facet", "P contains a ray", "hull"):
        assert jargon not in msg


@given(st.lists(st.lists(st.integers(-3, 3), min_size=2, max_size=2), min_size=1, max_size=6))
def test_the_message_is_true_when_delta_refuses(points):
    """When delta says (A1) fails, the exact (A1) check agrees and its separating direction puts
    every action in a closed half-plane through 0, as the message states."""
    U = nv.action_set([[0, 0], *points])
    try:
        nv.delta(U, exact=True)
    except UnboundedCell:
        r = nv.check_a1(U)
        assert not r.holds
        c = r.separating_direction
        assert all(float(c[0]) * float(u[0]) + float(c[1]) * float(u[1]) <= 1e-12 for u in U.points)
        return
    assert nv.check_a1(U).holds
