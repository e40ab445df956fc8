"""The consistent (Krasovskii / Filippov) velocity at a switching state (private).

At a state x let A_i = phi_i(eta_i) be agent i's set of nearest actions.  The regularised
right-hand side is the product of the simplices conv(A_i) (agent-wise Krasovskii
regularisation).  A velocity u with u_i = sum_a w_{i,a} a is *consistent* (the motion it starts
is a genuine solution for small t > 0) iff every action with positive weight stays a nearest
action along the motion, to first order:

    supp(w_i) subset argmax_{a in A_i} <a, eta'_i>,   eta' = -H u,            (VI)

i.e. u solves the variational inequality <v - u, H u> >= 0 for all v in prod conv(A_i).
For consensus H = L (x) I is positive semidefinite, so (VI) is the optimality condition of
the convex QP  min 1/2 u^T (L (x) I) u  and eta' = -(L (x) I) u is unique.  A support with two or
more actions is a sliding mode: the weights are exactly those that keep eta_i on the
intersection of the switching surfaces <a - s_0, eta_i> = (||a||^2 - ||s_0||^2)/2.

We decide (VI) by enumerating supports (small per agent: card A_i <= m + 1 generically), in
order of increasing total size, each with a square linear solve (exact in fmpq, or float with
tolerances), and return the first consistent one.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

from nnverify.tolerances import FLOAT_EQ_RTOL, KKT_PIVOT_RTOL, PIVOT_RTOL, RANK_RTOL, SIM_RESIDUAL_RTOL, SIM_ZERO_ATOL
from nnverify.errors import SolverFailure
from nnverify.loop.sim_core import Model, dot, solve_linear, sub


@dataclass
class Mode:
    """A consistent velocity: supports and weights per agent, u, eta' and the tie sets T_i."""

    supports: tuple[tuple[int, ...], ...]
    weights: tuple[tuple[Any, ...], ...]
    u: list[list[Any]]
    d: list[list[Any]]
    tied: tuple[tuple[int, ...], ...]

    @property
    def sliding_agents(self) -> tuple[int, ...]:
        return tuple(i for i, s in enumerate(self.supports) if len(s) > 1)

    def is_zero(self) -> bool:
        return all(s == (0,) for s in self.supports)


def _subsets(A: tuple[int, ...]) -> list[tuple[int, ...]]:
    out: list[tuple[int, ...]] = []
    for r in range(1, len(A) + 1):
        out.extend(itertools.combinations(A, r))
    return out


def consistent_mode(model: Model, lin: Any, A: list[tuple[int, ...]], *, wtol: float, gtol: float,
                    max_combinations: int = 50000, prefer: list[tuple[int, ...]] | None = None) -> Mode:
    """Return a consistent velocity for the nearest-action sets ``A`` (see module docstring).

    Parameters
    ----------
    model, lin
        The closed loop and its linearisation data at x (``model.linearization(x)``).
    A
        ``A[i]``: sorted indices of agent i's nearest actions (card >= 1).
    wtol, gtol
        Float tolerances on negative weights and on the (VI) inequality; 0 in exact mode.
    prefer
        Optional per-agent support to try first (e.g. the previous interval's supports).

    Raises
    ------
    SolverFailure
        If no support is consistent (cannot happen in exact arithmetic, since (VI) always has
        a solution on a compact convex set; in float it signals a tolerance problem), or if
        the enumeration would exceed ``max_combinations``.
    """
    exact = model.exact
    n, m = model.n, model.m
    zero = model.zero
    if all(0 in Ai for Ai in A):  # u = 0 is consistent (eta' = 0): the state is in Psi
        zs = model.zeros()
        return Mode(tuple((0,) for _ in A), tuple((1,) for _ in A), zs, model.zeros(), tuple(A))
    free = [i for i in range(n) if len(A[i]) > 1]
    u0 = model.zeros()
    for i in range(n):
        if len(A[i]) == 1:
            u0[i] = list(model.actions[i][A[i][0]])
    d0 = model.eta_rate(lin, u0)
    if not free:
        return Mode(tuple(A), tuple((1,) for _ in A), u0, d0, tuple(A))
    resp = {(j, a): model.action_response(lin, j, a) for j in free for a in A[j]}
    # free agents interact only through edges between them: solve each component on its own
    chosen: dict[int, tuple[tuple[int, ...], tuple[Any, ...]]] = {}
    budget = [max_combinations]
    for group in _components(model, free):
        found = _search_group(model, A, group, d0, resp, prefer, wtol=wtol, gtol=gtol, budget=budget)
        if found is None:
            raise SolverFailure(
                f"no consistent (Krasovskii) velocity found for agents {group} with nearest-action sets "
                f"{[A[i] for i in group]}; float tolerances too tight or data degenerate (try exact=True)"
            )
        chosen.update(found)
    supports = list(tuple(a) for a in A)
    weights: list[tuple[Any, ...]] = [(1,) for _ in A]
    u = [list(v) for v in u0]
    for i in free:
        sup, wts = chosen[i]
        if len(sup) > 1:  # an action with weight 0 is tied but unused: not part of the slide
            keep = [(a, w) for a, w in zip(sup, wts) if (w != 0 if exact else w > wtol)]
            if not exact:
                tot = sum(w for _, w in keep)
                keep = [(a, w / tot) for a, w in keep]
            sup, wts = tuple(a for a, _ in keep), tuple(w for _, w in keep)
        supports[i] = sup
        weights[i] = wts
        acc = [zero] * m
        for w, a in zip(wts, sup):
            act = model.actions[i][a]
            acc = [acc[c] + w * act[c] for c in range(m)]
        u[i] = acc
    d = model.eta_rate(lin, u)
    tied = []
    for i in range(n):
        if len(A[i]) == 1:
            tied.append(A[i])
            continue
        s0 = supports[i][0]
        lim = 0 if exact else -gtol * (1.0 + model.amax1[i] * sum(map(abs, d[i])))
        keep = [a for a in A[i] if a in supports[i] or dot(model.diff(i, a, s0), d[i]) >= lim]
        tied.append(tuple(keep))
    if not model.formation and len(free) == n:
        rec = _recentre(model, u, tied, exact, wtol)
        if rec is not None:
            supports, weights, u = rec
    return Mode(tuple(supports), tuple(weights), u, d, tuple(tied))


def _recentre(model: Model, u, tied, exact: bool, wtol: float):
    """Remove the common translation of a consensus velocity when every agent is tied.

    Then u + 1 (x) c is consistent as well for every c keeping u_i + c in conv(T_i) (eta' does
    not change).  The Krasovskii regularisation of the composite map x -> Phi(-(L (x) I) x)
    only sees combinations realised by nearby states, which (e.g. two agents, eta_2 = -eta_1)
    excludes a drift of the centre of mass that the agent-wise product would allow; we take
    c = -mean(u) (centre of mass at rest) when it is admissible, else keep u.
    """
    n, m = model.n, model.m
    c = [-sum((u[i][k] for i in range(n)), model.zero) / n for k in range(m)]
    if all((v == 0) if exact else abs(v) <= SIM_ZERO_ATOL for v in c):
        return None
    sup, wts, un = [], [], []
    for i in range(n):
        v = [u[i][k] + c[k] for k in range(m)]
        w = _barycentric([model.actions[i][a] for a in tied[i]], v, exact, wtol)
        if w is None:
            return None
        keep = [(a, x) for a, x in zip(tied[i], w) if ((x != 0) if exact else x > wtol)]
        if not keep:
            return None
        sup.append(tuple(a for a, _ in keep))
        wts.append(tuple(x for _, x in keep))
        un.append(v)
    return sup, wts, un


def _barycentric(P, v, exact: bool, wtol: float):
    """Convex weights w with sum w_j P_j = v (None if v is not in conv P or P is degenerate)."""
    k = len(P)
    m = len(v)
    if k == 1:
        ok = all((P[0][c] == v[c]) if exact else abs(P[0][c] - v[c]) <= FLOAT_EQ_RTOL * (1 + abs(v[c])) for c in range(m))
        return [1] if ok else None
    if k > m + 1:
        return None
    # least-squares-free approach: pick k independent rows of [P^T; 1^T] w = [v; 1]
    rows = [[P[j][c] for j in range(k)] for c in range(m)] + [[1] * k]
    rhs = list(v) + [1]
    idx = _independent_rows(rows, rhs, exact=exact)
    if idx is None or len(idx) < k:
        return None
    sel = idx[:k] if len(idx) >= k else idx
    w = solve_linear([rows[r] for r in sel], [rhs[r] for r in sel], exact=exact, pivot_tol=PIVOT_RTOL)
    if w is None:
        return None
    for c in range(m):  # the rows not used must hold too
        r = sum((w[j] * P[j][c] for j in range(k)), 0 * w[0]) - v[c]
        if (r != 0) if exact else abs(r) > SIM_RESIDUAL_RTOL * (1 + abs(float(v[c]))):
            return None
    if any((x < 0) if exact else x < -wtol for x in w):
        return None
    return w if exact else [max(float(x), 0.0) for x in w]


def _components(model: Model, free: list[int]) -> list[list[int]]:
    """Connected components of the graph induced on the free (tied) agents."""
    fs = set(free)
    adj: dict[int, set[int]] = {i: set() for i in free}
    for p, q in model.edges:
        if p in fs and q in fs:
            adj[p].add(q)
            adj[q].add(p)
    seen: set[int] = set()
    out = []
    for i in free:
        if i in seen:
            continue
        stack, grp = [i], []
        seen.add(i)
        while stack:
            v = stack.pop()
            grp.append(v)
            for w in adj[v]:
                if w not in seen:
                    seen.add(w)
                    stack.append(w)
        out.append(sorted(grp))
    return out


def _ordered_combos(choices: list[list[tuple[int, ...]]], pref: list[tuple[int, ...] | None]):
    """All support combinations, ordered by how many agents deviate from ``pref``, then size."""
    k = len(choices)
    base = [pref[r] if pref[r] in choices[r] else None for r in range(k)]
    alts = [[c for c in choices[r] if c != base[r]] for r in range(k)]
    for dev in range(k + 1):
        batch = []
        for agents in itertools.combinations(range(k), dev):
            if any(base[r] is None for r in range(k) if r not in agents):
                continue
            pools = [alts[r] if r in agents else [base[r]] for r in range(k)]
            batch.extend(itertools.product(*pools))
        batch.sort(key=lambda cb: sum(len(s) for s in cb))
        yield from batch


def _search_group(model, A, group, d0, resp, prefer, *, wtol, gtol, budget):
    choices = [_subsets(A[i]) for i in group]
    pref = [None if prefer is None else prefer[i] for i in group]
    pos = {i: r for r, i in enumerate(group)}
    # start from the previous supports; an agent whose tie set grew (it just reached a surface)
    # starts from a slide over all its tied actions (pivoting drops what gets a negative weight)
    start = tuple(pref[r] if pref[r] is not None and set(pref[r]) == set(A[i]) else
                  (pref[r] if pref[r] is not None and set(pref[r]) <= set(A[i]) and len(A[i]) > 3 else A[i])
                  for r, i in enumerate(group))
    # 1. principal pivoting from the preferred supports: drop the most negative weight or add
    #    the most violating action, one change at a time (cheap; usually a few steps)
    cache: dict = {}

    def ev_of(cb):
        return _evaluate(model, A, group, cb, d0, resp, wtol=wtol, gtol=gtol, cache=cache)

    combo = start
    seen = set()
    best = start
    for _ in range(8 * len(group) + 8):
        if combo in seen:
            break
        seen.add(combo)
        budget[0] -= 1
        ev = ev_of(combo)
        if ev is None:
            break
        wts, negs, viols = ev
        if not negs and not viols:
            return {i: (combo[r], wts[r]) for r, i in enumerate(group)}
        best = combo
        cand = [(sev, 0, r, a) for sev, r, a in negs] + [(sev, 1, r, a) for sev, r, a in viols]
        sev, kind, r, a = max(cand)
        new = list(combo)
        if kind == 0:
            if len(new[r]) == 1:
                break
            new[r] = tuple(b for b in new[r] if b != a)
        else:
            new[r] = tuple(sorted(set(new[r]) | {a}))
        combo = tuple(new)
    # 2. exhaustive search ordered by distance from the last pivoting candidate
    for combo in _ordered_combos(choices, list(best)):
        if combo in seen:
            continue
        budget[0] -= 1
        if budget[0] < 0:
            raise SolverFailure(
                f"sliding-mode search exceeded max_combinations for agents {group} tied at once; "
                "the state is too degenerate to resolve"
            )
        ev = ev_of(combo)
        if ev is not None and not ev[1] and not ev[2]:
            return {i: (combo[r], ev[0][r]) for r, i in enumerate(group)}
    return None


def _evaluate(model: Model, A, free, combo, d0, resp, *, wtol: float, gtol: float, cache: dict | None = None):
    """Solve the sliding equations for the supports ``combo``; report what is violated.

    Agent r's velocity is written u_i = s_0 + sum_{a in S_r, a != s_0} lam_a (a - s_0), which
    builds sum(w) = 1 in; the unknowns are the lam (usually 1-3 of them).  Returns None if the
    system is singular, else (weights per agent, negative weights [(severity, r, action)],
    violated inequalities [(severity, r, action)]).
    """
    exact = model.exact
    m = model.m
    gset = {i: r for r, i in enumerate(free)}
    # eta' on the group with every agent at its reference action s_0
    dbase = {i: list(d0[i]) for i in free}
    for r, i in enumerate(free):
        for agent, v in resp[(i, combo[r][0])].items():
            acc = dbase.get(agent)
            if acc is not None:
                for c in range(m):
                    acc[c] = acc[c] + v[c]
    var = [(r, a) for r in range(len(free)) for a in combo[r][1:]]
    lam: list[Any] = []
    vresp = []
    if var:
        if cache is None:
            cache = {}
        for r, a in var:
            i = free[r]
            key = (i, a, combo[r][0])
            vr = cache.get(key)
            if vr is not None:
                vresp.append(vr)
                continue
            ra, r0 = resp[(i, a)], resp[(i, combo[r][0])]
            vr = cache[key] = {}
            for agent in ra.keys() | r0.keys():
                if agent in gset:
                    va = ra.get(agent)
                    v0 = r0.get(agent)
                    if va is None:
                        vr[agent] = [-c for c in v0]
                    elif v0 is None:
                        vr[agent] = list(va)
                    else:
                        vr[agent] = [va[c] - v0[c] for c in range(m)]
            vresp.append(vr)
        rows, rhs = [], []
        for r, a in var:
            i = free[r]
            nrm = model.diff(i, a, combo[r][0])
            rows.append([dot(nrm, vr[i]) if i in vr else 0 for vr in vresp])
            rhs.append(-dot(nrm, dbase[i]))
        lam = solve_linear(rows, rhs, exact=exact, pivot_tol=PIVOT_RTOL)
        if lam is None:
            # rank-deficient: the tied agents can also translate together (a direction of
            # ker(L (x) I)); take the solution of least sum ||u_i||^2 (unique, deterministic)
            lam = _least_norm(model, free, combo, var, rows, rhs)
            if lam is None:
                return None
    # weights
    weights: list[list[Any]] = [[1] for _ in free]
    k = 0
    for r in range(len(free)):
        extra = len(combo[r]) - 1
        if extra:
            ls = lam[k:k + extra]
            w0 = 1 - sum(ls[1:], ls[0])
            weights[r] = [w0] + list(ls)
            k += extra
    negs = []
    for r in range(len(free)):
        if len(combo[r]) == 1:
            continue
        for a, v in zip(combo[r], weights[r]):
            if (v < 0) if exact else (v < -wtol):
                negs.append((float(-v), r, a))
    if not exact:
        # clip round-off; the equations stay satisfied to the tolerance
        for r in range(len(free)):
            if len(combo[r]) > 1:
                ws = [max(float(v), 0.0) for v in weights[r]]
                tot = sum(ws)
                weights[r] = [v / tot for v in ws] if tot > 0 else ws
    # eta' on the group
    d = dbase
    if var:
        d = {i: list(v) for i, v in dbase.items()}
        for lv, vr in zip(lam, vresp):
            for agent, v in vr.items():
                acc = d[agent]
                for c in range(m):
                    acc[c] = acc[c] + lv * v[c]
    viols = []
    for r, i in enumerate(free):
        S = combo[r]
        di = d[i]
        lim = 0 if exact else gtol * (1.0 + model.amax1[i] * sum(map(abs, di)))
        for a in A[i]:
            if a in S:
                continue
            g = dot(model.diff(i, a, S[0]), di)
            if g > lim:
                viols.append((float(g), r, a))
    return [tuple(w) for w in weights], negs, viols


def _independent_rows(rows, rhs, *, exact: bool, tol: float = RANK_RTOL):
    """A maximal independent subset of the equations (None if they are inconsistent)."""
    n = len(rows[0]) if rows else 0
    basis: list[tuple[list[Any], Any, int]] = []  # reduced row, reduced rhs, pivot column
    keep = []
    for k, (row, b) in enumerate(zip(rows, rhs)):
        r = list(row)
        bb = b
        for br, bb0, pc in basis:
            f = r[pc]
            if f != 0:
                f = f / br[pc]
                r = [r[c] - f * br[c] for c in range(n)]
                bb = bb - f * bb0
        scale = max((abs(v) for v in row), default=0) if not exact else 0
        piv = None
        for c in range(n):
            if (r[c] != 0) if exact else (abs(r[c]) > tol * (1.0 + scale)):
                piv = c
                break
        if piv is None:
            if (bb != 0) if exact else (abs(bb) > SIM_RESIDUAL_RTOL * (1.0 + abs(b))):
                return None
            continue
        basis.append((r, bb, piv))
        keep.append(k)
    return keep


def _least_norm(model: Model, free, combo, var, rows, rhs):
    """min sum_i ||u_i||^2 subject to the sliding equations (KKT system, exact or float)."""
    exact = model.exact
    keep = _independent_rows(rows, rhs, exact=exact)
    if keep is None:
        return None
    nv = len(var)
    # u_i = s0_i + sum_a lam_a (a - s0_i): Q = D^T D (block diagonal), q = D^T s0
    dirs = []
    for r, a in var:
        i = free[r]
        dirs.append((r, sub(model.actions[i][a], model.actions[i][combo[r][0]]), model.actions[i][combo[r][0]]))
    zero = model.zero
    Q = [[zero] * nv for _ in range(nv)]
    q = [zero] * nv
    for p1, (r1, d1, s01) in enumerate(dirs):
        q[p1] = dot(d1, s01)
        for p2, (r2, d2, _s) in enumerate(dirs):
            if r1 == r2:
                Q[p1][p2] = dot(d1, d2)
    E = [rows[k] for k in keep]
    f = [rhs[k] for k in keep]
    ne = len(E)
    K = [list(Q[p]) + [E[k][p] for k in range(ne)] for p in range(nv)]
    K += [list(E[k]) + [zero] * ne for k in range(ne)]
    b = [-v for v in q] + list(f)
    sol = solve_linear(K, b, exact=exact, pivot_tol=KKT_PIVOT_RTOL)
    return None if sol is None else sol[:nv]
