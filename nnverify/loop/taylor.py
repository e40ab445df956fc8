"""Validated interval Taylor enclosures of formation arcs (private; python-flint ``arb``).

On an arc of the formation loop (eq:cl_z_nnc) the supports S_i are fixed.  Agent i moves with
u_i = s0_i + sum_{a in S_i, a != s0_i} lam_a (a - s0_i); non-sliding agents (card S_i = 1)
have a constant action, sliding agents the equivalent control that keeps eta_i on the
switching surfaces <a - s0_i, eta_i> = (|a|^2 - |s0_i|^2) / 2: with eta' = -H(x) u and, edge-wise,
h_k = e_k v_k + 2 z_k <z_k, v_k> (v_k = u_p - u_q, e_k of eq:error_vec),

    <a - s0_i, sum_k b_ik h_k> = 0     (each sliding agent i, each a in S_i \\ {s0_i}),

a square linear system M(x) lam = r(x) whose entries are polynomial in x, so x' = u(x) is
rational in x.  Everything below is written once for a scalar type with + - * / and used with

* ``arb_series`` (Taylor coefficients in t, by Picard iteration: iteration j fixes order j),
* ``arb`` (interval evaluation on boxes: the a-priori enclosure and the event functions).

One validated step of length h (:meth:`ArcField.step`): Taylor coefficients c_0..c_K of the
solutions through the ball x0; an a-priori box B with x0 + [0, h] f(B) inside B (then every
solution from x0 stays in B on [0, h], Picard-Lindeloef); the Lagrange remainder
c_{K+1}(B) t^{K+1} with c_{K+1} evaluated on B.  Then x(t) is in
sum_k c_k t^k + c_{K+1}(B) t^{K+1} for every t in [0, h] (componentwise Taylor theorem).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import math

import flint
import numpy as np

from nnverify.tolerances import TAYLOR_BOX_INFLATE
from nnverify.loop.taylor_fast import Plan

arb = flint.arb
arb_series = flint.arb_series


def _coeffs(f):
    return f.coeffs() if isinstance(f, arb_series) else [f]


def _padded(cs: list[Any], n: int) -> list[Any]:
    """The coefficient list cs cut or padded with zeros to length n."""
    return cs[:n] + [arb(0) for _ in range(n - len(cs))]


def _nonzero(v) -> bool:
    """v (or its constant term) is certifiably nonzero."""
    if isinstance(v, arb_series):
        v = v[0]  # the constant term (0 for the empty series)
    elif not isinstance(v, arb):
        v = arb(v)
    return bool(v.is_finite()) and not v.contains(0)


#: first step length proposed / the estimate from the coefficients' decay (the remainder over
#: the a-priori box is wider than that estimate)
PROPOSAL_FACTOR = 0.7
#: working precision (bits) of the Taylor coefficients through the a-priori box (remainder only)
REMAINDER_PREC = 64


def _lin(c: list[Any], v: list[Any]):
    """sum_k c_k v_k, skipping exact zeros of c."""
    acc = None
    for ck, vk in zip(c, v):
        if ck.is_zero():
            continue
        t = ck * vk
        acc = t if acc is None else acc + t
    return acc if acc is not None else 0 * v[0]


class Uncertified(Exception):
    """The enclosure could not decide something (the message says what)."""


def dot(a, b):
    if len(a) == 2:  # m = 2 (the paper's plane): the same two products and sum, without the loop
        return a[0] * b[0] + a[1] * b[1]
    acc = a[0] * b[0]
    for p, q in zip(a[1:], b[1:]):
        acc = acc + p * q
    return acc


def _mid(v) -> float:
    if isinstance(v, arb_series):
        cs = v.coeffs()
        v = cs[0] if cs else arb(0)
    return float(v.mid()) if isinstance(v, arb) else float(v)


def preconditioner(Mat: list[list[Any]]):
    """C ~ mid(M)^-1 in floats (None when mid(M) is numerically singular)."""
    M = np.array([[_mid(v) for v in row] for row in Mat])
    if not np.all(np.isfinite(M)):
        return None
    try:
        C = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(C)):
        return None
    return [[arb(float(c)) for c in row] for row in C]


#: pass as ``C`` to :func:`solve` for plain elimination
NO_PRECONDITIONER: list = []


def solve(Mat: list[list[Any]], rhs: list[Any], C: list[list[Any]] | None = None) -> list[Any]:
    """Preconditioned Gaussian elimination; raises Uncertified.

    The system is first multiplied by a float matrix C ~ mid(M)^-1 (exact binary entries, so
    C M lam = C r has the same solutions when C is regular, which the certified nonzero pivots of
    C M ~ I prove); interval elimination on C M then stays tight.  No pivoting: arb/arb_series
    have no order.  n <= 2: division or Cramer's rule.
    """
    n = len(rhs)
    if n <= 2:
        return _solve_small(Mat, rhs)
    if C is None:
        C = preconditioner(Mat)
    if C is not None and C is not NO_PRECONDITIONER:
        Cq = C
        Mat = [[_lin(Cq[r], [Mat[k][j] for k in range(n)]) for j in range(n)] for r in range(n)]
        rhs = [_lin(Cq[r], rhs) for r in range(n)]
    A = [list(r) + [b] for r, b in zip(Mat, rhs)]
    try:
        for c in range(n):
            piv = A[c][c]
            if not _nonzero(piv):
                raise ZeroDivisionError
            for r in range(c + 1, n):
                f = A[r][c] / piv
                # entry (r, c) itself (~0) is never read again: columns > c only
                Ar, Ac = A[r], A[c]
                A[r] = Ar[:c + 1] + [Ar[j] - f * Ac[j] for j in range(c + 1, n + 1)]
        x = [None] * n
        for r in range(n - 1, -1, -1):
            acc = A[r][n]
            for j in range(r + 1, n):
                acc = acc - A[r][j] * x[j]
            if not _nonzero(A[r][r]):
                raise ZeroDivisionError
            x[r] = acc / A[r][r]
    except (ValueError, ZeroDivisionError):
        raise Uncertified("the equivalent-control system is not certifiably regular on the enclosure") from None
    return x


def _solve_small(Mat: list[list[Any]], rhs: list[Any]) -> list[Any]:
    """n = 1 or 2: division, Cramer's rule (the determinant certified nonzero)."""
    if len(rhs) == 1:
        if not _nonzero(Mat[0][0]):
            raise Uncertified("the equivalent-control system is not certifiably regular on the enclosure")
        return [rhs[0] / Mat[0][0]]
    (a, b), (c, d) = Mat
    det = a * d - b * c
    if not _nonzero(det):
        raise Uncertified("the equivalent-control system is not certifiably regular on the enclosure")
    return [(rhs[0] * d - b * rhs[1]) / det, (a * rhs[1] - c * rhs[0]) / det]


class ArcField:
    """The right-hand side and event functions of one formation arc (fixed supports).

    Parameters
    ----------
    n, m, edges
        N, m and the edge list (edge k = (p, q), z_k = x_p - x_q).
    actions
        ``actions[i][a]``: action a of U_i (floats, taken exactly as binary numbers).
    d2
        d_k^2 per edge (floats, exact binary values).
    supports
        S_i per agent (S_i[0] is the reference action s0_i).
    watch
        Per agent, the actions whose gap g_{i,c} = |c|^2 - |s0|^2 - 2 <c - s0, eta_i> is watched.
    """

    def __init__(self, n: int, m: int, edges, actions, d2, supports, watch) -> None:
        self.n, self.m = n, m
        self.edges = [(int(p), int(q)) for p, q in edges]
        self.A = [[[arb(float(c)) for c in a] for a in U] for U in actions]
        self.d2 = [arb(float(v)) for v in d2]
        self.supports = [tuple(s) for s in supports]
        self.inc = [[] for _ in range(n)]  # (edge, sign b_ik)
        for k, (p, q) in enumerate(self.edges):
            self.inc[p].append((k, 1))
            self.inc[q].append((k, -1))
        self.u0 = [list(self.A[i][s[0]]) for i, s in enumerate(self.supports)]
        self.unk = []  # (agent, action, direction a - s0)
        for i, s in enumerate(self.supports):
            for a in s[1:]:
                self.unk.append((i, a, [p - q for p, q in zip(self.A[i][a], self.A[i][s[0]])]))
        self.nl = len(self.unk)
        self._C = None  # preconditioner of the equivalent-control system (reset per step)
        # sparsity of the equivalent-control system: edges incident to each unknown's agent
        self._kl = sorted({(k, l) for l, (j, _a, _d) in enumerate(self.unk) for k, _b in self.inc[j]})
        self._kz = sorted({k for (i, _a, _d) in self.unk for k, _b in self.inc[i]})
        self._cols = []
        for (i, _a, _d) in self.unk:
            row = []
            for col, (j, _b2, _dl) in enumerate(self.unk):
                terms = []
                for k, b in self.inc[i]:
                    p, q = self.edges[k]
                    if j in (p, q):
                        terms.append((k, b * (1 if j == p else -1)))
                if terms:
                    row.append((col, terms))
            self._cols.append(row)
        # owner (agent, action) of each weight event function, in the order of events()
        self.weight_owner = [(i, a) for (i, a, _d) in self.unk]
        self.weight_owner += [(i, s[0]) for i, s in enumerate(self.supports) if len(s) > 1]
        v0 = [[self.u0[p][c] - self.u0[q][c] for c in range(m)] for p, q in self.edges]
        self.v0 = v0
        self.dd = [[dot(dr, dl) for (_j, _b, dl) in self.unk] for (_i, _a, dr) in self.unk]
        self.dv0 = [[dot(dr, v0[k]) for k in range(len(self.edges))] for (_i, _a, dr) in self.unk]
        self.hdd = [[v / 2 for v in row] for row in self.dd]  # halves: exact (dyadic)
        self.hdv0 = [[v / 2 for v in row] for row in self.dv0]
        self.gaps = []  # (agent, action, c - s0, |c|^2 - |s0|^2)
        for i in range(n):
            s0 = self.A[i][self.supports[i][0]]
            for c in watch[i]:
                a = self.A[i][c]
                self.gaps.append((i, c, [p - q for p, q in zip(a, s0)], dot(a, a) - dot(s0, s0)))
        self._series_consts: dict = {}
        self.dl = [dl for (_i, _a, dl) in self.unk]
        self._plan = None  # the compiled velocity (full=False) of the arc's shape, on first use
        self._plan_args: dict = {}
        self._rest = [k for k in range(len(self.edges)) if k not in set(self._kz)]

    def _consts(self, x):
        """The arc's constants in the scalar type of x: the arbs themselves, or (x series) the
        arb_series that python-flint's operators would coerce them to (same precision and cap, so
        every result is bit-identical; converted once per precision instead of once per op)."""
        if not isinstance(x[0], arb_series):
            return None
        key = (flint.ctx.prec, flint.ctx.cap)
        c = self._series_consts.get(key)
        if c is None:
            S = arb_series
            c = _SeriesConsts(
                d2=[S(v) for v in self.d2],
                dl=[[S(v) for v in dl] for (_i, _a, dl) in self.unk],
                v0=[[S(v) for v in row] for row in self.v0],
                hdv0=[[S(v) for v in row] for row in self.hdv0],
                hdd=[[S(v) for v in row] for row in self.hdd],
                u0=[[S(v) for v in row] for row in self.u0],
                gdc=[[S(v) for v in dc] for (_i, _c, dc, _cst) in self.gaps],
                gcst=[S(cst) for (_i, _c, _dc, cst) in self.gaps],
                zero=S(0), one=S(1), two=S(2))
            self._series_consts[key] = c
        return c

    # -- the field ------------------------------------------------------------------------
    def _ze(self, x, ks=None):
        """z_k and e_k (eq:error_vec) for the edges ks (all edges when None), keyed by edge."""
        m = self.m
        Z, E = {}, {}
        sc = self._consts(x)
        d2 = self.d2 if sc is None else sc.d2
        edges = self.edges
        for k in (range(len(edges)) if ks is None else ks):
            p, q = edges[k]
            p, q = p * m, q * m
            z = [x[p + c] - x[q + c] for c in range(m)]
            Z[k] = z
            E[k] = dot(z, z) - d2[k]
        return Z, E

    def lam(self, Z, E):
        """The sliding multipliers lam (empty when no agent slides)."""
        if not self.nl:
            return []
        # each row r halved: sum_k b_ik (e_k <d_r, v_k> / 2 + <d_r, z_k> <z_k, v_k>) = 0 (no factor 2)
        # the constants in the scalar type of Z (the same values python-flint would coerce to)
        sc = self._consts(Z[self._kz[0]])
        if sc is None:
            dls, v0, hdv0, hdd = [d for (_j, _a, d) in self.unk], self.v0, self.hdv0, self.hdd
            zero = 0 * E[self._kz[0]]
        else:
            dls, v0, hdv0, hdd = sc.dl, sc.v0, sc.hdv0, sc.hdd
            zero = sc.zero * E[self._kz[0]]
        zd = {(k, l): dot(Z[k], dls[l]) for k, l in self._kl}  # <z_k, a_l - s0>
        zv0 = {k: dot(Z[k], v0[k]) for k in self._kz}
        M = [[zero] * self.nl for _ in range(self.nl)]
        rhs = []
        for r, (i, _a, _dr) in enumerate(self.unk):
            acc = zero
            hdv, hdv_c = self.hdv0[r], hdv0[r]
            for k, b in self.inc[i]:
                t = zd[k, r] * zv0[k]
                if not hdv[k].is_zero():
                    t = t + E[k] * hdv_c[k]
                acc = acc - t if b > 0 else acc + t  # rhs = -sum
            rhs.append(acc)
            hddr, hddr_c = self.hdd[r], hdd[r]
            for col, terms in self._cols[r]:
                se, sz = zero, zero
                for k, sgn in terms:
                    if sgn > 0:
                        se, sz = se + E[k], sz + zd[k, r] * zd[k, col]
                    else:
                        se, sz = se - E[k], sz - zd[k, r] * zd[k, col]
                M[r][col] = sz + se * hddr_c[col] if not hddr[col].is_zero() else sz
        return self._solve_lam(M, rhs)

    def _solve_lam(self, M, rhs):
        """lam from the equivalent-control system M lam = rhs."""
        if self.nl <= 2:
            return _solve_small(M, rhs)  # what solve() does for n <= 2
        try:  # plain elimination first (cheap; M is well conditioned on the paper's arcs)
            return solve(M, rhs, NO_PRECONDITIONER)
        except Uncertified:
            pass
        if self._C is not None:  # the step's preconditioner, else a fresh one
            try:
                return solve(M, rhs, self._C)
            except Uncertified:
                pass
        self._C = preconditioner(M)
        return solve(M, rhs, self._C)

    def velocity(self, x, full: bool = True):
        """u(x) (flattened), lam, z, e; ``full=False``: z and e only on the edges lam needs.

        Evaluated by the arc's straight-line function (nnverify.loop.taylor_fast): the same
        operations as :meth:`velocity_loops`, bit for bit.
        """
        if not self.nl:
            return self.velocity_loops(x, full)
        C = self._plan_args_for(x)  # makes the plan on first use
        u, lam, Z, E = self._plan(x, C, self._solve_lam)
        if full:  # z and e on the other edges too (the events need them), by the loops
            Z2, E2 = self._ze(x, self._rest)
            Z.update(Z2)
            E.update(E2)
        return u, lam, Z, E

    def _u(self, x):
        """u(x) alone (as ``velocity(x, full=False)[0]``)."""
        if not self.nl:
            return self.velocity_loops(x, False)[0]
        C = self._plan_args_for(x)
        return self._plan.raw(x, C, self._solve_lam)[0]

    def _plan_args_for(self, x):
        """The compiled velocity's constants in the scalar type of x (the plan made on first use)."""
        if self._plan is None:
            self._plan = Plan(self)
        sc = self._consts(x)
        if sc is None:
            C = self._plan_args.get(None)
            if C is None:
                C = self._plan_args[None] = self._plan_consts(self.d2, self.dl, self.v0, self.hdv0, self.hdd, self.u0, 0)
        else:
            C = self._plan_args.get(id(sc))
            if C is None:
                C = self._plan_args[id(sc)] = self._plan_consts(sc.d2, sc.dl, sc.v0, sc.hdv0, sc.hdd, sc.u0, sc.zero)
        return C

    def _plan_consts(self, d2, dl, v0, hdv0, hdd, u0, zf):
        """The constants for the velocity plan: per-edge ones in its local edge order, u0 of the
        sliding agents in the plan's agent order."""
        d2l, v0l, hdv0l = self._plan.local(d2, v0, hdv0)
        agents = []
        for (i, _a, _d) in self.unk:
            if i not in agents:
                agents.append(i)
        return (d2l, dl, v0l, hdv0l, hdd, [u0[i] for i in agents], zf)

    def velocity_loops(self, x, full: bool = True):
        """:meth:`velocity` by the loops of :meth:`_ze` and :meth:`lam` (the reference)."""
        Z, E = self._ze(x, None if full else self._kz)
        lam = self.lam(Z, E)
        u = [list(v) for v in self.u0]
        sc = self._consts(x)
        if sc is None:
            for lv, (j, _a, dl) in zip(lam, self.unk):
                u[j] = [u[j][c] + lv * dl[c] for c in range(self.m)]
        else:  # u0 arb + series coerces u0 to its series; the later sums are series + series
            moved = set()
            for lv, (j, _a, _dl), dl in zip(lam, self.unk, sc.dl):
                base = u[j] if j in moved else sc.u0[j]
                u[j] = [base[c] + lv * dl[c] for c in range(self.m)]
                moved.add(j)
        return [c for v in u for c in v], lam, Z, E

    def events(self, x):
        """Event function values (positive inside the arc): weights, then watched gaps."""
        u, lam, Z, E = self.velocity(x)
        sc = self._consts(x)
        vals = list(lam)
        E2: dict = {}
        k = 0
        for i, s in enumerate(self.supports):
            if len(s) > 1:
                if sc is None:
                    w0 = 1 - sum(lam[k:k + len(s) - 1], 0 * lam[0])
                else:
                    w0 = sc.one - sum(lam[k:k + len(s) - 1], sc.zero * lam[0])
                vals.append(w0)
                k += len(s) - 1
        for g, (i, c, dc, cst) in enumerate(self.gaps):
            if sc is None:
                acc, two = cst, 2
            else:  # cst + series and dc . z coerce the constants (left operand) to series
                acc, two, dc = sc.gcst[g], sc.two, sc.gdc[g]
            for kk, b in self.inc[i]:
                e2 = E2.get(kk)
                if e2 is None:  # two * e_k is the same product for every gap of the edge
                    e2 = E2[kk] = two * E[kk]
                t = e2 * dot(dc, Z[kk])
                acc = acc + t if b > 0 else acc - t
            vals.append(acc)
        return vals, u, Z, E

    def gap_rates(self, x, which):
        """d/dt of the watched gaps with indices ``which`` at x (interval)."""
        u, _lam, Z, E = self.velocity(x)
        m = self.m
        out = []
        for g in which:
            i, _c, dc, _cst = self.gaps[g]
            acc = 0 * x[0]
            for k, b in self.inc[i]:
                p, q = self.edges[k]
                v = [u[p * m + c] - u[q * m + c] for c in range(m)]
                t = 2 * (2 * dot(Z[k], v) * dot(dc, Z[k]) + E[k] * dot(dc, v))
                acc = acc + t if b > 0 else acc - t
            out.append(acc)
        return out

    def event_coeff(self, x, order: int):
        """Taylor coefficient ``order`` in t of every event function along the flow, enclosed
        for all starting points y in the box x (E(x(t)) with x(t) the Taylor series through y;
        an interval extension of y -> (d/dt)^order E / order!)."""
        cs = self.taylor(x, order)
        X = [arb_series(c, prec=order + 1) for c in cs]
        out = []
        for v in self.events(X)[0]:
            c = _coeffs(v)
            out.append(c[order] if len(c) > order else arb(0))
        return out

    def event_rates(self, x):
        """d/dt of every event function along the flow, enclosed over the box x."""
        return self.event_coeff(x, 1)

    @property
    def n_weights(self) -> int:
        return self.nl + sum(1 for s in self.supports if len(s) > 1)

    # -- validated step -------------------------------------------------------------------
    def taylor(self, x0, K: int):
        """Taylor coefficients (orders 0..K) in t of the solutions through the ball x0."""
        X = [arb_series([c], prec=1) for c in x0]
        x0s = [arb_series(c) for c in x0]  # what c + series coerces c to (same prec and cap)
        zs = [0 * c for c in x0]
        const: dict = {}  # components with a constant velocity f (a non-sliding agent's action)
        for j in range(K):
            fs = self._u(X)
            nxt = []
            for r, (c, z, f) in enumerate(zip(x0s, zs, fs)):
                if isinstance(f, arb_series):
                    nxt.append(c + f.integral())
                    continue
                # c + [0, f] t: the same coefficients at every iteration (python-flint adds
                # coefficient-wise), made once at the final length K + 1; the velocity combines
                # it only with sliding components, whose shorter length the results keep
                s_ = const.get(r)
                if s_ is None:
                    s_ = const[r] = c + arb_series([z, f], prec=K + 1)
                nxt.append(s_)
            X = nxt
        return [_padded(s.coeffs(), K + 1) for s in X]

    def apriori(self, x0, h: float):
        """A box B with x0 + [0, h] f(B) inside B (every solution from x0 stays in B on [0, h]),
        or None."""
        T = arb(0).union(arb(h))  # [0, h]
        f0 = self._u(x0)
        B = [c + T * f for c, f in zip(x0, f0)]
        for _ in range(6):
            Bi = [b + arb(0, 0.1 * float(b.rad()) + TAYLOR_BOX_INFLATE * (1 + abs(float(b.mid())))) for b in B]
            try:
                Bn = [c + T * f for c, f in zip(x0, self._u(Bi))]
            except Uncertified:
                return None
            if all(bi.contains_interior(bn) for bi, bn in zip(Bi, Bn)):
                return Bi
            B = [b.union(bn) for b, bn in zip(Bi, Bn)]
        return None

    def step(self, x0, h: float, K: int, tol: float | None = None, h_min: float = 0.0):
        """A validated step of length <= h: a TaylorModel on [0, h'] (h' in ``tm.h``).

        The coefficients through x0 are computed once; the length is proposed from their decay
        (remainder ~ tol), halved until the a-priori box exists and shortened (with a new box)
        until the remainder's width is <= tol (no control when tol is None).  Raises Uncertified when no length >= h_min
        works.
        """
        if flint.ctx.cap < K + 2:  # arb_series would silently drop the remainder's order
            raise ValueError(f"flint.ctx.cap = {flint.ctx.cap} < {K + 2}: raise it for an order-{K} step")
        self._C = None
        coef = self.taylor(x0, K)
        if tol is not None:
            h = min(h, _proposal(coef, K, tol))
        while h >= h_min and h > 0.0:
            B = self.apriori(x0, h)
            if B is None:
                h /= 2
                continue
            prec = flint.ctx.prec
            flint.ctx.prec = REMAINDER_PREC  # only the remainder's order is used: a wide ball anyway
            try:
                rem = self.taylor(B, K + 1)
            except Uncertified:
                h /= 2
                continue
            finally:
                flint.ctx.prec = prec
            err = max(float(r[K + 1].rad()) for r in rem) * h ** (K + 1)
            if tol is not None and err > tol:
                # a new, tighter box for the shorter step (reusing the wider one for it is valid but
                # widens the event functions' remainders, which costs certified runs)
                h *= max(0.1, 0.8 * (tol / err) ** (1.0 / (K + 1)))
                continue
            out = [list(c) + [r[K + 1]] for c, r in zip(coef, rem)]
            tm = TaylorModel(out, h)
            tm.series = (coef, rem)
            return tm
        raise Uncertified(f"no validated Taylor step of length >= {h_min:.3g}")


def _proposal(coef, K: int, tol: float) -> float:
    """A step length whose remainder should be ~ tol: radius of convergence estimated from the
    decay of the coefficients' magnitudes (orders 1..K)."""
    mags = [max(abs(float(c[k].mid())) + float(c[k].rad()) for c in coef) for k in range(1, K + 1)]
    top = mags[-1]
    if top <= 0.0:
        return math.inf
    lo = next((k for k, v in enumerate(mags, start=1) if v > 0.0), K)
    rho = (mags[lo - 1] / top) ** (1.0 / (K - lo)) if K > lo else 1.0
    return PROPOSAL_FACTOR * (tol * rho / top) ** (1.0 / (K + 1))  # c_{K+1} ~ c_K / rho


@dataclass
class _SeriesConsts:
    """An arc's constants as arb_series at one (precision, cap); see ArcField._consts."""

    d2: list
    dl: list
    v0: list
    hdv0: list
    hdd: list
    u0: list
    gdc: list
    gcst: list
    zero: Any
    one: Any
    two: Any


@dataclass
class TaylorModel:
    """x(t) in sum_k coef[j][k] t^k for t in [0, h] (the last coefficient carries the remainder)."""

    coef: list[list[Any]]
    h: float
    #: (orders 0..K through x0, orders 0..K+1 through the a-priori box) of a sliding step
    series: Any = None

    def at(self, t):
        out = []
        for cs in self.coef:
            acc = cs[-1]
            for c in reversed(cs[:-1]):
                acc = acc * t + c
            out.append(acc)
        return out

    def on(self, a: float, b: float):
        """Enclosure of x over [a, b] (subset of [0, h])."""
        return self.at(arb(a).union(arb(b)))
