"""Hypothesis strategies for property-based tests of nearest-neighbor control.

Use them in your own test suite to draw action sets U_i (satisfying (A1) or not, exact or
float), connected graphs, (2-D, or d-D) rigid graphs, whole systems (consensus or formation)
and initial states::

    from hypothesis import given
    from nnverify import strategies as nst

    @given(nst.systems(problem="consensus", max_agents=5))
    def test_something(S):
        ...

Conventions (those of ``hypothesis.extra.numpy``): every parameter is keyword-only; size
bounds are ``min_*``/``max_*`` and are checked eagerly (a bad bound raises
:class:`~nnverify.errors.InvalidInput` when the strategy is *built*, not when it is drawn);
parameters documented as "value or strategy" also accept a Hypothesis strategy for that value.

Numbers: coordinates are dyadic rationals k / 2^j (|k / 2^j| <= ``max_coordinate``,
j <= ``denominator_bits``); they are exactly representable as floats, so an exact set and the
float set drawn with the same choices denote *the same points*, which makes float-vs-exact
comparisons meaningful. Everything shrinks towards few agents, few actions and small integers.
"""

from nnverify.strategies.core import (
    action_sets,
    connected_graphs,
    consensus_psi_states,
    initial_states,
    paper_action_sets,
    rigid_graphs,
    systems,
)

__all__ = [
    "action_sets",
    "connected_graphs",
    "consensus_psi_states",
    "initial_states",
    "paper_action_sets",
    "rigid_graphs",
    "systems",
]
