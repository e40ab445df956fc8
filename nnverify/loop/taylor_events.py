"""Event functions along one validated step: Taylor models in t and certified root isolation (private).

On a validated step of length h from the ball x0 (nnverify.loop.taylor), every event function
g_j of the arc (sliding weights, gaps g_{i,c}) satisfies, for each solution from x0 and every
t in [0, h],

    g_j(x(t)) in sum_{k <= K} p_jk t^k + r_j t^(K+1),
    d/dt g_j(x(t)) in sum_{1 <= k <= K} k p_jk t^(k-1) + (K+1) r_j t^K,

with p_jk the Taylor coefficients of t -> g_j(x(t)) enclosed over the start ball x0 and r_j the
coefficient K+1 enclosed over the a-priori box B (Lagrange remainder; the flow is autonomous, so
the (K+1)-th derivative at xi is (K+1)! times the (K+1)-th coefficient from the point x(xi) in B).
The derivative has the same form (its K-th coefficient is (K+1) p_j,K+1).  On affine arcs the
g_j are cubic in t and the model is exact (no remainder).

A *fresh* function (an action tied at the event that starts the arc) vanishes at the start
together with its first ``o - 1`` coefficients (structurally, at the true start state); then
g_j(t) / t^o is enclosed by the quotient model sum_{k >= o} p_jk t^(k-o) + r_j t^(K+1-o), whose
positivity certifies g_j > 0 on (0, h] away from the wide constant term.

The first event on [0, h] is found by bisection on cells (only the functions not yet certified
positive on a cell are looked at in its halves), isolated by interval Newton in ball arithmetic
(sign change g_j(lo) > 0 > g_j(hi) certified, g_j' < 0 on the bracket: exactly one root), or the
step is cut just before an event that sits at its end.
"""

from __future__ import annotations

from typing import Any

import flint

from nnverify.loop.taylor import REMAINDER_PREC, Uncertified, arb, arb_series

#: interval Newton stops when the bracket is this narrow relative to its position (or stalls)
NEWTON_RTOL = 2.0 ** -100
NEWTON_MAX = 40
#: cells narrower than h * 2**-MIN_CELL_EXP are not split further (the run is refused)
MIN_CELL_EXP = 44
#: a single suspect function is isolated on cells at most h * 2**-ISOLATE_EXP wide
ISOLATE_EXP = 4


def _coeffs(v, n: int) -> list[Any]:
    cs = v.coeffs() if isinstance(v, arb_series) else [v]
    cs = list(cs[:n])
    return cs + [arb(0)] * (n - len(cs))


def _horner(cs: list[Any], T) -> Any:
    acc = cs[-1]
    for c in reversed(cs[:-1]):
        acc = acc * T + c
    return acc


class EventModel:
    """Taylor models of every event function on one step [0, h] (see module docstring)."""

    def __init__(self, p: list[list[Any]], r: list[Any] | None, h: float, fresh: dict[int, int]) -> None:
        self.h = h
        self.fresh = dict(fresh)
        # value, derivative and (fresh) quotient coefficient lists; the remainder is the last one
        self.val = [list(pj) + ([rj] if r is not None else []) for pj, rj in zip(p, r if r is not None else [None] * len(p))]
        self.der = []
        for cs in self.val:
            d = [k * c for k, c in enumerate(cs) if k > 0]
            self.der.append(d if d else [arb(0)])
        self.quo = {j: self.val[j][o:] or [arb(0)] for j, o in self.fresh.items()}

    @classmethod
    def from_series(cls, F, X0: list[Any], XB: list[Any] | None, K: int, h: float, fresh: dict[int, int]):
        """Models from the Taylor series X0 of x through x0 (orders 0..K) and XB through the box B
        (orders 0..K+1); XB None: x is affine (X0 exact of order 1), the models are exact."""
        if flint.ctx.cap < K + 2:  # arb_series would silently drop the remainder's order
            raise ValueError(f"flint.ctx.cap = {flint.ctx.cap} < {K + 2}: raise it for order-{K} event models")
        if XB is None:
            vals = F.events([arb_series(c, prec=4) for c in X0])[0]
            return cls([_coeffs(v, 4) for v in vals], None, h, fresh)
        vals = F.events([arb_series(c, prec=K + 1) for c in X0])[0]
        prec = flint.ctx.prec
        flint.ctx.prec = REMAINDER_PREC
        try:
            rems = F.events([arb_series(c, prec=K + 2) for c in XB])[0]
        finally:
            flint.ctx.prec = prec
        return cls([_coeffs(v, K + 1) for v in vals], [_coeffs(v, K + 2)[K + 1] for v in rems], h, fresh)

    @property
    def n(self) -> int:
        return len(self.val)

    def value(self, j: int, T) -> Any:
        """g_j on the time ball T (within [0, h]): Horner, intersected with the mean-value form."""
        v = _horner(self.val[j], T)
        if T.rad() > 0:
            c = T.mid()
            mv = _horner(self.val[j], c) + _horner(self.der[j], T) * (T - c)
            v = v.intersection(mv) if v.overlaps(mv) else mv
        return v

    def deriv(self, j: int, T) -> Any:
        return _horner(self.der[j], T)

    def positive(self, j: int, T) -> bool:
        """g_j > 0 on T (fresh functions: on T minus {0}, by their quotient model)."""
        if j in self.quo:
            return bool(_horner(self.quo[j], T) > 0)
        return bool(self.value(j, T) > 0)


def cell(a: float, b: float):
    """The time ball [a, b] (float ends, enclosed outward by the arb radius rounding)."""
    return arb(a).union(arb(b))


def first_event(ev: EventModel, budget: Any):
    """The first event on [0, h] (see module docstring).

    Returns None (no event on [0, h]), ("cut", a) (cut the step at a > 0: an event sits at its
    end) or ("event", X, j): every function > 0 before X (a ball), g_j has exactly one root on
    [0, h] inside X and it is the first root of any event function.
    """
    h = ev.h
    minw = h * 2.0 ** -MIN_CELL_EXP
    iso = h * 2.0 ** -ISOLATE_EXP
    stack = [(0.0, h, tuple(range(ev.n)))]
    while stack:
        a, b, js = stack.pop()
        budget.take()
        T = cell(a, b)
        bad = [j for j in js if not ev.positive(j, T)]
        if not bad:
            continue
        if len(bad) == 1 and (b - a <= iso):
            got = _isolate(ev, a, b, bad[0], budget)
            if got is None:
                continue
            if got != "split":
                return got
        if b - a <= minw:
            what = f"the enclosure cannot separate the events {bad}" if len(bad) > 1 else \
                f"event function {bad[0]}: no certified crossing"
            raise Uncertified(f"{what} near t+{a:.6g}")
        mid = 0.5 * (a + b)
        stack.append((mid, b, tuple(bad)))
        stack.append((a, mid, tuple(bad)))
    return None


def _sign(v) -> int:
    return 1 if bool(v > 0) else -1 if bool(v < 0) else 0


def _isolate(ev: EventModel, a: float, b: float, j: int, budget: Any):
    """Only g_j is not certified positive on [a, b]; everything is positive on [0, a].

    Returns None (g_j > 0 on [a, b] after all), "split", ("cut", a) or ("event", X, j).
    """
    h = ev.h
    if a == 0.0 and not ev.positive(j, arb(0)):
        raise Uncertified(f"event function {j} is not certifiably positive at the start of an arc")
    budget.take()
    fb = _sign(ev.value(j, arb(b)))
    while fb == 0:  # the root is near b: widen the cell (the others must stay positive)
        if b >= h:
            return ("cut", a) if a > 0.0 else "split"
        nb = min(h, b + 2 * (b - a))
        budget.take()
        T = cell(b, nb)
        others = [i for i in range(ev.n) if i != j and not ev.positive(i, T)]
        if others:
            return "split"
        b = nb
        fb = _sign(ev.value(j, arb(b)))
    D = ev.deriv(j, cell(a, b))
    if fb > 0:
        return None if bool(D < 0) else "split"
    if not bool(D < 0):
        return "split"
    # g_j(a) > 0 (positive on the cell before), g_j(b) < 0, g_j' < 0: one root in [a, b]
    X = cell(a, b)
    for _ in range(NEWTON_MAX):
        budget.take()
        m = X.mid()
        N = m - ev.value(j, m) / ev.deriv(j, X)
        if not N.overlaps(X):
            raise Uncertified(f"event function {j}: interval Newton lost the root near t+{a:.6g}")
        Xn = X.intersection(N)
        if float(Xn.rad()) >= 0.5 * float(X.rad()) or float(Xn.rad()) <= NEWTON_RTOL * (1.0 + abs(float(m))):
            X = Xn
            break
        X = Xn
    return ("event", X, j)
