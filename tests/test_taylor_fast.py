"""The compiled arc velocity (nnverify.loop.taylor_fast) is bit-identical to the loops.

The validated replay must not change by a single bit when it is made faster: the compiled
straight-line velocity is compared with :meth:`ArcField.velocity_loops` (midpoint and radius as
exact mantissa/exponent pairs) on boxes and on Taylor series of the paper's arcs, the event
functions with a loop-only reference, and whole replays of fixed paper samples with digests of
every event-time ball and step coefficient recorded before the change.
"""

from __future__ import annotations

import hashlib

import flint
import pytest
from flint import arb, arb_series

from nnverify.loop import sim_api, sim_validate
from nnverify.loop.simulation import simulate
from nnverify.loop.taylor import ArcField, dot
from nnverify.study.design import StudyDesign
from nnverify.study.sample import build_sample


def _exact(v) -> tuple:
    if isinstance(v, arb_series):
        return tuple(_exact(c) for c in v.coeffs()) + (v.prec,)
    if isinstance(v, arb):
        return (str(v.mid().man_exp()), str(v.rad().man_exp()))
    return ("int", v)


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return sorted(a) == sorted(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(p, q) for p, q in zip(a, b))
    return _exact(a) == _exact(b)


def _fields(idxs=(2, 3, 12)):
    """(F, x0 ball) of every sliding step of the replays of the given samples."""
    out = []
    for idx in idxs:
        for _t0, tm, F in _replays()[idx].steps:
            if F.nl:
                out.append((F, [cs[0] for cs in tm.coef], tm))
    return out


_CACHE: dict = {}


def _replays():
    if not _CACHE:
        got = {}
        orig = sim_validate.replay

        def rec(model, x0, trace, t_end):
            rep = orig(model, x0, trace, t_end)
            got[len(got)] = rep
            return rep

        saved = sim_api.replay
        sim_api.replay = rec
        try:
            for idx in (2, 3, 12):
                got.clear()
                S, x0, _meta = build_sample("paper", "formation", idx, 0, StudyDesign())
                simulate(S, x0, problem="formation", t_end=None, validated=True)
                _CACHE[idx] = got[0]
        finally:
            sim_api.replay = saved
    return _CACHE


def _events_reference(F: ArcField, x):
    """ArcField.events by the loops only (the code before the compiled velocity)."""
    u, lam, Z, E = F.velocity_loops(x)
    vals = list(lam)
    k = 0
    for i, s in enumerate(F.supports):
        if len(s) > 1:
            vals.append(1 - sum(lam[k:k + len(s) - 1], 0 * lam[0]))
            k += len(s) - 1
    for i, c, dc, cst in F.gaps:
        acc = cst
        for kk, b in F.inc[i]:
            t = 2 * E[kk] * dot(dc, Z[kk])
            acc = acc + t if b > 0 else acc - t
        vals.append(acc)
    return vals, u, Z, E


@pytest.fixture()
def replay_ctx():
    prec, cap = flint.ctx.prec, flint.ctx.cap
    flint.ctx.prec, flint.ctx.cap = sim_validate.PREC, sim_validate.SERIES_CAP
    yield
    flint.ctx.prec, flint.ctx.cap = prec, cap


@pytest.mark.parametrize("prec", [128, 64])
def test_compiled_velocity_is_bit_identical_on_boxes_and_series(replay_ctx, prec):
    fields = _fields()
    assert len(fields) >= 10 and len({F.nl for F, _x, _tm in fields}) >= 2
    flint.ctx.prec = prec
    for F, x0, tm in fields:
        box = [c + arb(0, 1e-6) for c in x0]
        ser = [arb_series(cs[:-1], prec=len(cs) - 1) for cs in tm.coef]  # a Taylor series state
        for x in (x0, box, ser):
            for full in (False, True):
                assert _same(F.velocity(x, full), F.velocity_loops(x, full))
            assert _same(F.events(x), _events_reference(F, x))


def _digest(rep) -> str:
    h = hashlib.sha256()
    h.update(repr((rep.certified, rep.reason)).encode())
    h.update(repr([_exact(t) for t in rep.event_times]).encode())
    h.update(repr(None if rep.t_reached is None else _exact(rep.t_reached)).encode())
    for t0, tm, _F in rep.steps:
        h.update(repr((t0, tm.h, [[_exact(c) for c in cs] for cs in tm.coef])).encode())
    return h.hexdigest()


# digests of the replays before the compiled velocity (commit 308b7e5); any change of any bit
# of any event-time ball or Taylor coefficient changes them (python-flint 0.9.0 arithmetic)
DIGESTS = {
    2: "0a0918ca20419068b8deef020d2a60dd0941ead5f53efd2cb031b0b4a60c310b",
    3: "897b20cd014b8367af30aeaadd5d0e3e8f937476d715ddcbc3f2ceaf19e656a6",
    12: "472729612ef7057cc8a70e0fd414b88187179fd003edecbba00ad2a06e1faff3",
}


@pytest.mark.parametrize("idx", sorted(DIGESTS))
def test_replay_of_fixed_paper_samples_is_unchanged(idx):
    rep = _replays()[idx]
    assert rep.certified
    assert _digest(rep) == DIGESTS[idx]
