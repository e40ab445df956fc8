"""Tests of the Proposition 2 proof obligations (proofs/prop2*.py) and their exact re-checks."""

from __future__ import annotations

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import proofs
from proofs import prop2, prop2_common, prop2_corrected, prop2_lemma3, prop2_steps
from proofs._framework import Context, Verdict

Q = flint.fmpq
QUICK = Context(seed=0, quick=True)
MINE = ["prop2", "prop2_steps", "prop2_lemma3", "prop2_corrected", "prop2_stress"]


def test_modules_registered():
    for name in MINE:
        assert name in proofs.MODULES
    ids = {o.id for name in MINE for o in __import__(f"proofs.{name}", fromlist=["OBLIGATIONS"]).OBLIGATIONS}
    assert {"prop2", "prop2.edot", "prop2.jdot", "prop2.lemma3_use", "prop2.dze_lower", "prop2.psi"} <= ids


def test_edot_symbolic_factor_two():
    import sympy as sp

    t = sp.Symbol("t")
    z = [sp.Function(f"z{a}")(t) for a in range(3)]
    e = sum(c**2 for c in z) - sp.Symbol("d") ** 2
    paper = sum(c * sp.diff(c, t) for c in z)  # D_z^T z' for one edge
    assert sp.simplify(sp.diff(e, t) - 2 * paper) == 0
    assert sp.simplify(sp.diff(e, t) - paper) != 0


def test_edot_verdict():
    v = prop2_steps.decide_edot(QUICK)
    assert isinstance(v, Verdict) and v.verdict == "fails"
    ce = v.counterexample
    assert ce["true_edot"] == 2 * ce["paper_edot"] != 0
    assert prop2_steps._edot_recheck({"z": ce["edge_vector_z"], "zdot": ce["zdot"]})


@pytest.mark.parametrize("decide,expected", [(prop2_steps.decide_jdot, "holds"),
                                             (prop2_steps.decide_psi, "holds"),
                                             (prop2_steps.decide_c2, "fails")])
def test_step_verdicts(decide, expected):
    v = decide(QUICK)
    assert v.verdict == expected
    if expected == "fails":
        assert v.counterexample is not None


def test_c2_counterexample_is_equal_distances():
    v = prop2_steps.decide_c2(QUICK)
    d2 = [prop2_common.qparse(s) for s in v.counterexample["distances_squared"]]
    assert len(set(d2)) == 1 and sum(x - min(d2) for x in d2) == 0


@pytest.mark.slow
def test_sublevel_holds():
    assert prop2_steps.decide_sublevel(QUICK).verdict == "holds"


@pytest.mark.slow
def test_lemma3_use_fails_with_exact_counterexample():
    import sympy as sp

    v = prop2_lemma3.decide_lemma3_use(QUICK)
    assert v.verdict == "fails" and v.details["holds_for_trees"]
    inst = prop2_common.Instance.from_json(v.counterexample)
    q = prop2_common.exact_quantities(inst)
    assert prop2_common.in_psi(inst, q["y"]) and q["e_sq"] < q["c1"] ** 2
    # independent check: rank [B^T ⊗ I | D_z e] > rank (B^T ⊗ I)
    B = sp.zeros(inst.n, len(inst.edges))
    for k, (i, j) in enumerate(inst.edges):
        B[i, k], B[j, k] = 1, -1
    BtI = sp.kronecker_product(B.T, sp.eye(2))
    dze = sp.Matrix([sp.Rational(int(q["e"][k].p), int(q["e"][k].q)) * sp.Rational(int(c.p), int(c.q))
                     for k in range(len(inst.edges)) for c in q["z"][k]])
    assert BtI.row_join(dze).rank() > BtI.rank()


@pytest.mark.slow
def test_dze_lower_fails_and_corrected_holds():
    v = prop2_lemma3.decide_dze(QUICK)
    assert v.verdict == "fails"
    ce = v.counterexample
    assert Q(*map(int, ce["norm_Dze_sq"].split("/"))) < Q(*map(int, ce["c2_sq_times_norm_e_sq"].split("/")))
    assert prop2_lemma3.decide_dze_corrected(QUICK).verdict == "holds"


@settings(max_examples=40)
@given(seed=st.integers(0, 10**6))
def test_dze_corrected_inequality_property(seed):
    """||D_z e||^2 >= (c_1 - ||e||) ||e||^2 whenever ||e|| < c_1 (exact, random triangles)."""
    rng = np.random.default_rng(seed)
    x = [[Q(int(v), 4) for v in row] for row in rng.integers(-8, 8, size=(3, 2))]
    inst = prop2_common.Instance(n=3, edges=[(0, 1), (1, 2), (0, 2)], d2=[], actions=[], x=x)
    z2 = [sum(((x[i][a] - x[j][a]) ** 2 for a in range(2)), Q(0)) for i, j in inst.edges]
    inst.d2 = [v - Q(int(rng.integers(-3, 4)), 8) for v in z2]
    if min(inst.d2) <= 0:
        return
    q = prop2_common.exact_quantities(inst)
    if not q["e_sq"] < q["c1"] ** 2:
        return
    with flint.ctx.workprec(200):
        lhs = flint.arb(q["dze_sq"])
        rhs = (flint.arb(q["c1"]) - flint.arb(q["e_sq"]).sqrt()) * flint.arb(q["e_sq"])
        assert not (lhs < rhs)


@settings(max_examples=25)
@given(delta=st.floats(0.05, 3.0), theta=st.floats(0, 6.28))
def test_exact_delta_matches_core_b(delta, theta):
    from nnverify.geometry.actionset import action_set
    from nnverify.geometry.voronoi import delta as core_delta

    U = prop2_common.triangle_set(delta, theta)
    d2 = prop2_common.exact_delta_sq(U)
    res = core_delta(action_set(U), exact=True)
    assert float(d2) == pytest.approx(res.value**2, rel=1e-9)
    assert float(d2) == pytest.approx(delta**2, rel=1e-6)  # the triangle's delta is its radius


def test_exact_delta_rejects_unbounded_cell():
    with pytest.raises(ValueError):
        prop2_common.exact_delta_sq([[Q(0), Q(0)], [Q(1), Q(0)], [Q(0), Q(1)]])


@settings(max_examples=30)
@given(n=st.integers(3, 7), extra=st.integers(0, 4), seed=st.integers(0, 1000))
def test_cycle_vectors_span_kernel(n, extra, seed):
    rng = np.random.default_rng(seed)
    edges = [(int(rng.integers(0, v)), v) for v in range(1, n)]
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n) if (i, j) not in edges and (j, i) not in edges]
    for k in rng.permutation(len(pairs))[:extra]:
        edges.append(pairs[k])
    C = prop2_lemma3.cycle_vectors(n, edges)
    B = prop2_common.incidence(n, edges)
    assert len(C) == len(edges) - n + 1
    for c in C:
        assert np.all(B @ np.array(c) == 0)
    if C:
        assert np.linalg.matrix_rank(np.array(C, dtype=float)) == len(C)


@pytest.mark.slow
def test_prop2_fails_and_counterexample_rechecks():
    v = prop2.decide(QUICK)
    assert v.verdict == "fails"
    ce = v.counterexample
    facts = prop2.recheck(ce)
    assert facts["in_psi"] and facts["e_below_c1"] and facts["exceeds_paper_bound"]
    # independent re-check through the public API: load the instance as a System and ask
    # nnverify for phi_i exactly and for ||e||
    from nnverify.loop.graphs import Graph
    from nnverify.loop.system import formation_error, in_psi, make_system

    inst = prop2_common.Instance.from_json(ce)
    S = make_system(Graph(inst.n, inst.edges), agent_actions=inst.actions,
                    distances=[f"sqrt({prop2_common.qstr(v)})" for v in inst.d2])
    assert in_psi(S, inst.x, problem="formation", exact=True)
    e = formation_error(S, inst.x, exact=True)
    assert float(sum(t * t for t in e)) == pytest.approx(facts["norm_e"] ** 2, rel=1e-9)


def test_prop2_recheck_rejects_non_counterexample():
    inst = prop2_common.Instance(n=3, edges=[(0, 1), (1, 2), (0, 2)], d2=[Q(1), Q(1), Q(2)],
                                 actions=[prop2_common.triangle_set(0.5, 0.1)] * 3,
                                 x=[[Q(0), Q(0)], [Q(1), Q(0)], [Q(0), Q(1)]])  # e = 0: an equilibrium at the shape
    with pytest.raises(AssertionError):
        prop2.recheck(inst.as_json())


def test_instance_json_roundtrip():
    inst = prop2_common.Instance(n=2, edges=[(0, 1)], d2=[Q(3, 7)], actions=[[[Q(0), Q(0)], [Q(1, 3), Q(-2)]]] * 2,
                                 x=[[Q(1, 2), Q(0)], [Q(-5, 9), Q(4)]])
    back = prop2_common.Instance.from_json(inst.as_json())
    assert back.d2 == inst.d2 and back.x == inst.x and back.actions == inst.actions


@pytest.mark.slow
def test_corrected_obligations_hold_quick():
    for decide in (prop2_corrected.decide_tree, prop2_corrected.decide_rigid, prop2_corrected.decide_gram):
        v = decide(QUICK)
        assert v.verdict == "holds", v.details
        assert v.details["certified"] > 0 and v.details["violations"] == 0


def test_symbolic_steps_of_corrected_bounds():
    assert prop2_corrected._expansion_identity()
    assert prop2_corrected._gram_identity()
    rng = np.random.default_rng(0)
    for n in (3, 5):
        assert prop2_corrected._charpoly_relation(n, prop2_corrected._random_tree(n, rng))
    # the relation fails for a graph with a cycle (Ker B != 0 adds a zero eigenvalue to B^T B)
    assert not prop2_corrected._charpoly_relation(3, [(0, 1), (1, 2), (0, 2)])


def test_self_stress_equilibria():
    from proofs import prop2_stress

    v = prop2_stress.decide(QUICK)
    assert v.verdict == "holds" and v.details["exact_instances"] > 0
    inst = prop2_stress._exact_instance(np.random.default_rng(5))
    assert inst["request_is_zero"] and inst["e_nonzero"]
    # the same instance through the public API: x is in Psi for tiny action sets too
    from nnverify.loop.graphs import complete_graph
    from nnverify.loop.system import in_psi, make_system

    tiny = [[0, 0], [Q(1, 10**6), 0], [-Q(1, 10**6), 0], [0, Q(1, 10**6)], [0, -Q(1, 10**6)]]
    S = make_system(complete_graph(4), tiny, distances=[f"sqrt({v.p}/{v.q})" for v in inst["d2"]])
    assert in_psi(S, inst["x"], problem="formation", exact=True)
