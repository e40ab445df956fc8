"""Exact facets of conv(Q) for the polar polytope P = {x : <g_j, x> <= h_j}, h_j > 0.

Private helper of :mod:`nnverify.geometry.polar`.  The points are q_j = g_j / h_j; the facets of
conv(Q) are {q : <a, q> = 1} with a a vertex of P.  Strategy: float-guided combinatorics
(Qhull / the 2-D chain) proposes facets, each is re-derived and checked EXACTLY (normal solved
in exact arithmetic, support <a, g_j> <= h_j decided for every j by a filtered predicate:
float evaluation with a rigorous error bound, exact evaluation only when the float value is
within the bound of 0).  The list is then closed under adjacency: for every ridge of every
facet an exact gift-wrapping step finds the neighbour if the list lacks it, so the result
never depends on the float hull being right.  Ridges of a non-simplicial facet are the facets
of that facet, computed recursively by the same routine in local coordinates one dimension
lower (memoised on the face's point set).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnverify.tolerances import FACET_NEAR_MAX_RTOL, UNDERFLOW_SLACK
from nnverify.numbers.field import exact_key
from nnverify.errors import CertificateRejected, InvalidInput, NotCertified
from nnverify.geometry.polar_float import facet_lists, float_hull

U53 = 2.0 ** -53
TINY = UNDERFLOW_SLACK  # absolute term of the float error bounds


class ExactUnbounded(InvalidInput):
    """P is unbounded (0 not interior to conv(Q)); ``direction`` is a ray of P (exact)."""

    def __init__(self, message: str, direction: tuple | None = None) -> None:
        super().__init__(message)
        self.direction = direction


@dataclass
class Facet:
    normal: tuple
    normal_f: np.ndarray
    tight: tuple[int, ...]  # local indices, sorted


class ExactSystem:
    """Constraints <g_j, x> <= h_j with exact data and a float image for filtered predicates."""

    def __init__(
        self,
        G: Sequence[Sequence[Any]],
        h: Sequence[Any],
        arith,
        *,
        Gf: np.ndarray | None = None,
        hf: np.ndarray | None = None,
    ) -> None:
        """``G``, ``h``: exact rows (any indexable sequences; they may compute rows lazily).

        ``Gf``, ``hf``: float images; if given they must be within 1 ulp of ``G`` and within
        (m + 1) ulps of ``h`` entrywise (the filters' error bounds assume it).
        """
        self.arith = arith
        self.G = G
        self.h = h
        self.n = len(G)
        tf = arith.to_float
        if Gf is None:
            Gf = np.array([[tf(c) for c in G[j]] for j in range(self.n)], dtype=float)
            hf = np.array([tf(h[j]) for j in range(self.n)], dtype=float)
        self.m = int(Gf.shape[1]) if Gf.ndim == 2 else len(G[0])
        self.Gf = Gf.reshape(self.n, self.m)
        self.hf = hf
        self.absG = np.abs(self.Gf)
        self.absh = np.abs(self.hf)
        self.c = (2 * self.m + 8) * U53
        self._q: dict[int, tuple] = {}

    # -- exact helpers -------------------------------------------------------------------
    def q(self, j: int) -> tuple:
        """q_j = g_j / h_j exactly."""
        v = self._q.get(j)
        if v is None:
            inv = 1 / self.h[j]
            v = tuple(c * inv for c in self.G[j])
            self._q[j] = v
        return v

    def exact_slack_sign(self, j: int, a: tuple) -> int:
        s = self.h[j]
        for gk, ak in zip(self.G[j], a):
            s = s - gk * ak
        return self.arith.sign(s)

    # -- filtered predicates -------------------------------------------------------------
    def classify(self, a: tuple, af: np.ndarray | None = None) -> tuple[bool, tuple[int, ...], int | None]:
        """(supports, tight set, a violated index) for the candidate normal ``a``.

        ``supports`` is True iff h_j - <a, g_j> >= 0 for every j (decided exactly).
        """
        if af is None:
            af = np.array([self.arith.to_float(c) for c in a])
        v = self.hf - self.Gf @ af
        e = self.c * (self.absh + self.absG @ np.abs(af)) + TINY
        bad = np.flatnonzero(v < -e)
        if bad.size:
            return False, (), int(bad[0])
        und = np.flatnonzero(v <= e)
        tight = []
        for j in und.tolist():
            s = self.exact_slack_sign(j, a)
            if s < 0:
                return False, (), j
            if s == 0:
                tight.append(j)
        return True, tuple(tight), None

    def classify_many(self, normals: list[tuple], *, Af: np.ndarray | None = None,
                      known: list | None = None) -> list[tuple[bool, tuple[int, ...]]]:
        """:meth:`classify` for many normals: one chunked float pass, exact only near ties.

        ``known[k]``: rows that normal k was solved from (exactly tight by construction).
        """
        if not normals:
            return []
        tf = self.arith.to_float
        if Af is None:
            Af = np.array([[tf(c) for c in a] for a in normals], dtype=float)
        out: list[tuple[bool, tuple[int, ...]]] = []
        step = max(1, int(2_000_000 // max(self.n, 1)))
        for s0 in range(0, len(normals), step):
            B = Af[s0:s0 + step]
            V = self.hf[:, None] - self.Gf @ B.T
            E = self.c * (self.absh[:, None] + self.absG @ np.abs(B).T) + TINY
            bad = (V < -E).any(axis=0)
            rows, cols = np.nonzero(V <= E)
            per: dict[int, list[int]] = {}
            for r, c in zip(rows.tolist(), cols.tolist()):
                per.setdefault(c, []).append(r)
            for c in range(B.shape[0]):
                if bad[c]:
                    out.append((False, ()))
                    continue
                a = normals[s0 + c]
                tight = []
                ok = True
                kn = set(known[s0 + c]) if known is not None else ()
                for j in per.get(c, []):
                    if j in kn:
                        tight.append(j)
                        continue
                    sg = self.exact_slack_sign(j, a)
                    if sg < 0:
                        ok = False
                        break
                    if sg == 0:
                        tight.append(j)
                out.append((ok, tuple(tight) if ok else ()))
        return out

    def line_search(self, a: tuple, w: tuple) -> tuple[Any, list[int]] | None:
        """min over j with <w, g_j> > 0 of (h_j - <a, g_j>) / <w, g_j>, exactly; None if no such j."""
        tf = self.arith.to_float
        af = np.array([tf(c) for c in a])
        wf = np.array([tf(c) for c in w])
        num = self.hf - self.Gf @ af
        den = self.Gf @ wf
        en = self.c * (self.absh + self.absG @ np.abs(af)) + TINY
        ed = self.c * (self.absG @ np.abs(wf)) + TINY
        sure = den > ed
        unsure = np.flatnonzero(np.abs(den) <= ed)
        cand: list[int] = unsure.tolist()
        if sure.any():
            idx = np.flatnonzero(sure)
            lo = np.maximum(num[idx] - en[idx], 0.0) / (den[idx] + ed[idx]) * (1 - 4 * U53)
            hi = (num[idx] + en[idx]) / (den[idx] - ed[idx]) * (1 + 4 * U53)
            ub = hi.min()
            cand += idx[lo <= ub].tolist()
        best = None
        arg: list[int] = []
        for j in cand:
            d = sum((gk * wk for gk, wk in zip(self.G[j], w)), self.arith.convert(0))
            if self.arith.sign(d) <= 0:
                continue
            nm = self.h[j] - sum((gk * ak for gk, ak in zip(self.G[j], a)), self.arith.convert(0))
            r = nm / d
            if best is None:
                best, arg = r, [j]
            else:
                s = self.arith.sign(r - best)
                if s < 0:
                    best, arg = r, [j]
                elif s == 0:
                    arg.append(j)
        if best is None:
            return None
        return best, arg

    def normal_through(self, idx: Sequence[int]) -> tuple | None:
        """The a with <a, g_j> = h_j for the m indices ``idx`` (None if singular)."""
        return self.arith.solve([self.G[j] for j in idx], [self.h[j] for j in idx])

    def rank(self, idx: Sequence[int]) -> int:
        return self.arith.rank([self.G[j] for j in idx])


def nkey(a: tuple) -> tuple:
    """Fast hashable key of an exact vector (fmpq hashing goes through fractions.Fraction)."""
    try:
        return tuple((int(c.p), int(c.q)) for c in a)
    except (AttributeError, TypeError):  # field elements (one common field per problem)
        return tuple(exact_key(c) for c in a)


@dataclass
class HullResult:
    """Complete facet list of conv(Q) with the face data a certificate needs."""

    facets: list[Facet]
    faces: dict[tuple[int, ...], list[tuple[tuple, tuple[int, ...]]]] = field(default_factory=dict)
    wraps: int = 0
    guide_rejected: int = 0
    guide_used: int = 0


class HullBuilder:
    """Exact facets of conv(Q) and, recursively, of its non-simplicial faces."""

    def __init__(self, top: ExactSystem) -> None:
        self.top = top
        self.arith = top.arith
        self.faces: dict[tuple[int, ...], list[tuple[tuple, tuple[int, ...]]]] = {}
        self.wraps = 0
        self.guide_rejected = 0
        self.guide_used = 0

    # local coordinates of a face (same rule as certificates.py, implemented independently there)
    def local_system(self, T: tuple[int, ...]) -> ExactSystem:
        q = [self.top.q(t) for t in T]
        base = q[0]
        diffs = [tuple(x - y for x, y in zip(r, base)) for r in q[1:]]
        K = self.arith.rref_pivots(diffs)
        inv = self.arith.convert(1) / len(T)
        cen = [sum((r[k] for r in q), self.arith.convert(0)) * inv for k in K]
        G = [tuple(r[k] - c for k, c in zip(K, cen)) for r in q]
        return ExactSystem(G, [self.arith.convert(1)] * len(T), self.arith)

    def ridges(self, sys: ExactSystem, glob: tuple[int, ...], F: Facet) -> list[tuple[int, ...]]:
        """Ridges of facet F of ``sys`` as sorted tuples of LOCAL indices of ``sys``."""
        m = sys.m
        if len(F.tight) == m:
            return [tuple(x for x in F.tight if x != t) for t in F.tight]
        key = tuple(sorted(glob[t] for t in F.tight))
        if key not in self.faces:
            sub = self.local_system(key)
            sub_facets = self.facets(sub, key)
            self.faces[key] = [(sf.normal, tuple(sorted(key[t] for t in sf.tight))) for sf in sub_facets]
        pos = {g: i for i, g in enumerate(glob)}
        return [tuple(sorted(pos[g] for g in tg)) for _, tg in self.faces[key]]

    def facets(self, sys: ExactSystem, glob: tuple[int, ...], *, guide=None) -> list[Facet]:
        """All facets of conv{g_j/h_j} of ``sys`` (0 interior), closed under adjacency."""
        if sys.m == 1:
            return self._facets_1d(sys)
        found: dict[tuple, Facet] = {}
        order: list[Facet] = []
        by_point: dict[int, set[int]] = {}

        def add(F: Facet) -> None:
            key = nkey(F.normal)
            if key in found:
                return
            found[key] = F
            k = len(order)
            order.append(F)
            for t in F.tight:
                by_point.setdefault(t, set()).add(k)

        if guide is None:
            guide = self._float_guide(sys)
        if len(guide) > 16 and all(len(c) == sys.m for c in guide):
            # many simplicial candidates: solve each exactly, then check them all in one
            # batched filtered pass
            normals, known = [], []
            for cand in guide:
                a = sys.normal_through(cand)
                if a is None:
                    self.guide_rejected += 1
                else:
                    normals.append(a)
                    known.append(cand)
            Af = np.array([[self.arith.to_float(c) for c in a] for a in normals], dtype=float).reshape(-1, sys.m)
            for a, af, (ok, tight) in zip(normals, Af, sys.classify_many(normals, Af=Af, known=known)):
                if not ok or len(tight) < sys.m or (len(tight) > sys.m and sys.rank(tight) < sys.m):
                    self.guide_rejected += 1
                    continue
                self.guide_used += 1
                add(Facet(a, af, tight))
            guide = []
        for cand in guide:
            if cand and all(t in by_point for t in cand) and set.intersection(*(by_point[t] for t in cand)):
                continue  # lies in a facet already found (e.g. one simplex of a triangulated facet)
            F = self._facet_from_candidate(sys, cand)
            if F is None:
                self.guide_rejected += 1
            else:
                self.guide_used += 1
                add(F)
        if not order:
            add(self._initial_facet(sys))
        k = 0
        while k < len(order):
            F = order[k]
            for R in self.ridges(sys, glob, F):
                owners = set.intersection(*(by_point.get(t, set()) for t in R)) - {k}
                if not owners:
                    add(self._wrap(sys, F, R))
            k += 1
        return order

    # -- pieces ----------------------------------------------------------------------------
    def _facets_1d(self, sys: ExactSystem) -> list[Facet]:
        y = sys.Gf[:, 0] / sys.hf
        out = []
        for sgn in (1, -1):
            ext = float((sgn * y).max())
            if not ext > 0:
                raise ExactUnbounded("(A1) fails: all points lie on one side of 0")
            cand = np.flatnonzero(sgn * y >= ext * (1 - 16 * U53) - TINY).tolist()
            vals = [(j, sys.G[j][0] / sys.h[j]) for j in cand]
            best = None
            for _, v in vals:
                if self.arith.sign(v * sgn) > 0 and (best is None or self.arith.sign((v - best) * sgn) > 0):
                    best = v
            if best is None:
                raise ExactUnbounded("(A1) fails: all points lie on one side of 0")
            tight = tuple(j for j, v in vals if self.arith.sign(v - best) == 0)
            a = (1 / best,)
            out.append(Facet(a, np.array([self.arith.to_float(a[0])]), tight))
        return out

    def _float_guide(self, sys: ExactSystem) -> list[tuple[int, ...]]:

        Q = sys.Gf / sys.hf[:, None]
        try:
            fh = float_hull(Q, atol=0.0)
        except Exception:  # noqa: BLE001 - any float failure just means "no guide"
            return []
        return list(facet_lists(fh))

    def _facet_from_candidate(self, sys: ExactSystem, cand: tuple[int, ...]) -> Facet | None:
        m = sys.m
        if len(cand) < m:
            return None
        pick = self._independent(sys, cand)
        if pick is None:
            return None
        a = sys.normal_through(pick)
        if a is None:
            return None
        return self._checked(sys, a)

    def _independent(self, sys: ExactSystem, cand: Sequence[int]) -> list[int] | None:
        m = sys.m
        if len(cand) == m:
            return list(cand)
        # greedy exact choice of m linearly independent rows
        pick: list[int] = []
        for j in cand:
            if sys.rank([*pick, j]) == len(pick) + 1:
                pick.append(j)
                if len(pick) == m:
                    return pick
        return None

    def _checked(self, sys: ExactSystem, a: tuple) -> Facet | None:
        af = np.array([self.arith.to_float(c) for c in a])
        ok, tight, _ = sys.classify(a, af)
        if not ok or len(tight) < sys.m:
            return None
        # exactly m tight rows: they are the m independent rows the normal was solved from (or,
        # after a wrapping step, a rank m-1 ridge plus a point off its span); the certificate
        # verifier re-checks the rank independently in any case
        if len(tight) > sys.m and sys.rank(tight) < sys.m:
            return None
        return Facet(a, af, tight)

    def _initial_facet(self, sys: ExactSystem) -> Facet:
        m = sys.m
        zero = self.arith.convert(0)
        a = tuple(zero for _ in range(m))
        tight: tuple[int, ...] = ()
        for _ in range(m + 1):
            basis = self.arith.nullspace([sys.G[j] for j in tight], m) if tight else None
            if basis is None:
                w = tuple(self.arith.convert(int(k == 0)) for k in range(m))
            elif not basis:
                break
            else:
                w = basis[0]
            res = sys.line_search(a, w)
            if res is None:
                w = tuple(-c for c in w)
                res = sys.line_search(a, w)
            if res is None:
                raise ExactUnbounded("(A1) fails: P contains a ray (0 is not interior to conv(Q))", direction=w)
            s, _ = res
            a = tuple(x + s * y for x, y in zip(a, w))
            ok, tight, _ = sys.classify(a)
            if not ok:  # pragma: no cover - line search keeps a feasible
                raise CertificateRejected("internal error: initial facet search left P")
            if sys.rank(tight) == m:
                return Facet(a, np.array([self.arith.to_float(c) for c in a]), tight)
        raise CertificateRejected("internal error: no initial facet found")  # pragma: no cover

    def _wrap(self, sys: ExactSystem, F: Facet, R: tuple[int, ...]) -> Facet:
        self.wraps += 1
        basis = self.arith.nullspace([sys.G[j] for j in R], sys.m)
        if len(basis) != 1:  # pragma: no cover - R is a ridge: rank m - 1
            raise NotCertified(f"internal error: ridge of rank {sys.m - len(basis)} in dimension {sys.m}")
        w = basis[0]
        Rs = set(R)
        t = next(t for t in F.tight if t not in Rs)
        s_t = self.arith.sign(sum((gk * wk for gk, wk in zip(sys.G[t], w)), self.arith.convert(0)))
        if s_t > 0:
            w = tuple(-c for c in w)
        res = sys.line_search(F.normal, w)
        if res is None:
            raise ExactUnbounded(
                "(A1) fails: 0 is not in the interior of conv(U) (all actions lie in a closed half-space through 0), "
                "so the Voronoi cell V_U(0) is unbounded and delta does not exist", direction=w
            )
        s, _ = res
        a = tuple(x + s * y for x, y in zip(F.normal, w))
        G = self._checked(sys, a)
        if G is None:  # pragma: no cover
            raise CertificateRejected("internal error: gift-wrapping produced a non-facet")
        return G


def exact_hull(top: ExactSystem, *, guide: list[tuple[int, ...]] | None = None) -> HullResult:
    """All facets of conv(Q) (top-level indices), with the non-simplicial face data."""
    b = HullBuilder(top)
    facets = b.facets(top, tuple(range(top.n)), guide=guide)
    return HullResult(facets, b.faces, b.wraps, b.guide_rejected, b.guide_used)


def argmax_norm(facets: list[Facet], arith) -> tuple[int, Any, list[int]]:
    """Index of a facet normal of largest norm, its exact squared norm, and all tied indices."""
    nf = np.array([float(f.normal_f @ f.normal_f) for f in facets])
    top = nf.max()
    cand = np.flatnonzero(nf >= top * (1 - FACET_NEAR_MAX_RTOL)).tolist()
    best = None
    arg: list[int] = []
    for k in cand:
        v = sum((c * c for c in facets[k].normal), arith.convert(0))
        if best is None:
            best, arg = v, [k]
        else:
            s = arith.sign(v - best)
            if s > 0:
                best, arg = v, [k]
            elif s == 0:
                arg.append(k)
    return arg[0], best, arg


__all__ = ["ExactSystem", "ExactUnbounded", "Facet", "HullBuilder", "HullResult", "argmax_norm", "exact_hull"]
