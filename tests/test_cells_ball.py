"""Ball-arithmetic cell data for algebraic action sets (bounds/cells_ball): closed forms, (A1), fallbacks."""

from __future__ import annotations

import flint
import pytest
import numpy as np
import sympy as sp

from nnverify.bounds.cells_ball import a1_holds_ball, delta_sq_ball
from nnverify.bounds.consensus import consensus_bounds
from nnverify.bounds.wc_cells import cell_data
from nnverify.geometry.actionset import action_set
from nnverify.loop.graphs import cycle_graph
from nnverify.loop.system import make_system


def _polygon(p: int):
    return action_set([[0, 0]] + [[sp.cos(2 * sp.pi * k / p), sp.sin(2 * sp.pi * k / p)] for k in range(p)])


def test_regular_polygons_enclose_the_closed_form():
    # V_U(0) of the regular p-gon of circumradius 1 is a p-gon of inradius 1/2: delta = 1 / (2 cos(pi/p))
    for p in (5, 6, 7):
        c = cell_data(_polygon(p), where=f"{p}-gon")
        exact = 1 / (4 * np.cos(np.pi / p) ** 2)
        assert c.delta_sq_exact is None
        assert float(c.delta_sq_lower) <= exact * (1 + 1e-14) and exact <= float(c.delta_sq_upper) * (1 + 1e-14)
        assert float(c.delta_sq_upper) - float(c.delta_sq_lower) < 1e-13
        assert abs(c.delta - np.sqrt(exact)) < 1e-12


def test_a1_ball_proves_and_refuses():
    U = _polygon(5)
    assert a1_holds_ball(U.sympy_points(), U.points)
    half = action_set([[0, 0], [1, 0], ["sqrt(2)/2", "sqrt(2)/2"], [0, 1]])  # all in a half plane: (A1) fails
    assert not a1_holds_ball(half.sympy_points(), half.points)
    # the cross: 0 lies on every triangle's edge, yet positive weights over all four prove (A1)
    cross = action_set([[0, 0], [1, 0], [-1, 0], [0, "sqrt(2)"], [0, "-sqrt(2)"]])
    assert a1_holds_ball(cross.sympy_points(), cross.points)


def test_delta_ball_rational_agrees_with_exact():
    q = flint.fmpq
    A = [[q(1), q(0)], [q(-1), q(0)], [q(0), q(1)], [q(0), q(-1)]]
    b = [q(1, 2)] * 4
    lo, hi, _ = delta_sq_ball(A, b)
    assert lo <= q(1, 2) <= hi and float(hi - lo) < 1e-14


def test_cycle_with_pentagon_sets_is_bounded_and_decided():
    S = make_system(cycle_graph(4), _polygon(5))
    r = consensus_bounds(S)
    assert r.worst_case["lower"] <= r.worst_case["upper"] <= r.corrected_bound * (1 + 1e-12)
    assert r.paper_bound_holds is True  # sum_i delta_i = 4 * 0.618 is far above
    assert r.as_json()["delta_i_exact"] == [None] * 4


@pytest.mark.parametrize("expr", ["sqrt(2)*10**7", "cos(2*pi/7)*10**12", "sqrt(3)/2", "sqrt(1/3)*10**-5"])
def test_balls_of_sympy_values_contain_them_at_any_magnitude(expr):
    """90 significant digits are accurate relative to the value: the ball's radius must be relative
    too (an absolute 1e-85 radius missed values above ~1e5)."""
    import flint
    import sympy as sp

    from nnverify.bounds.cells_ball import _arb

    v = sp.sympify(expr)
    b = _arb(v)
    with flint.ctx.workprec(700):
        assert b.overlaps(flint.arb(str(sp.N(v, 200))))
    assert b.rad() <= abs(b.mid()) * flint.arb(10) ** -84 + flint.arb(10) ** -84
