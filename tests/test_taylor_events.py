"""Event models and certified root isolation on one step (nnverify.loop.taylor_events).

Closed-form models (polynomials with known roots, exact coefficients) test the isolation: the
returned ball contains the first root, nothing is reported before it, two functions vanishing
at the same time are refused, a fresh function is certified by its quotient model.  The models
built from a validated step are checked against the 50-digit reference trajectory.
"""

from __future__ import annotations

import flint
import mpmath
import pytest
from flint import arb
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.loop.taylor import Uncertified
from nnverify.loop.taylor_events import EventModel, first_event

from test_formation_validated import _exact, _mp_velocity, _run


@pytest.fixture(autouse=True)
def _prec128():
    """The replay's working precision and series cap (sim_validate.PREC, SERIES_CAP)."""
    prec, cap = flint.ctx.prec, flint.ctx.cap
    flint.ctx.prec, flint.ctx.cap = 128, 32
    yield
    flint.ctx.prec, flint.ctx.cap = prec, cap


class _Budget:
    def __init__(self, n: int = 100000) -> None:
        self.left = n

    def take(self) -> None:
        self.left -= 1
        if self.left < 0:
            raise Uncertified("budget")


def _poly(*roots_and_scale):
    """Coefficients (ascending) of s * prod (r - t) for exact dyadic roots r (positive before the first root)."""
    *roots, s = roots_and_scale
    cs = [arb(s)]
    for r in roots:  # multiply by (r - t)
        new = [arb(0)] * (len(cs) + 1)
        for k, c in enumerate(cs):
            new[k] += c * r
            new[k + 1] -= c
        cs = new
    return cs


def _model(polys, h=1.0, fresh=None):
    n = max(len(p) for p in polys)
    return EventModel([p + [arb(0)] * (n - len(p)) for p in polys], None, h, fresh or {})


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 255), st.integers(1, 255), st.integers(1, 255), st.booleans())
def test_the_first_root_is_enclosed(a, b, c, cubic):
    """g0 = (r0 - t)(r1 - t) ... with dyadic roots: the ball holds min(roots) of every function."""
    r0, r1, r2 = a / 256, b / 256, c / 256
    polys = [_poly(r0, 2.0), _poly(r1, 1.0 + r1, 1.0) if cubic else _poly(r1, 0.5), _poly(2.0 + r2, 1.0)]
    if r0 == r1:  # two events at the same time: never certified as one
        with pytest.raises(Uncertified, match="cannot separate"):
            first_event(_model(polys), _Budget())
        return
    kind, X, j = first_event(_model(polys), _Budget())
    first = min(r0, r1)
    assert kind == "event" and X.contains(arb(first)), (r0, r1, X)
    assert j == (0 if r0 < r1 else 1)
    assert float(X.rad()) < 1e-25


def test_two_functions_vanishing_together_are_refused():
    with pytest.raises(Uncertified, match="cannot separate the events"):
        first_event(_model([_poly(0.375, 1.0), _poly(0.375, 3.0)]), _Budget())


def test_no_event_and_cut_at_the_end():
    assert first_event(_model([_poly(1.5, 1.0), [arb(1), arb(0), arb(1)]]), _Budget()) is None
    # a root exactly at the end of the step cannot be bracketed inside it: the step is cut
    got = first_event(_model([_poly(1.0, 1.0)]), _Budget())
    assert got[0] == "cut" and 0.9 < got[1] < 1.0


def test_fresh_function_certified_by_its_quotient_model():
    """g(t) = t^2 (1/4 - t) with a wide constant term: positive on (0, 1/4) by the quotient model,
    its root 1/4 is the event; without the fresh mark the wide start refuses."""
    wide = arb(0, 1e-9)
    g = [wide, arb(0), arb(0.25), arb(-1)]
    kind, X, j = first_event(_model([g], fresh={0: 2}), _Budget())
    assert kind == "event" and j == 0 and X.contains(arb(0.25))
    with pytest.raises(Uncertified):
        first_event(_model([g]), _Budget())


def test_remainder_term_widens_and_encloses():
    """Model with remainder: value(t) contains p(t) + r t^(K+1) for r in the remainder ball."""
    p = [[arb(1), arb(-2), arb(0.5)]]
    ev = EventModel(p, [arb(0.1, 0.2)], 1.0, {})
    for t in (0.0, 0.25, 0.5, 1.0):
        for r in (-0.1, 0.1, 0.3):
            true = 1 - 2 * t + 0.5 * t * t + r * t ** 3
            assert ev.value(0, arb(t)).contains(arb(true))
            assert ev.deriv(0, arb(t)).contains(arb(-2 + t + 3 * r * t * t))


# -- against the 50-digit reference on a validated step -------------------------------------
@pytest.mark.slow
def test_event_models_of_a_validated_step_contain_the_reference():

    _S, _x0, r = _run(3)
    steps = [(t, tm, F) for t, tm, F in r.validation.steps if F.nl > 0 and tm.series is not None]
    assert steps
    if True:
        with mpmath.workdps(50):
            for _t0, tm, F in steps[:3]:
                coef, rem = tm.series
                ev = EventModel.from_series(F, coef, rem, len(coef[0]) - 1, tm.h, {})
                x0 = [_exact(cs[0].mid()) for cs in tm.coef]
                sol = mpmath.odefun(lambda _t, y, F=F: _mp_velocity(F, y), 0, x0)
                for t in (tm.h / 3, tm.h):
                    y = sol(mpmath.mpf(t))
                    vals = F.events([arb(mpmath.nstr(v, 45)) for v in y])[0]
                    enc = [ev.value(j, arb(t)) for j in range(ev.n)]
                    for v, e in zip(vals, enc):  # v: the functions at the reference state (radius ~1e-40)
                        assert (e + arb(0, 1e-40)).contains(v), (t, v, e)


def test_a_too_small_series_cap_is_refused_not_truncated():
    """python-flint truncates series at ctx.cap: a step whose remainder order would be cut off
    raises instead of returning a model without its remainder."""
    from nnverify.loop.taylor import ArcField

    F = ArcField(2, 2, [(0, 1)], [[[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [-1.0, 0.0]]], [1.0], [(0, 1), (0,)],
                 [[], [1]])
    flint.ctx.cap = 10
    with pytest.raises(ValueError, match="ctx.cap"):
        F.step([arb(0.3), arb(0.1), arb(-0.4), arb(0.2)], 0.01, 10)
    with pytest.raises(ValueError, match="ctx.cap"):
        EventModel.from_series(F, [[arb(0)] * 11] * 4, [[arb(0)] * 12] * 4, 10, 0.01, {})
