"""Straight-line velocity of a formation arc for the validated replay (private).

:meth:`nnverify.loop.taylor.ArcField.velocity` is evaluated some twenty thousand times per
formation run on ``arb_series`` of length <= 12, where python-flint's per-operation cost is a
fraction of the interpreter's loop, dict and tuple overhead around it.  This module writes the
loops of ``ArcField._ze`` / ``ArcField.lam`` / the velocity sum out as one straight-line Python
function per arc *structure* (edges, sliding unknowns, zero pattern of the constants), compiled
once and cached; the arc's constants are arguments.

Every arithmetic operation is the one of the loop version, on the same operands, in the same
order and with the same operand sides (``(a*b + c*d) - e`` keeps dot's left-to-right sum), so the
results are bit-identical in ball arithmetic; tests/test_taylor_fast.py checks that.
"""

from __future__ import annotations

from typing import Any, Callable

_CACHE: dict[tuple, Callable[..., Any]] = {}


def velocity_function(F: Any, full: bool) -> Callable[..., Any]:
    """The compiled ``f(x, consts, solve_lam) -> (u, lam, Z, E)`` of the arc F (cached)."""
    key = _structure(F, full)
    fn = _CACHE.get(key)
    if fn is None:
        fn = _compile(F, full)
        _CACHE[key] = fn
    return fn


def _structure(F: Any, full: bool) -> tuple:
    hdvz = tuple(tuple(bool(v.is_zero()) for v in row) for row in F.hdv0)
    hddz = tuple(tuple(bool(v.is_zero()) for v in row) for row in F.hdd)
    return (F.n, F.m, tuple(F.edges), tuple(i for (i, _a, _d) in F.unk), full, hdvz, hddz)


def _dot(a: list[str], b: list[str]) -> str:
    """dot(a, b) of nnverify.loop.taylor as an expression: ((a0*b0 + a1*b1) + a2*b2)..."""
    return " + ".join(f"{p} * {q}" for p, q in zip(a, b))


def _compile(F: Any, full: bool) -> Callable[..., Any]:
    m, nl = F.m, F.nl
    ks = list(range(len(F.edges))) if full else list(F._kz)
    L = ["def _velocity(x, C, solve_lam):",
         "    d2, dl, v0, hdv0, hdd, u0, u0c, zf = C"]
    for k in ks:
        p, q = F.edges[k]
        for c in range(m):
            L.append(f"    z{k}_{c} = x[{p * m + c}] - x[{q * m + c}]")
        zk = [f"z{k}_{c}" for c in range(m)]
        L.append(f"    e{k} = {_dot(zk, zk)} - d2[{k}]")
    L.append("    Z = {" + ", ".join(f"{k}: [" + ", ".join(f"z{k}_{c}" for c in range(m)) + "]" for k in ks) + "}")
    L.append("    E = {" + ", ".join(f"{k}: e{k}" for k in ks) + "}")
    if nl:
        L += _lam_lines(F)
    else:
        L.append("    lam = []")
    L += _u_lines(F)
    L.append("    return u, lam, Z, E")
    ns: dict[str, Any] = {}
    exec(compile("\n".join(L), "<nnverify.loop.taylor_fast>", "exec"), ns)  # noqa: S102 (generated above)
    return ns["_velocity"]


def _lam_lines(F: Any) -> list[str]:
    """lam of ArcField.lam: the same sums, term by term."""
    m, nl = F.m, F.nl
    L = [f"    zero = zf * e{F._kz[0]}"]
    for k, l in F._kl:
        zk = [f"z{k}_{c}" for c in range(m)]
        L.append(f"    zd{k}_{l} = {_dot(zk, [f'dl[{l}][{c}]' for c in range(m)])}")
    for k in F._kz:
        zk = [f"z{k}_{c}" for c in range(m)]
        L.append(f"    zv{k} = {_dot(zk, [f'v0[{k}][{c}]' for c in range(m)])}")
    rows = []
    for r, (i, _a, _dr) in enumerate(F.unk):
        acc = "zero"
        for k, b in F.inc[i]:
            t = f"zd{k}_{r} * zv{k}"
            if not F.hdv0[r][k].is_zero():
                t = f"({t} + e{k} * hdv0[{r}][{k}])"
            acc = f"({acc} - {t})" if b > 0 else f"({acc} + {t})"
        L.append(f"    rhs{r} = {acc}")
        cells = ["zero"] * nl
        for col, terms in F._cols[r]:
            se, sz = "zero", "zero"
            for k, sgn in terms:
                op = "+" if sgn > 0 else "-"
                se, sz = f"({se} {op} e{k})", f"({sz} {op} zd{k}_{r} * zd{k}_{col})"
            L.append(f"    m{r}_{col} = " + (f"{sz} + {se} * hdd[{r}][{col}]" if not F.hdd[r][col].is_zero() else sz))
            cells[col] = f"m{r}_{col}"
        rows.append("[" + ", ".join(cells) + "]")
    L.append("    lam = solve_lam([" + ", ".join(rows) + "], [" + ", ".join(f"rhs{r}" for r in range(nl)) + "])")
    return L


def _u_lines(F: Any) -> list[str]:
    """u = u0 + sum over the agent's unknowns lam_l (a_l - s0): u0c (u0 as x's scalar type) for
    the first sum, as python-flint coerces u0 in ``u0 + series``."""
    m = F.m
    cur = {}
    for l, (j, _a, _dl) in enumerate(F.unk):
        base = cur.get(j) or [f"u0c[{j}][{c}]" for c in range(m)]
        cur[j] = [f"({base[c]} + lam[{l}] * dl[{l}][{c}])" for c in range(m)]
    comps = []
    for i in range(F.n):
        comps += cur.get(i) or [f"u0[{i}][{c}]" for c in range(m)]
    return ["    u = [" + ", ".join(comps) + "]"]
