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

from ..errors import SolverFailure
from .sim_core import Model, dot, solve_linear, sub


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
    resp = {(j, a): model.response(lin, j, model.actions[j][a]) for j in free for a in A[j]}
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
        s0 = model.actions[i][supports[i][0]]
        keep = []
        for a in A[i]:
            g = dot(sub(model.actions[i][a], s0), d[i])
            if a in supports[i] or g >= -_scale(gtol, model.actions[i][a], s0, d[i], exact):
                keep.append(a)
        tied.append(tuple(keep))
    return Mode(tuple(supports), tuple(weights), u, d, tuple(tied))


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
    for combo in _ordered_combos(choices, pref):
        budget[0] -= 1
        if budget[0] < 0:
            raise SolverFailure(
                f"sliding-mode search exceeded max_combinations for agents {group} tied at once; "
                "the state is too degenerate to resolve"
            )
        res = _try_support(model, A, group, pos, combo, d0, resp, wtol=wtol, gtol=gtol)
        if res is not None:
            wts, _ = res
            return {i: (combo[r], wts[r]) for r, i in enumerate(group)}
    return None


def _scale(tol: float, a: Any, b: Any, d: Any, exact: bool) -> Any:
    if exact:
        return 0
    na = sum(abs(float(v)) for v in a) + sum(abs(float(v)) for v in b)
    nd = sum(abs(float(v)) for v in d)
    return tol * (1.0 + na * nd)


def _try_support(model: Model, A, free, pos, combo, d0, resp, *, wtol: float, gtol: float):
    exact = model.exact
    m = model.m
    unknowns = [(j, a) for r, j in enumerate(free) for a in combo[r]]
    nu = len(unknowns)
    rows: list[list[Any]] = []
    rhs: list[Any] = []
    for r, i in enumerate(free):
        S = combo[r]
        s0 = model.actions[i][S[0]]
        for a in S[1:]:
            nrm = sub(model.actions[i][a], s0)
            row = []
            for (j, b) in unknowns:
                ri = resp[(j, b)].get(i)
                row.append(dot(nrm, ri) if ri is not None else 0)
            rows.append(row)
            rhs.append(-dot(nrm, d0[i]))
        rows.append([1 if j == i else 0 for (j, _b) in unknowns])
        rhs.append(1)
    if nu == len(free):  # every free agent on a single action: nothing to solve
        w = [1] * nu
    else:
        w = solve_linear(rows, rhs, exact=exact, pivot_tol=1e-12)
        if w is None:
            return None
    # weights must be >= 0
    if exact:
        if any(v < 0 for v in w):
            return None
    else:
        if any(v < -wtol for v in w):
            return None
        w = [max(v, 0.0) for v in w]
    # eta' on the free agents
    dfree = {}
    for i in free:
        acc = list(d0[i])
        for (j, b), wv in zip(unknowns, w):
            ri = resp[(j, b)].get(i)
            if ri is not None:
                acc = [acc[c] + wv * ri[c] for c in range(m)]
        dfree[i] = acc
    # the supports must be the maximisers of <a, eta'_i> over A_i
    for r, i in enumerate(free):
        S = combo[r]
        s0 = model.actions[i][S[0]]
        for a in A[i]:
            if a in S:
                continue
            g = dot(sub(model.actions[i][a], s0), dfree[i])
            if exact:
                if g > 0:
                    return None
            elif g > _scale(gtol, model.actions[i][a], s0, dfree[i], False):
                return None
    out = []
    k = 0
    for r in range(len(free)):
        out.append(tuple(w[k:k + len(combo[r])]))
        k += len(combo[r])
    return out, dfree
