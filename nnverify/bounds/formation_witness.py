"""Witness equilibria for the formation worst case (bounds-B): optimisation + exact re-check.

Maximise ||e(x)||^2 over x subject to -y_i(x) in (1 - mu) V_{U_i}(0) for every agent
(y = (B ⊗ I) D_z e) and ||e(x)||^2 <= ((1 - mu) r)^2, optionally ||x - p~|| <= rho (the
certified neighbourhood of a realisation), with SLSQP from several starts near the desired
shape. Candidates are then re-checked exactly (rational state, exact e and y, strict cell
membership, exact ||e||^2 <= r^2); only an exactly verified state becomes a witness.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

import nnverify.bounds.formation_exact as X
from nnverify.bounds.formation_geom import (
    FormationData,
    error,
    force_jacobian,
    gauss_newton_realisation,
    rigidity_matrix,
    stress_force,
)
from nnverify.tolerances import (
    CHORD_RTOL,
    FLOAT_EQ_RTOL,
    JITTER,
    REALISATION_RTOL,
    SOLVER_FTOL,
    TINY,
    WITNESS_PULL_IN,
)


@dataclass(frozen=True)
class Witness:
    """An exactly verified state in Psi ∩ {||e|| <= r} (∩ the neighbourhood when given)."""

    x: np.ndarray  # (N, m) float, equal to x_exact
    x_exact: tuple[flint.fmpq, ...]  # flat
    e_sq: Any  # ||e(x)||^2 exactly
    lower: float  # a float <= ||e(x)||


def _stack_cells(F: FormationData, cells: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    rows, rhs = [], []
    for i, c in enumerate(cells):
        for a, b in zip(c.A, c.b):
            row = np.zeros(F.n * F.m)
            row[i * F.m:(i + 1) * F.m] = a
            rows.append(row)
            rhs.append(b)
    return np.array(rows), np.array(rhs)


def optimise(F: FormationData, cells: list[Any], r: float, starts: list[np.ndarray], *, margin: float,
             maxiter: int, centre: np.ndarray, anchor: np.ndarray | None = None,
             anchor_radius: float | None = None, stages: tuple[float, ...] = (0.05, 0.25, 1.0),
             stop_at: float | None = None) -> list[np.ndarray]:
    """Local maxima of ||e|| over the (shrunk) feasible set from each start; float states, best first.

    With ``stop_at``, the starts are taken in order and the search ends after the first one whose
    result is feasible (float, shrunk constraints) with ||e|| >= stop_at (a value test, never a time).
    """
    from scipy.optimize import minimize

    Abig, bbig = _stack_cells(F, cells)
    Abig, bbig = Abig / bbig[:, None], np.ones_like(bbig)  # rows scaled: a_j.eta <= 1
    shrink = 1.0 - margin
    rr = (shrink * r) ** 2
    scale = max(rr, TINY)

    memo: dict[str, Any] = {"key": None}

    def state(x):
        key = x.tobytes()
        if memo["key"] != key:
            z, e, y = stress_force(F, x)
            memo.update(key=key, z=z, e=e, y=y, R=rigidity_matrix(F, z), J=None)
        return memo

    def obj(x):
        st = state(x)
        e = st["e"]
        return -float(e @ e) / scale, -4.0 * (st["R"].T @ e) / scale

    def cons_f(x):
        st = state(x)
        e = st["e"]
        out = [shrink * bbig + Abig @ st["y"].reshape(-1), [(rr - float(e @ e)) / scale]]
        if anchor is not None:
            d = x - anchor
            out.append([(anchor_radius ** 2 - float(d @ d))])
        return np.concatenate(out)

    def cons_j(x):
        st = state(x)
        rows = [Abig @ force_jacobian(F, st["z"], st["e"]), (-4.0 * (st["R"].T @ st["e"]) / scale)[None, :]]
        if anchor is not None:
            rows.append((-2.0 * (x - anchor))[None, :])
        return np.vstack(rows)

    # SLSQP in growing boxes (a crude trust region): each stage restarts from the last
    # near-feasible iterate; this keeps it from diverging on flexible graphs
    full = 2.0 * float(np.sqrt(np.max(F.d2) + r))
    found = []
    for x0 in starts:
        x = np.asarray(x0, dtype=float).reshape(-1)
        best = None
        for width in (f * full for f in stages):
            box = list(zip(x - width, x + width))
            try:
                res = minimize(obj, x, jac=True, method="SLSQP", bounds=box,
                               constraints=[{"type": "ineq", "fun": cons_f, "jac": cons_j}],
                               options={"maxiter": maxiter, "ftol": SOLVER_FTOL})
            except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - defensive
                break
            xn = res.x
            # near-feasible points are kept: the exact re-check (with shrinking) decides
            if not (np.all(np.isfinite(xn)) and np.all(cons_f(xn) >= -10.0 * margin)):
                break
            x = best = xn
            if not np.any(np.isclose(np.abs(xn - np.array(box)[:, 0]), 0.0, atol=FLOAT_EQ_RTOL * width) |
                          np.isclose(np.abs(xn - np.array(box)[:, 1]), 0.0, atol=FLOAT_EQ_RTOL * width)):
                break  # interior optimum: no need to enlarge the box
        if best is not None:
            found.append(best)
            if stop_at is not None and np.all(cons_f(best) >= 0) and \
                    float(np.sum(error(F, best) ** 2)) >= stop_at * stop_at:
                break
    found.sort(key=lambda x: -float(np.sum(error(F, x) ** 2)))
    return found


def _feasible(F: FormationData, Abig: np.ndarray, bbig: np.ndarray, r: float, x: np.ndarray) -> bool:
    _, e, y = stress_force(F, x)
    return bool(np.all(bbig + Abig @ y.reshape(-1) >= 0) and float(e @ e) <= r * r)


def starts_near(F: FormationData, cells: list[Any], anchor: np.ndarray, r: float, count: int,
                rng: np.random.Generator, extra: list[np.ndarray] = (), rotations: bool = True) -> list[np.ndarray]:
    """Feasible start points on rays from the realisation p~.

    Direction u in e-space: the right singular vectors of R(p~)^T with the smallest singular
    values first (the cheapest directions for the request y ~ R^T e), then random ones; the
    state moves by t (2R)^+ u with the largest feasible t found by bisection.
    """
    Abig, bbig = _stack_cells(F, cells)
    out = [np.asarray(s, dtype=float).reshape(-1) for s in extra]
    # the cells are not rotation invariant: also start from rotated copies of the realisation
    bases = [anchor]
    for _ in range(max(count - 1, 0) if rotations else 0):
        Qm, _ = np.linalg.qr(rng.standard_normal((F.m, F.m)))
        bases.append((anchor.reshape(F.n, F.m) @ Qm.T).reshape(-1))
    for k, base in enumerate(bases):
        out += _rays(F, Abig, bbig, base, r, 2 if k else 2 * count, rng)
    return out


def ray_candidates(F: FormationData, cells: list[Any], anchor: np.ndarray, r: float, count: int,
                   rng: np.random.Generator) -> list[np.ndarray]:
    """Feasible points far out on rays from p~ (the bisection's last feasible point, slightly shrunk)."""
    Abig, bbig = _stack_cells(F, cells)
    return _rays(F, Abig, bbig, anchor, r, count, rng, fraction=0.99)


def _rays(F: FormationData, Abig: np.ndarray, bbig: np.ndarray, anchor: np.ndarray, r: float, count: int,
          rng: np.random.Generator, fraction: float = 0.5) -> list[np.ndarray]:
    out = []
    P = anchor.reshape(F.n, F.m)
    R = rigidity_matrix(F, P[F.tails] - P[F.heads])
    _, _, Vt = np.linalg.svd(R.T, full_matrices=False)
    dirs = [sign * Vt[-1 - k] for k in range(min((count + 1) // 2, Vt.shape[0])) for sign in (1.0, -1.0)]
    while len(dirs) < count:
        u = rng.standard_normal(F.n_edges)
        dirs.append(u / np.linalg.norm(u))
    pinv = np.linalg.pinv(2.0 * R)
    for u in dirs[:count]:
        h = pinv @ (r * u)
        lo, hi = 0.0, 1.0
        if _feasible(F, Abig, bbig, r, anchor + h):
            lo = 1.0
        else:
            for _ in range(12):
                mid = 0.5 * (lo + hi)
                if _feasible(F, Abig, bbig, r, anchor + mid * h):
                    lo = mid
                else:
                    hi = mid
        out.append(anchor + fraction * lo * h + JITTER * rng.standard_normal(F.n * F.m))
    return out


def exact_check(F: FormationData, cells: list[Any], d2_exact: list[Any], r_sq: Any, x: np.ndarray, *,
                anchor: tuple[flint.fmpq, ...] | None = None, anchor_radius: float | None = None,
                x_exact: list[Any] | None = None) -> Witness | None:
    """Re-check a float state exactly (or the given exact flat state ``x_exact``); a :class:`Witness` or None."""
    xq = X.q_vec(x) if x_exact is None else list(x_exact)
    edges = list(zip(F.tails.tolist(), F.heads.tolist()))
    e, y, _ = X.error_and_force(F.n, F.m, edges, d2_exact, xq)
    e_sq = X.sq_norm(e)
    if X.diff_sign(r_sq, e_sq) < 0:
        return None
    for i, c in enumerate(cells):
        eta = [-v for v in y[i]]
        if not X.strictly_inside_cell(c.A_exact, c.b_exact, eta):
            return None
    if anchor is not None:
        dist_sq = X.sq_norm([a - b for a, b in zip(xq, anchor)])
        if not (dist_sq < X.fmpq_from_float(anchor_radius) ** 2):
            return None
    if X.diff_sign(e_sq, 0) == 0:
        lower = 0.0
    else:
        with flint.ctx.workprec(128):
            lower = X.float_down(X.arb_of(e_sq).sqrt())
    return Witness(x=np.array([float(v) for v in x]).reshape(F.n, F.m), x_exact=tuple(xq), e_sq=e_sq,
                   lower=max(lower, 0.0))


def best_witness(F: FormationData, cells: list[Any], d2_exact: list[Any], r_sq: Any, candidates: list[np.ndarray],
                 *, anchor_float: np.ndarray, anchor: tuple[flint.fmpq, ...] | None = None,
                 anchor_radius: float | None = None) -> Witness | None:
    """First candidate (best first) that passes the exact check, shrinking towards the anchor."""
    for x in candidates:
        for f in WITNESS_PULL_IN:
            w = anchor_float + f * (x - anchor_float)
            wit = exact_check(F, cells, d2_exact, r_sq, w, anchor=anchor, anchor_radius=anchor_radius)
            if wit is not None:
                return wit
    return None


def _realise(F: FormationData, start: np.ndarray, target: np.ndarray, pinv: np.ndarray, iters: int = 12) -> np.ndarray:
    """Chord iteration towards e(x) = target: x <- x - (2 R(p~))^+ (e(x) - target)."""
    x = start.copy()
    x_prev = start.copy()
    prev = np.inf
    with np.errstate(all="ignore"):
        for _ in range(iters):
            res = error(F, x) - target
            nr = float(res @ res)
            if not np.isfinite(nr) or nr > prev:  # the chord iteration diverges: keep the last iterate
                return x_prev
            if nr <= CHORD_RTOL ** 2 * (1.0 + float(target @ target)):
                break
            prev = nr
            x_prev = x
            x = x - pinv @ res
    return x


def lp_candidates(F: FormationData, cells: list[Any], anchor: np.ndarray, r: float, count: int,
                  rng: np.random.Generator, *, margin: float) -> list[np.ndarray]:
    """Equilibrium candidates from the linearised worst case at the realisation p~.

    Near p~, y ~ R(p~)^T e, so the worst case is approximately max ||e|| over the polytope
    {e : -a_j . (R^T e)_i <= b_j, |e_k| <= r}: a convex maximisation, attained at vertices. Vertices
    are found by LPs (HiGHS) in ``count`` directions; each is realised by Gauss-Newton on
    e(x) = s e_v and shrunk (s) until the true state is feasible (float); the exact re-check
    comes later.
    """
    from scipy.optimize import linprog

    Abig, bbig = _stack_cells(F, cells)
    P = anchor.reshape(F.n, F.m)
    R0 = rigidity_matrix(F, P[F.tails] - P[F.heads])
    G = -(Abig @ R0.T)
    h = (1.0 - margin) * bbig
    M = F.n_edges
    dirs = []
    for k in range(M):
        for s in (1.0, -1.0):
            v = np.zeros(M)
            v[k] = s
            dirs.append(v)
    rng.shuffle(dirs)
    dirs = dirs[: max(count // 2, 1)]
    while len(dirs) < count:
        dirs.append(rng.standard_normal(M))
    pinv = np.linalg.pinv(2.0 * R0)
    out = []
    for c in dirs:
        res = linprog(-c, A_ub=G, b_ub=h, bounds=[(-r, r)] * M, method="highs")
        if res.status != 0:
            continue
        ev = np.asarray(res.x, dtype=float)
        nv = float(np.linalg.norm(ev))
        if nv <= 0:
            continue
        if nv > (1.0 - margin) * r:
            ev = ev * ((1.0 - margin) * r / nv)
        for s in (1.0, 0.6, 0.3, 0.1, 0.03):
            x = _realise(F, anchor, s * ev, pinv)
            if _feasible(F, Abig, (1.0 - margin / 2) * bbig, (1.0 - margin / 2) * r, x):
                out.append(x)
                break
    return out


def sample_candidates(F: FormationData, cells: list[Any], anchor: np.ndarray, r: float, count: int,
                      rng: np.random.Generator, *, margin: float, keep: int = 3) -> list[np.ndarray]:
    """The best of ``count`` random states around p~ (several scales) that are feasible in float.

    Vectorised: cheap, and robust where the linearisation behind :func:`lp_candidates` fails
    (ill-conditioned R(p~), large r).
    """
    Abig, bbig = _stack_cells(F, cells)
    per = max(count // 4, 1)
    lim = ((1.0 - margin) * r) ** 2
    best: list[tuple[float, np.ndarray]] = []
    scale0 = np.sqrt(r) / max(np.sqrt(F.n), 1.0)
    for f in (0.03, 0.1, 0.3, 1.0):
        X = anchor + (f * scale0) * rng.standard_normal((per, anchor.size))
        P = X.reshape(per, F.n, F.m)
        z = P[:, F.tails] - P[:, F.heads]
        e = np.einsum("bkm,bkm->bk", z, z) - F.d2
        y = np.einsum("ik,bkm->bim", F.B, z * e[..., None]).reshape(per, -1)
        n2 = np.einsum("bk,bk->b", e, e)
        ok = (n2 <= lim) & np.all(Abig @ y.T <= (1.0 - margin) * bbig[:, None], axis=0)
        for k in np.flatnonzero(ok):
            best.append((float(n2[k]), X[k]))
    best.sort(key=lambda t: -t[0])
    return [x for _, x in best[:keep]]


def graph_triangles(F: FormationData) -> list[tuple[int, int, int]]:
    """The 3-cycles (a < b < c) of the graph, sorted."""
    E = {(min(a, b), max(a, b)) for a, b in zip(F.tails.tolist(), F.heads.tolist())}
    return sorted((a, b, c) for a, b in E for c in range(b + 1, F.n) if (a, c) in E and (b, c) in E)


def _collapse(F: FormationData, x: np.ndarray, tri: tuple[int, int, int]) -> np.ndarray:
    """x with the vertex of ``tri`` opposite its longest side moved onto the line of the other two."""
    P = x.reshape(F.n, F.m).copy()
    a, b, c = tri
    sides = [np.linalg.norm(P[b] - P[c]), np.linalg.norm(P[a] - P[c]), np.linalg.norm(P[a] - P[b])]
    o = (a, b, c)[int(np.argmax(sides))]
    p, q = [v for v in (a, b, c) if v != o]
    u = P[q] - P[p]
    uu = float(u @ u)
    if uu > TINY:
        P[o] = P[p] + (float((P[o] - P[p]) @ u) / uu) * u
    return P.reshape(-1)


def component_starts(F: FormationData, count: int, rng: np.random.Generator, *,
                     max_draws: int = 4, collapse: bool = True) -> Iterator[np.ndarray]:
    """Start points spread over the components of the sublevel set (flips and singular frameworks).

    Each start is a realisation of d reached by Gauss-Newton from a random state (a random flip
    class), with one triangle of the graph collapsed onto a line when the graph has triangles: the
    large-||e|| equilibria of Psi sit near such singular frameworks (e in the left kernel of R).
    A generator (the caller may stop early; the draws then depend on the values seen only); at most
    ``count`` starts from at most ``max_draws * count`` random draws (counts, not times).
    ``collapse=False`` (the caller proved that the sublevel set holds no singular framework):
    randomly perturbed realisations instead.
    """
    tris = graph_triangles(F)
    made = 0
    for _ in range(max_draws * count):
        if made >= count:
            return
        x, res = gauss_newton_realisation(F, rng.standard_normal(F.n * F.m))
        if not np.isfinite(res) or res > REALISATION_RTOL * (1.0 + float(np.max(F.d2))):
            continue
        if tris and collapse:
            x = _collapse(F, x, tris[int(rng.integers(len(tris)))])
        else:
            x = x + (0.3 * np.sqrt(float(np.max(F.d2))) * rng.uniform()) * rng.standard_normal(x.size)
        made += 1
        yield x


def pull_requests_in(F: FormationData, x: np.ndarray, shrink: float, *, iters: int = 8) -> np.ndarray:
    """A state near x whose request is (1 - shrink) times that of x (Newton steps on y(x') = y_t).

    For x in the closed Psi (a simulation's end state, sliding on cell boundaries), the target
    request -(1 - shrink) y(x) lies strictly inside every V_i (0 is interior, V_i convex); the exact
    check decides whether the Newton iterate is in Psi.
    """
    x = np.asarray(x, dtype=float).reshape(-1).copy()
    _, e, y = stress_force(F, x)
    target = (1.0 - shrink) * y.reshape(-1)
    with np.errstate(all="ignore"):
        for _ in range(iters):
            z, e, y = stress_force(F, x)
            res = target - y.reshape(-1)
            if not np.all(np.isfinite(res)):
                break
            step, *_ = np.linalg.lstsq(force_jacobian(F, z, e), res, rcond=None)
            x = x + step
    return x
