"""The sampled-data obligations (proofs/sampled.py): verdicts, and their checks reject wrong constants."""

from __future__ import annotations

import flint
import pytest

from proofs import MODULES, sampled
from proofs._framework import Context, Inconclusive

Q = flint.fmpq


def test_registered():
    assert "sampled" in MODULES


@pytest.mark.parametrize("ob", sampled.OBLIGATIONS, ids=lambda o: o.id)
def test_obligations_hold(ob):
    v = ob.decide(Context(seed=1, quick=True))
    assert v.verdict == "holds" and v.id == ob.id
    assert all(isinstance(x, int) and x > 0 for k, x in v.details.items() if k.endswith("checked"))


def test_symbolic_identities():
    assert sampled._symbolic_consensus() and sampled._symbolic_formation()


def test_run_check_rejects_a_wrong_lambda():
    # two agents, cross sets of size 1, far apart: with h = 1 and the true lambda_max = 2 the loop
    # overshoots (h lambda_max = 2): a claimed Lambda = 1/2 must be caught by the per-step check
    L = [[1, -1], [-1, 1]]
    U = [[Q(0), Q(0)], [Q(1), Q(0)], [Q(-1), Q(0)], [Q(0), Q(1)], [Q(0), Q(-1)]]
    x = [[Q(0), Q(0)], [Q(1), Q(0)]]  # swaps places forever: V never decreases
    with pytest.raises(Inconclusive):
        sampled._exact_run_check(L, [U, U], x, Q(1), Q(1, 2), steps=50)
    # with the true Lambda and h < 1/Lambda the same run stops in Psi
    assert sampled._exact_run_check(L, [U, U], x, Q(1, 4), Q(2), steps=50) == 0
