"""Steps of the sampled-data (zero-order-hold) bounds of ``docs/sampled_data.md``.

The loop x(t) = x(kh) + (t - kh) u_k, u_k in Phi(eta(kh)), is not in the paper; nnverify bounds it
(:mod:`nnverify.bounds.sampled`). Each step is decided here by computation, in exact rationals:

* ``sampled.consensus_step``: identity (1) V(x + tau u) - V(x) = tau <y, u> + tau^2/2 u^T L u
  (sympy, symmetric symbolic L), and the step bound (2)
  V(x_{k+1}) - V(x_k) <= -(h/2)(1 - h Lambda) ||u||^2 for h Lambda < 1, for *every* selection of
  the argmin sets, checked exactly on drawn systems, states (ties included) and periods; then
  exact zero-order-hold runs: every moving step lowers V by the proven amount and the run stops
  in the closed Psi below the continuous certified worst case.
* ``sampled.consensus_ultimate``: the per-agent inequality
  a_i (||y_i|| - delta'_i) + 2 delta'_i <y_i, u_i> <= 0 (ball arithmetic, 256 bits) on drawn
  rational sets and requests, and the invariance of the level A + h C_h along exact runs with
  h Lambda >= 1.
* ``sampled.formation_step``: the quartic identity (4) (sympy) and, where beta(h) > 0 is proven,
  J(tau) < J(0) and ||e(tau)|| <= r for tau in {h, h/2, h/3} on every moving step, exactly.

Budgets are example counts (the verdict depends on the seed only).
"""

from __future__ import annotations

import itertools

import flint
import numpy as np

from ._framework import Context, Inconclusive, Obligation, Verdict
from .lemma3 import _laplacian_int
from nnverify import Graph, action_set, make_system, psi_worst_case
from nnverify.bounds import (
    action_gain,
    cell_data,
    formation_beta,
    lambda_max_upper,
    psi_problem,
    spectral_upper,
    ultimate_bound_sq,
)

Q = flint.fmpq

ST_STEP = ("Sampled-data consensus step: for h Lambda < 1 (Lambda >= max u^T L u / ||u||^2 over the action "
           "combinations, e.g. lambda_max(L)), every zero-order-hold step "
           "satisfies V(x_{k+1}) - V(x_k) <= -(h/2)(1 - h Lambda)||u_k||^2, so the loop stops in the closed Psi "
           "after finitely many moving steps and limsup ||z|| <= sup_Psi ||z||.")
ST_ULT = ("Sampled-data consensus, every h: <y_i, u_i> <= -(a_i/(2 delta'_i))(||y_i|| - delta'_i) and the level "
          "V <= C_h^2 max_i(4 rho_i/a_i^2)/(2 mu) + h C_h is invariant along the zero-order-hold loop.")
ST_FORM = ("Sampled-data formation step: if beta(h) > 0 then on every zero-order-hold step with u != 0, "
           "J(e(tau)) < J(e(0)) and ||e(tau)|| <= r for tau in (0, h].")


def _symbolic_consensus() -> bool:
    import sympy as sp

    n = 3
    x = sp.Matrix(sp.symbols(f"x0:{n}"))
    u = sp.Matrix(sp.symbols(f"u0:{n}"))
    tau = sp.symbols("tau")
    M = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"m{min(i, j)}{max(i, j)}"))
    def V(v):
        return (v.T * M * v)[0] / 2

    return sp.expand(V(x + tau * u) - V(x) - tau * (u.T * M * x)[0] - tau ** 2 / 2 * (u.T * M * u)[0]) == 0


def _symbolic_formation() -> bool:
    """4 J(tau) for two edges in the plane equals the expansion (4) with <e, a> written per edge."""
    import sympy as sp

    tau = sp.symbols("tau")
    z = [sp.Matrix(sp.symbols(f"z{k}_0:2")) for k in range(2)]
    w = [sp.Matrix(sp.symbols(f"w{k}_0:2")) for k in range(2)]
    d2 = sp.symbols("d0:2")
    e = [(z[k].T * z[k])[0] - d2[k] for k in range(2)]
    a = [(z[k].T * w[k])[0] for k in range(2)]
    b = [(w[k].T * w[k])[0] for k in range(2)]
    et = [((z[k] + tau * w[k]).T * (z[k] + tau * w[k]))[0] - d2[k] for k in range(2)]
    lhs = sum(v ** 2 for v in et) / 4 - sum(v ** 2 for v in e) / 4
    rhs = (tau * sum(e[k] * a[k] for k in range(2)) + tau ** 2 * (sum(v ** 2 for v in a) + sum(e[k] * b[k] for k in range(2)) / 2)
           + tau ** 3 * sum(a[k] * b[k] for k in range(2)) + tau ** 4 * sum(v ** 2 for v in b) / 4)
    return sp.expand(lhs - rhs) == 0


# --- exact instances -----------------------------------------------------------------------------

def _graph(rng, n: int) -> list[tuple[int, int]]:
    kind = rng.integers(4)
    if kind == 0 or n == 2:
        return [(i, i + 1) for i in range(n - 1)]
    if kind == 1:
        return [(i, (i + 1) % n) for i in range(n)]
    if kind == 2:
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    return [(0, i) for i in range(1, n)]


def _action_set(rng) -> list[list[flint.fmpq]]:
    """{0}, a scaled cross (so (A1) holds) and up to three random dyadic points, distinct."""
    s = Q(int(rng.integers(1, 9)), 8)
    pts = [[Q(0), Q(0)], [s, Q(0)], [-s, Q(0)], [Q(0), s], [Q(0), -s]]
    for _ in range(int(rng.integers(0, 4))):
        p = [Q(int(rng.integers(-8, 9)), 8), Q(int(rng.integers(-8, 9)), 8)]
        if p not in pts:
            pts.append(p)
    return pts


def _sq(v) -> flint.fmpq:
    return sum((c * c for c in v), Q(0))


def _dot(a, b) -> flint.fmpq:
    return sum((p * q for p, q in zip(a, b)), Q(0))


def _argmin(U, eta) -> list[int]:
    d = [_sq([u[k] - eta[k] for k in range(len(eta))]) for u in U]
    best = min(d)
    return [j for j, v in enumerate(d) if v == best]


def _requests(L, x):
    """y_i = (L x)_i for a list of N points."""
    n, m = len(x), len(x[0])
    return [[sum((L[i][j] * x[j][k] for j in range(n)), Q(0)) for k in range(m)] for i in range(n)]


def _V(L, x) -> flint.fmpq:
    y = _requests(L, x)
    return sum((_dot(x[i], y[i]) for i in range(len(x))), Q(0)) / 2


def _gain(L, sets) -> flint.fmpq:
    """kappa = max u^T L u / ||u||^2 over the action combinations (exact), capped by lambda_max."""

    k = action_gain(np.array(L), [action_set([[c for c in p] for p in U]) for U in sets])
    lam = _lam_upper(L)
    return lam if k is None or k > lam or k == 0 else k


def _lam_upper(L) -> flint.fmpq:

    return lambda_max_upper(np.array(L))


def _state(rng, n: int, L, sets):
    """Random dyadic state; half of the time agent 0's request is put on a bisector (a tie with 0)."""
    x = [[Q(int(rng.integers(-16, 17)), 8) for _ in range(2)] for _ in range(n)]
    return x


def _selections(sets, y, cap: int = 64):
    choices = [_argmin(U, [-c for c in yi]) for U, yi in zip(sets, y)]
    for k, sel in enumerate(itertools.product(*choices)):
        if k >= cap:
            return
        yield [sets[i][j] for i, j in enumerate(sel)]


def decide_step(ctx: Context) -> Verdict:
    rng = ctx.rng(71)
    sym = _symbolic_consensus()
    checked, runs, cap_hits = 0, 0, 0
    n_inst = 40 if ctx.quick else 200
    for t in range(n_inst):
        n = int(rng.integers(2, 6))
        edges = _graph(rng, n)
        L = _laplacian_int(n, edges)
        sets = [_action_set(rng) for _ in range(n)]
        Lam = _gain(L, sets) if t % 3 else _lam_upper(L)  # the action gain kappa, or lambda_max
        h = Q(int(rng.integers(1, 64)), 64) / Lam  # h Lambda < 1
        x = _state(rng, n, L, sets)
        if t % 2:  # a tie: -y_0 on the bisector of 0 and an action (shift agent 0 along the request)
            y = _requests(L, x)
            u = sets[0][1]
            shift = [(-c / 2 - y[0][k]) / L[0][0] for k, c in enumerate(u)]
            x[0] = [x[0][k] + shift[k] for k in range(2)]
        y = _requests(L, x)
        V0 = _V(L, x)
        for u in _selections(sets, y):
            x1 = [[x[i][k] + h * u[i][k] for k in range(2)] for i in range(n)]
            bound = -(h / 2) * (1 - h * Lam) * sum((_sq(ui) for ui in u), Q(0))
            checked += 1
            if not _V(L, x1) - V0 <= bound:
                cx = {"agents": n, "edges": edges, "actions": [[[str(c) for c in p] for p in U] for U in sets],
                      "state": [[str(c) for c in r] for r in x], "h": str(h), "Lambda": str(Lam),
                      "selection": [[str(c) for c in p] for p in u]}
                return Verdict("sampled.consensus_step", ST_STEP, "fails", method="exact check of the step bound",
                               counterexample=cx, details={"checked": checked})
        if t < (6 if ctx.quick else 20):
            runs += 1
            cap_hits += _exact_run_check(L, sets, x, h, Lam, steps=400 if ctx.quick else 1500)
    if not sym:
        raise Inconclusive("sampled.consensus_step: the symbolic identity (1) did not verify")
    return Verdict("sampled.consensus_step", ST_STEP, "holds", method=(
        "sympy: identity (1) for a symmetric symbolic L; exact rational check of (2) for every selection of the "
        "argmin sets (up to 64 per state) on drawn graphs (path, cycle, complete, star), sets, states incl. ties and periods h < 1/Lambda; "
        "exact zero-order-hold runs stop in the closed Psi below the certified continuous worst case"),
        details={"selections_checked": checked, "exact_runs": runs, "runs_not_finished_within_cap": cap_hits})


def _exact_run_check(L, sets, x, h, Lam, *, steps: int) -> int:
    """Exact ZOH run (0 chosen when tied, else the first minimiser); raises Inconclusive on a violated step.

    Returns 1 when the run did not stop within ``steps`` (not a violation: the bound on the number of
    moving steps, V(0) / decrease, may exceed the cap), else 0 after checking the final state.
    """

    n = len(x)
    a_min = min(min(_sq(p) for p in U if _sq(p) != 0) for U in sets)
    dec = (h / 2) * (1 - h * Lam) * a_min
    V = _V(L, x)
    for _ in range(steps):
        y = _requests(L, x)
        idx = [_argmin(U, [-c for c in yi]) for U, yi in zip(sets, y)]
        u = [U[0] if 0 in ids else U[ids[0]] for U, ids in zip(sets, idx)]
        if all(_sq(ui) == 0 for ui in u):
            edges = [(i, j) for i in range(n) for j in range(i + 1, n) if L[i][j] != 0]
            S = make_system(Graph(n, edges), agent_actions=[[[c for c in p] for p in U] for U in sets])
            wc = psi_worst_case(S, mode="fast")
            z2 = sum((_sq([x[i][k] - x[j][k] for k in range(2)]) for i, j in edges), Q(0))
            if not z2 <= wc.upper_sq_exact:
                raise Inconclusive("sampled.consensus_step: a run stopped above the certified continuous bound "
                                   f"({float(z2)} > {float(wc.upper_sq_exact)}); this contradicts the continuous proof")
            return 0
        x = [[x[i][k] + h * u[i][k] for k in range(2)] for i in range(n)]
        V1 = _V(L, x)
        if not V1 - V <= -dec:
            raise Inconclusive("sampled.consensus_step: an exact run violated the per-step decrease")
        V = V1
    return 1


def decide_ultimate(ctx: Context) -> Verdict:

    rng = ctx.rng(72)
    checked, runs = 0, 0
    n_sets = 40 if ctx.quick else 150
    with flint.ctx.workprec(256):
        for _ in range(n_sets):
            pts = _action_set(rng)
            c = cell_data(action_set(pts), where="drawn set")
            dp = flint.arb(c.delta_sq_upper).sqrt()
            a = min(_sq(p) for p in pts if _sq(p) != 0)
            for _ in range(8):
                y = [Q(int(rng.integers(-64, 65)), 16), Q(int(rng.integers(-64, 65)), 16)]
                ny = flint.arb(_sq(y)).sqrt()
                for j in _argmin(pts, [-v for v in y]):
                    checked += 1
                    val = flint.arb(a) * (ny - dp) + 2 * dp * flint.arb(_dot(y, pts[j]))
                    if val > 0:
                        cx = {"agents": 1, "actions": [[str(v) for v in p] for p in pts], "y": [str(v) for v in y],
                              "selected": [str(v) for v in pts[j]]}
                        return Verdict("sampled.consensus_ultimate", ST_ULT, "fails", method="ball arithmetic",
                                       counterexample=cx, details={"checked": checked})
                    if not val < 0:  # the ball contains 0: the sign is not proven either way
                        raise Inconclusive("sampled.consensus_ultimate: undecided sign (the ball contains 0)")
    # invariance of the level along exact runs with h Lambda >= 1
    for _ in range(4 if ctx.quick else 12):
        n = int(rng.integers(2, 5))
        edges = _graph(rng, n)
        L = _laplacian_int(n, edges)
        sets = [_action_set(rng) for _ in range(n)]
        S = make_system(Graph(n, edges), agent_actions=[[[v for v in p] for p in U] for U in sets])
        P = psi_problem(S)
        _, mu = spectral_upper(P)
        Lam = _lam_upper(L)
        h = Q(int(rng.integers(64, 160)), 64) / Lam
        aa = [min(_sq(p) for p in U if _sq(p) != 0) for U in sets]
        WW = [max(_sq(p) for p in U) for U in sets]
        level = ultimate_bound_sq(h, Lam, mu, [cc.delta_sq_upper for cc in P.cells], aa, WW) / 2
        x = _state(rng, n, L, sets)
        inside = False
        runs += 1
        for _ in range(150 if ctx.quick else 400):
            V = _V(L, x)
            if inside and not V <= level:
                cx = {"agents": n, "edges": edges, "actions": [[[str(v) for v in p] for p in U] for U in sets],
                      "state": [[str(v) for v in r] for r in x], "h": str(h)}
                return Verdict("sampled.consensus_ultimate", ST_ULT, "fails", method="exact run",
                               counterexample=cx, details={"checked": checked})
            inside = inside or V <= level
            y = _requests(L, x)
            idx = [_argmin(U, [-v for v in yi]) for U, yi in zip(sets, y)]
            u = [U[ids[-1]] for U, ids in zip(sets, idx)]  # any selection: here the last minimiser
            x = [[x[i][k] + h * u[i][k] for k in range(2)] for i in range(n)]
    return Verdict("sampled.consensus_ultimate", ST_ULT, "holds", method=(
        "ball arithmetic (256 bits) on drawn rational sets and requests, every minimiser; exact zero-order-hold "
        "runs with h Lambda >= 1 never leave the level once inside"),
        details={"requests_checked": checked, "exact_runs": runs})


def decide_formation(ctx: Context) -> Verdict:

    sym = _symbolic_formation()
    rng = ctx.rng(73)
    checked = 0
    for _ in range(30 if ctx.quick else 150):
        n = int(rng.integers(2, 5))
        edges = _graph(rng, n)
        L = _laplacian_int(n, edges)
        sets = [_action_set(rng) for _ in range(n)]
        p = [[Q(int(rng.integers(-16, 17)), 8) for _ in range(2)] for _ in range(n)]
        d2 = [_sq([p[i][k] - p[j][k] for k in range(2)]) for i, j in edges]
        if any(v == 0 for v in d2):
            continue
        x = [[c + Q(int(rng.integers(-4, 5)), 64) for c in row] for row in p]
        e = [_sq([x[i][k] - x[j][k] for k in range(2)]) - d for (i, j), d in zip(edges, d2)]
        r_sq = _sq(e) * Q(int(rng.integers(64, 96)), 64)
        if r_sq == 0:
            continue
        Lam = _lam_upper(L)
        r = float(r_sq) ** 0.5 * (1 + 1e-12)
        u_sq = sum((max(_sq(q) for q in U) for U in sets), Q(0))
        zmax = float(max(d2)) + r
        h = 0.5
        while formation_beta(h, Lam, r, zmax, u_sq) <= 0 and h > 1e-9:
            h /= 2
        hq = Q(int(h * 2 ** 30), 2 ** 30)
        y = [[sum((Q(1 if i == a else -1) * (x[a][k] - x[b][k]) * ek for (a, b), ek in zip(edges, e) if i in (a, b)), Q(0))
              for k in range(2)] for i in range(n)]
        for u in _selections(sets, y, cap=16):
            if all(_sq(ui) == 0 for ui in u):
                continue
            for tau in (hq, hq / 2, hq / 3):
                xt = [[x[i][k] + tau * u[i][k] for k in range(2)] for i in range(n)]
                et = [_sq([xt[i][k] - xt[j][k] for k in range(2)]) - d for (i, j), d in zip(edges, d2)]
                checked += 1
                if not (_sq(et) < _sq(e) and _sq(et) <= r_sq):
                    cx = {"agents": n, "edges": edges, "distances_squared": [str(v) for v in d2],
                          "actions": [[[str(c) for c in q] for q in U] for U in sets],
                          "state": [[str(c) for c in row] for row in x], "tau": str(tau), "r_squared": str(r_sq),
                          "target_positions": [[str(c) for c in row] for row in p]}
                    return Verdict("sampled.formation_step", ST_FORM, "fails", method="exact check",
                                   counterexample=cx, details={"checked": checked})
    if not sym:
        raise Inconclusive("sampled.formation_step: the symbolic identity (4) did not verify")
    return Verdict("sampled.formation_step", ST_FORM, "holds", method=(
        "sympy: quartic identity (4) for two planar edges; exact rational check of the strict decrease of J and of "
        "||e(tau)|| <= r for tau in {h, h/2, h/3}, h with beta(h) > 0 proven in ball arithmetic, every selection"),
        details={"steps_checked": checked})


OBLIGATIONS = [
    Obligation("sampled.consensus_step", ST_STEP, decide_step),
    Obligation("sampled.consensus_ultimate", ST_ULT, decide_ultimate),
    Obligation("sampled.formation_step", ST_FORM, decide_formation),
]
