"""Tests of nnverify.bounds.worst_case: certified enclosures of sup ||z|| over Psi."""

from __future__ import annotations

import itertools

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput, NotCertified
from nnverify.loop.graphs import complete_graph, cycle_graph, path_graph, star_graph
from nnverify.loop.system import in_psi as loop_in_psi
from nnverify.loop.system import make_system
from nnverify.bounds.worst_case import (
    psi_problem,
    psi_worst_case,
    spectral_upper,
    verify_worst_case,
)

SHAPES = {
    "cross": [(1, 0), (-1, 0), (0, 1), (0, -1)],
    "triangle": [(0, 1), (flint.fmpq(7, 8), flint.fmpq(-1, 2)), (flint.fmpq(-7, 8), flint.fmpq(-1, 2))],
}


def in_psi(S, x):
    """The closed Psi of the worst case, decided exactly."""
    return loop_in_psi(S, x, closed=True, exact=True)


GRAPHS = {"path": path_graph, "star": star_graph, "complete": complete_graph, "cycle": cycle_graph}


def _set(shape, k):
    s = flint.fmpq(2) ** k if k >= 0 else flint.fmpq(1, 2 ** (-k))
    return [[flint.fmpq(0), flint.fmpq(0)]] + [[flint.fmpq(a) * s, flint.fmpq(b) * s] for a, b in SHAPES[shape]]


def _system(graph, n, shapes, exps):
    G = GRAPHS[graph](max(n, 3) if graph == "cycle" else n)
    return make_system(G, agent_actions=[_set(sh, k) for sh, k in zip(shapes, exps)][: G.n_agents])


def brute_force_max(P) -> flint.fmpq:
    """Independent exact max of f over P: every n-subset of all constraint rows (tiny systems)."""
    N, m, n = P.n_agents, P.dimension, P.n
    rows = []
    for i, c in enumerate(P.cells):
        for a, b in zip(c.A_exact, c.b_exact):
            r = [flint.fmpq(0)] * (n + 1)
            r[0] = flint.fmpq(b)
            for k in range(N - 1):
                if i < N - 1 and k != i:
                    continue
                for d in range(m):
                    r[1 + k * m + d] = -flint.fmpq(a[d]) if i < N - 1 else flint.fmpq(a[d])
            rows.append(r)
    best = flint.fmpq(0)
    Li = P.Lhat_inv_exact
    for sub in itertools.combinations(range(len(rows)), n):
        M = flint.fmpq_mat([rows[r][1:] for r in sub])
        if M.rank() < n:
            continue
        v = M.solve(flint.fmpq_mat([[-rows[r][0]] for r in sub]))
        vv = [v[k, 0] for k in range(n)]
        if all(r[0] + sum((r[k + 1] * vv[k] for k in range(n)), flint.fmpq(0)) >= 0 for r in rows):
            val = sum((Li[a, b] * vv[a * m + d] * vv[b * m + d] for a in range(N - 1) for b in range(N - 1)
                       for d in range(m)), flint.fmpq(0))
            best = max(best, val)
    return best


small_systems = st.tuples(
    st.sampled_from(["path", "star", "complete"]), st.integers(2, 3),
    st.lists(st.sampled_from(["cross", "triangle"]), min_size=3, max_size=3),
    st.lists(st.integers(-2, 2), min_size=3, max_size=3),
)

@pytest.mark.slow
@settings(max_examples=12)
@given(small_systems)
def test_enclosure_contains_brute_force_maximum(t):
    S = _system(*t)
    P = psi_problem(S)
    exact = brute_force_max(P)
    for mode in ("fast", "sdp", "exact", "tight"):
        r = psi_worst_case(S, mode=mode)
        assert r.lower_sq_exact <= exact <= r.upper_sq_exact, mode
        assert r.lower ** 2 <= float(exact) * (1 + 1e-12) + 1e-300
        assert r.upper ** 2 >= float(exact) * (1 - 1e-12)
        verify_worst_case(S, r)
    assert psi_worst_case(S, mode="exact").upper_sq_exact == exact


@pytest.mark.parametrize("a", [flint.fmpq(1), flint.fmpq(2), flint.fmpq(1, 3)])
def test_closed_form_two_agents_cross(a):
    # Psi for K_2: w_1 in V, w_2 = -w_1 in V (square of side a), ||z||^2 = ||w_1||^2 <= a^2/2
    U = [[0, 0], [a, 0], [-a, 0], [0, a], [0, -a]]
    S = make_system(path_graph(2), U)
    r = psi_worst_case(S, mode="exact")
    assert r.lower_sq_exact == r.upper_sq_exact == a * a / 2
    assert r.gap == pytest.approx(1.0)


def test_closed_form_complete_graph_equals_corrected():
    # K_N: ||z||^2 = ||w||^2 / N; with cross cells the corners +-(a/2, a/2) balance to 0
    S = make_system(complete_graph(4), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    r = psi_worst_case(S, mode="exact")
    assert r.upper_sq_exact == flint.fmpq(4 * 1, 2) / 4


def test_witness_is_in_psi_exactly_and_scaling_out_leaves_psi():
    S = _system("path", 3, ["cross"] * 3, [1, -1, 1])
    r = psi_worst_case(S, mode="exact")
    assert in_psi(S, r.witness_exact)
    out = [[c * 3 for c in row] for row in r.witness_exact]
    assert not in_psi(S, out)
    assert in_psi(S, np.zeros((3, 2)))


def test_sdp_gap_small_on_paper_like_systems():
    rng = np.random.default_rng(5)
    for n in (4, 6, 7):
        d = rng.dirichlet(np.ones(n))
        sets = []
        for i in range(n):
            th = rng.uniform(0, 2 * np.pi)
            sets.append([[0, 0]] + [[2 * d[i] * np.sin(a + th), 2 * d[i] * np.cos(a + th)]
                                    for a in (0, 2 * np.pi / 3, 4 * np.pi / 3)])
        S = make_system(complete_graph(n), agent_actions=sets)
        r = psi_worst_case(S, mode="sdp")
        assert r.gap <= 1.05
        verify_worst_case(S, r)


def test_tampered_sdp_certificate_is_rejected():
    from dataclasses import replace

    S = _system("path", 4, ["triangle"] * 4, [0, -1, 1, 0])
    r = psi_worst_case(S, mode="sdp")
    assert r.certificate["kind"] == "sdp"
    verify_worst_case(S, r)
    tree = r.certificate["tree"]
    leaf = tree
    while "children" in leaf:
        leaf = leaf["children"][0]
    cert = leaf["certificate"]
    P = psi_problem(S)
    from nnverify.bounds.wc_certificate import verify_certificate

    verify_certificate(P, cert)
    with pytest.raises(NotCertified):
        verify_certificate(P, replace(cert, t=cert.t / 2))
    with pytest.raises(NotCertified):
        verify_certificate(P, replace(cert, lam=[-x if k == 0 else x for k, x in enumerate(cert.lam)] if cert.lam[0] != 0
                                      else [flint.fmpq(-1)] + list(cert.lam[1:])))
    with pytest.raises(NotCertified):
        verify_certificate(P, replace(cert, nu=list(cert.nu[:-1])))
    bad = replace(r, upper_sq_exact=r.upper_sq_exact / 2)
    with pytest.raises(NotCertified):
        verify_worst_case(S, bad)


def test_tampered_spectral_and_witness_are_rejected():
    from dataclasses import replace

    S = _system("star", 3, ["cross"] * 3, [0, 0, 0])
    r = psi_worst_case(S, mode="fast")
    assert r.certificate["kind"] == "spectral"
    verify_worst_case(S, r)
    cert = dict(r.certificate, mu=r.certificate["mu"] * 2)  # mu above lambda_2
    with pytest.raises(NotCertified):
        verify_worst_case(S, replace(r, certificate=cert))
    far = tuple(tuple(c * 5 for c in row) for row in r.witness_exact)
    with pytest.raises(NotCertified):
        verify_worst_case(S, replace(r, witness_exact=far))


def test_spectral_upper_matches_corrected_formula():
    S = _system("cycle", 5, ["cross"] * 5, [0, 1, -1, 0, 2])
    P = psi_problem(S)
    q, mu = spectral_upper(P)
    lam2 = np.linalg.eigvalsh(P.laplacian.astype(float))[1]
    assert float(mu) <= lam2
    formula = sum(c.delta ** 2 for c in P.cells) / lam2
    assert float(q) >= formula and float(q) <= formula * (1 + 1e-6)


def test_float_and_exact_action_sets_agree():
    pts = [[0, 0], [0.5, 0.25], [-0.75, 0.5], [0.125, -1.0]]
    Sf = make_system(path_graph(3), [list(map(float, p)) for p in pts])
    Se = make_system(path_graph(3), [[_q(c) for c in p] for p in pts])
    rf, re_ = psi_worst_case(Sf, mode="exact"), psi_worst_case(Se, mode="exact")
    assert rf.upper_sq_exact == re_.upper_sq_exact


def _q(c):
    n, d = float(c).as_integer_ratio()
    return flint.fmpq(n, d)


@settings(max_examples=8)
@given(small_systems, st.integers(0, 10_000))
def test_simulated_final_error_below_upper_and_corrected(t, seed):
    from nnverify.bounds.consensus import corrected_bound
    from nnverify.loop.simulation import simulate

    S = _system(*t)
    r = psi_worst_case(S, mode="sdp")
    res = simulate(S, problem="consensus", method="event", rng=seed, t_end=50.0)
    if res.reached_psi:
        assert res.final_error <= r.upper * (1 + 1e-9) + 1e-12
        assert res.final_error <= corrected_bound(S) * (1 + 1e-9) + 1e-12


BAD = [
    (psi_worst_case, ("not a system",), {}),
    (psi_worst_case, (None,), {"mode": "fast"}),
    (in_psi, ("nope", [[0, 0]]), {}),
]


@pytest.mark.parametrize("fn,args,kw", BAD)
def test_bad_input_raises(fn, args, kw):
    with pytest.raises(InvalidInput):
        fn(*args, **kw)


@pytest.mark.parametrize("kw", [{"mode": "slow"}, {"gap_target": 0.5}, {"gap_target": "x"}, {"restarts": 0},
                                {"time_budget": -1}, {"max_nodes": 0}])
def test_bad_options_raise(kw):
    S = make_system(path_graph(2), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    with pytest.raises(InvalidInput):
        psi_worst_case(S, **kw)


def test_bad_state_shape():
    S = make_system(path_graph(2), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    with pytest.raises(InvalidInput):
        in_psi(S, [[0, 0]])
    with pytest.raises(InvalidInput):
        in_psi(S, [[0, float("nan")], [0, 0]])


def test_a1_failure_is_invalid_input():
    with pytest.raises(InvalidInput):
        S = make_system(path_graph(2), [[0, 0], [1, 0], [0, 1]])
        psi_worst_case(S)


def test_branch_and_bound_tree_verifies_and_rejects_broken_covering():
    from nnverify.bounds.wc_bnb import verify_tree

    S = _system("path", 4, ["triangle", "cross", "triangle", "cross"], [1, -1, 0, 1])
    r = psi_worst_case(S, mode="sdp", gap_target=1.0, max_nodes=9)
    tree = r.certificate["tree"]
    P = psi_problem(S)
    assert verify_tree(P, tree) == r.upper_sq_exact
    if "children" in tree:
        a, c, s = tree["split"]
        broken = dict(tree, split=(a, c, s + 1))  # children no longer cover the parent
        with pytest.raises(NotCertified):
            verify_tree(P, broken)
        one = dict(tree, children=tree["children"][:1])
        with pytest.raises(NotCertified):
            verify_tree(P, one)


@pytest.mark.slow
def test_algebraic_action_sets_use_ball_arithmetic_and_agree_with_rational_approximation():
    U = [[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]]
    from nnverify.geometry.actionset import action_set

    Ua = action_set([[c if not isinstance(c, str) else __import__("sympy").sympify(c) for c in row] for row in U])
    S = make_system(path_graph(3), Ua)
    r = psi_worst_case(S, mode="sdp", max_nodes=5)
    verify_worst_case(S, r)
    # the closed invariant set of K_2-like chains: lower <= upper, both near the rational twin
    Uf = [[0.0, 0.0], [0.0, 1.0], [np.sqrt(3) / 2, -0.5], [-np.sqrt(3) / 2, -0.5]]
    rf = psi_worst_case(make_system(path_graph(3), Uf), mode="exact")
    assert r.lower <= rf.upper * (1 + 1e-9) and rf.lower <= r.upper * (1 + 1e-9)


@settings(max_examples=25)
@given(st.integers(1, 12), st.integers(0, 10**6), st.sampled_from([-1, 0, 1]))
def test_factor_pd_test_is_sound(n, seed, shift):
    from nnverify.numbers.psd import is_pd_by_factor, is_pd_ldl, is_pd_rational

    rng = np.random.default_rng(seed)
    A = rng.integers(-3, 4, (n, n))
    M = A @ A.T + shift * np.eye(n, dtype=int)
    Mq = [[flint.fmpq(int(v)) for v in row] for row in M]
    exact = is_pd_rational(Mq)
    assert exact == is_pd_ldl(Mq)
    if is_pd_by_factor(Mq):  # sound: never claims PD for a matrix that is not
        assert exact


def test_weighted_spectral_bound_certificate_and_tampering():
    from nnverify.bounds.wc_weighted import verify_weighted, weighted_bound

    S = _system("path", 5, ["cross"] * 5, [2, -2, -2, -2, 2])
    P = psi_problem(S)
    q, nu = weighted_bound(P)
    assert verify_weighted(P, nu) == q
    spec, _ = spectral_upper(P)
    assert q <= spec  # the optimised weights never lose to the uniform 1/lambda_2
    exact = psi_worst_case(S, mode="exact").upper_sq_exact
    assert exact <= q
    with pytest.raises(NotCertified):
        verify_weighted(P, [x / 4 for x in nu])
    with pytest.raises(NotCertified):
        verify_weighted(P, [-nu[0]] + list(nu[1:]))


def test_enumeration_verifier_is_independent_and_rejects_a_wrong_value():
    """The enumeration certificate is re-derived by a separately written brute force over
    every basis; a result claiming a different maximum is rejected."""
    import dataclasses

    import flint

    from nnverify import load_system
    from nnverify.errors import NotCertified
    from nnverify.bounds.worst_case import psi_worst_case, verify_worst_case

    from pathlib import Path

    S = load_system(Path(__file__).resolve().parents[1] / "examples" / "k3.json")
    r = psi_worst_case(S, mode="exact")
    assert r.certificate["kind"] == "enumeration"
    assert verify_worst_case(S, r) == r.upper_sq_exact
    forged = dataclasses.replace(r, upper_sq_exact=r.upper_sq_exact * flint.fmpq(9, 10))
    with pytest.raises(NotCertified):
        verify_worst_case(S, forged)


def test_witness_hint_is_certified_and_raises_the_lower_end():
    S = _system("path", 4, ["triangle", "cross", "triangle", "cross"], [1, -1, 0, 1])
    best = psi_worst_case(S, mode="exact")
    fast = psi_worst_case(S, mode="fast", restarts=1)
    hinted = psi_worst_case(S, mode="fast", restarts=1, witness_hint=best.witness)
    assert hinted.lower_sq_exact >= best.lower_sq_exact * (1 - flint.fmpq(1, 2**20))
    assert hinted.lower_sq_exact >= fast.lower_sq_exact
    verify_worst_case(S, hinted)
    # a state far outside Psi is not taken (the exact check decides)
    far = psi_worst_case(S, mode="fast", restarts=1, witness_hint=100 * np.arange(8.0).reshape(4, 2))
    assert far.lower_sq_exact == fast.lower_sq_exact
    with pytest.raises(InvalidInput):
        psi_worst_case(S, witness_hint=np.zeros((3, 2)))
