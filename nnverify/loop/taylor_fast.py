"""Straight-line velocity of a formation arc for the validated replay (private).

:meth:`nnverify.loop.taylor.ArcField.velocity` is evaluated some twenty thousand times per
formation run on ``arb_series`` of length <= 12, where python-flint's per-operation cost is a
fraction of the interpreter's loop, dict and tuple overhead around it.  This module writes the
loops of ``ArcField._ze`` / ``ArcField.lam`` / the velocity sum out as one straight-line Python
function per local arc *structure* (incidences of the sliding unknowns' edges, zero pattern of
the constants), compiled once and shared by the arcs of that shape; the arc's constants and state
indices are arguments.

Every arithmetic operation is the one of the loop version, on the same operands, in the same
order and with the same operand sides (``(a*b + c*d) - e`` keeps dot's left-to-right sum), so the
results are bit-identical in ball arithmetic; tests/test_taylor_fast.py checks that.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

_CACHE: dict[tuple, Callable[..., Any]] = {}


class Plan:
    """An arc's velocity (``full=False``: the edges lam needs) as a cached compiled function of
    the arc's *local* structure (edges renumbered in the order of ``F._kz``, agents in the order
    of the sliding unknowns), so that arcs of the same shape share one function."""

    def __init__(self, F: Any) -> None:
        m = F.m
        ks = list(F._kz)
        loc = {k: j for j, k in enumerate(ks)}
        agents: list[int] = []
        for (i, _a, _d) in F.unk:
            if i not in agents:
                agents.append(i)
        self.ks = ks
        self.xidx = tuple(v for k in ks for c in range(m) for v in (F.edges[k][0] * m + c, F.edges[k][1] * m + c))
        self.uidx = [i * m + c for i in agents for c in range(m)]
        self.u0flat = [c for v in F.u0 for c in v]
        inc = tuple(tuple((loc[k], b) for k, b in F.inc[i]) for (i, _a, _d) in F.unk)
        kl = tuple((loc[k], l) for k, l in F._kl)
        cols = tuple(tuple((col, tuple((loc[k], sg) for k, sg in terms)) for col, terms in row) for row in F._cols)
        hdvz = tuple(tuple(bool(row[k].is_zero()) for k in ks) for row in F.hdv0)
        hddz = tuple(tuple(bool(v.is_zero()) for v in row) for row in F.hdd)
        owner = tuple(agents.index(i) for (i, _a, _d) in F.unk)
        key = (m, F.nl, len(ks), inc, kl, cols, hdvz, hddz, owner)
        fn = _CACHE.get(key)
        if fn is None:
            fn = _CACHE[key] = _compile(*key)
        self.fn = fn

    def local(self, d2: list, v0: list, hdv0: list) -> tuple[list, list, list]:
        """The per-edge constants in local edge order."""
        return [d2[k] for k in self.ks], [v0[k] for k in self.ks], [[row[k] for k in self.ks] for row in hdv0]

    def __call__(self, x: list, C: tuple, solve_lam: Callable[..., Any]):
        """(u, lam, Z, E) as ArcField.velocity(x, full=False); C = (d2, dl, v0, hdv0, hdd, u0c, zf)
        with d2, v0, hdv0 local (:meth:`local`)."""
        u, lam, zs, es = self.raw(x, C, solve_lam)
        return u, lam, dict(zip(self.ks, zs)), dict(zip(self.ks, es))

    def raw(self, x: list, C: tuple, solve_lam: Callable[..., Any]):
        """As :meth:`__call__` with z and e as lists in local edge order."""
        zs, es, lam, us = self.fn(x, self.xidx, C, solve_lam)
        u = list(self.u0flat)
        for pos, v in zip(self.uidx, us):
            u[pos] = v
        return u, lam, zs, es


def _dot(a: list[str], b: list[str]) -> str:
    """dot(a, b) of nnverify.loop.taylor as an expression: ((a0*b0 + a1*b1) + a2*b2)..."""
    return " + ".join(f"{p} * {q}" for p, q in zip(a, b))


def _compile(m, nl, ne, inc, kl, cols, hdvz, hddz, owner) -> Callable[..., Any]:
    L = ["def _velocity(x, X, C, solve_lam):",
         "    d2, dl, v0, hdv0, hdd, u0c, zf = C"]
    for k in range(ne):
        for c in range(m):
            i = 2 * (k * m + c)
            L.append(f"    z{k}_{c} = x[X[{i}]] - x[X[{i + 1}]]")
        zk = [f"z{k}_{c}" for c in range(m)]
        L.append(f"    e{k} = {_dot(zk, zk)} - d2[{k}]")
    L.append("    zs = [" + ", ".join("[" + ", ".join(f"z{k}_{c}" for c in range(m)) + "]" for k in range(ne)) + "]")
    L.append("    es = [" + ", ".join(f"e{k}" for k in range(ne)) + "]")
    L += _lam_lines(m, nl, inc, kl, cols, hdvz, hddz)
    L += _u_lines(m, owner)
    L.append("    return zs, es, lam, us")
    ns: dict[str, Any] = {}
    exec(compile("\n".join(L), "<nnverify.loop.taylor_fast>", "exec"), ns)  # noqa: S102 (generated above)
    return ns["_velocity"]


def _lam_lines(m, nl, inc, kl, cols, hdvz, hddz) -> list[str]:
    """lam of ArcField.lam: the same sums, term by term."""
    L = ["    zero = zf * e0"]
    for k, l in kl:
        zk = [f"z{k}_{c}" for c in range(m)]
        L.append(f"    zd{k}_{l} = {_dot(zk, [f'dl[{l}][{c}]' for c in range(m)])}")
    for k in range(len(hdvz[0]) if hdvz else 0):
        zk = [f"z{k}_{c}" for c in range(m)]
        L.append(f"    zv{k} = {_dot(zk, [f'v0[{k}][{c}]' for c in range(m)])}")
    rows = []
    for r in range(nl):
        acc = "zero"
        for k, b in inc[r]:
            t = f"zd{k}_{r} * zv{k}"
            if not hdvz[r][k]:
                t = f"({t} + e{k} * hdv0[{r}][{k}])"
            acc = f"({acc} - {t})" if b > 0 else f"({acc} + {t})"
        L.append(f"    rhs{r} = {acc}")
        cells = ["zero"] * nl
        for col, terms in cols[r]:
            se, sz = "zero", "zero"
            for k, sgn in terms:
                op = "+" if sgn > 0 else "-"
                se, sz = f"({se} {op} e{k})", f"({sz} {op} zd{k}_{r} * zd{k}_{col})"
            L.append(f"    m{r}_{col} = " + (f"{sz} + {se} * hdd[{r}][{col}]" if not hddz[r][col] else sz))
            cells[col] = f"m{r}_{col}"
        rows.append("[" + ", ".join(cells) + "]")
    L.append("    lam = solve_lam([" + ", ".join(rows) + "], [" + ", ".join(f"rhs{r}" for r in range(nl)) + "])")
    return L


def _u_lines(m, owner) -> list[str]:
    """The sliding agents' u = u0 + sum over their unknowns lam_l (a_l - s0): u0c (u0 in x's
    scalar type) for the first sum, as python-flint coerces u0 in ``u0 + series``."""
    cur: dict[int, list[str]] = {}
    for l, a in enumerate(owner):
        base = cur.get(a) or [f"u0c[{a}][{c}]" for c in range(m)]
        cur[a] = [f"({base[c]} + lam[{l}] * dl[{l}][{c}])" for c in range(m)]
    comps = [v for a in range(len(cur)) for v in cur[a]]
    return ["    us = [" + ", ".join(comps) + "]"]
