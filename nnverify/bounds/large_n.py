"""Certified worst case of the consensus error over Psi for large N (hundreds to thousands of agents).

The dense engine (:mod:`nnverify.bounds.worst_case`) lifts the problem to an SDP in (N - 1) m
variables and falls back to the closed form sqrt(sum_i delta_i^2 / lambda_2) beyond a few dozen
agents. This engine keeps everything sparse and proves

.. math:: \\sup_{x\\in\\Psi} \\|z\\|^2 \\le \\max_{w\\in P} \\sum_{k=1}^K d_k \\|y_k(w)\\|^2
          + \\tau \\sum_i \\rho_i

(:mod:`nnverify.bounds.large_n_cert`): the K slowest modes phi_2..phi_{K+1} of L carry the
maximiser (the worst case is a few blocks of agents parked at the vertices of their Voronoi cells,
a smooth, low-frequency input), so they are bounded through the geometry of the polytope P (a
branch-and-bound over directions of the mK-dimensional image of P, each node one sparse LP) and
only the remaining modes through the ball bound, weighted by tau ~ 1/lambda_{K+2} instead of
1/lambda_2. The matrix inequality that splits the modes is decided exactly (banded LDL^T over Q);
the LP multipliers enter only as rational numbers in a weak-duality bound evaluated exactly.

The lower bound is a rational state proven to lie in Psi (exact test of every action of every
agent), from the successive-linearisation ascent over P started at the branch-and-bound's best
direction. The gap upper/lower is about 1.13 with K = 1 and 1.09 with K = 2 on the triangle strip.
Budgets are counts (nodes, ascent steps); the result depends on the input only.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.bounds.large_n_cert import ModalCertificate, modal_matrix_pd, verify_modal
from nnverify.bounds.large_n_lp import SparsePsi, build_sparse_psi
from nnverify.bounds.wc_witness import agent_in_psi, sqrt_up
from nnverify.bounds.worst_case import WEIGHTED_MAX_N
from nnverify.errors import InvalidInput, NotCertified
from nnverify.loop.system import System
from nnverify.numbers.exact import fmpq_from_float, to_float
from nnverify.tolerances import (
    EIGSH_SHIFT,
    FLOAT_EQ_RTOL,
    LARGE_N_BNB_RTOL,
    LARGE_N_CLUSTER_RTOL,
    LARGE_N_MARGIN_RTOL,
    OUTWARD_ROUND_RTOL,
    TINY,
)

__all__ = ["LARGE_N_MIN_AGENTS", "LargeNResult", "large_n_applies", "large_n_worst_case", "verify_large_n"]

#: :func:`nnverify.bounds.consensus.consensus_bounds` ("auto" mode) uses this engine above this
#: many agents, where the dense engine has fallen back to the closed form.
LARGE_N_MIN_AGENTS = WEIGHTED_MAX_N

#: Default number of slow modes bounded geometrically.
DEFAULT_MODES = 1
#: Default branch-and-bound budget (LP solves over P).
DEFAULT_MAX_NODES = 400
#: Ascent steps per start (each one LP).
ASCENT_STEPS = 60
#: Bits of the dyadic grid of Phi's entries (relative to 1).
PHI_BITS = 40


@dataclass(frozen=True)
class LargeNResult:
    """Certified enclosure lower <= sup_{x in Psi} ||z|| <= upper.

    Attributes
    ----------
    lower, upper : float
        Outward-rounded square roots of ``lower_sq_exact`` and ``upper_sq_exact``.
    lower_sq_exact, upper_sq_exact : flint.fmpq
        ||z(witness)||^2 exactly, and the certified bound on sup ||z||^2.
    corrected_sq_exact : flint.fmpq
        The closed form tau_0 sum_i rho_i with tau_0 >= 1/lambda_2 proven by the same banded test
        (K = 0), i.e. the corrected bound sum_i delta_i^2 / lambda_2 rounded up.
    witness : ndarray (N, m)
    witness_exact : tuple of tuples of fmpq
    certificate : ModalCertificate
    modes : int
        K.
    lambda2 : float
        Algebraic connectivity of L (float, informative; the proven tau_0 carries the rigour).
    gap : float
        upper / lower.
    nodes, leaves, lp_solves : int
        Branch-and-bound nodes evaluated, leaves of the final tree, LPs solved in total.
    timings : dict
        Seconds per stage (informative only).
    """

    lower: float
    upper: float
    lower_sq_exact: Any
    upper_sq_exact: Any
    corrected_sq_exact: Any
    witness: np.ndarray
    witness_exact: tuple
    certificate: ModalCertificate
    modes: int
    lambda2: float
    gap: float
    nodes: int
    leaves: int
    lp_solves: int
    timings: dict = field(default_factory=dict)


def large_n_applies(S) -> bool:
    """True if ``S`` is a system this engine handles and the dense engine would fall back:
    more than :data:`LARGE_N_MIN_AGENTS` agents and no algebraic action set."""
    return (isinstance(S, System) and S.graph.n_agents > LARGE_N_MIN_AGENTS
            and all(U.arithmetic != "algebraic" for U in S.action_sets))


# --- spectral data ---------------------------------------------------------------------------------


def _low_modes(D: SparsePsi, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k smallest eigenpairs of L (float; deterministic start vector)."""
    N = D.n_agents
    if N <= 400:
        lam, vec = np.linalg.eigh(D.laplacian.toarray())
        return lam[:k], vec[:, :k]
    import scipy.sparse.linalg as spla

    v0 = np.cos(0.7 * np.arange(N)) + 0.1
    lam, vec = spla.eigsh(D.laplacian, k=k, sigma=-EIGSH_SHIFT, which="LM", v0=v0)
    o = np.argsort(lam)
    return lam[o], vec[:, o]


def _dyadic(x: float, bits: int) -> flint.fmpq:
    return flint.fmpq(round(x * (1 << bits)), 1 << bits)


def _up(x: float, bits: int = 24) -> flint.fmpq:
    """A dyadic rational >= x (x > 0) with ``bits`` significant bits (few bits keep the exact
    elimination's numbers small)."""
    e = math.frexp(x)[1]
    return flint.fmpq(math.ceil(x * 2.0 ** (bits - e)), 1) * flint.fmpq(2) ** (e - bits)


def _order(D: SparsePsi) -> tuple[int, ...]:
    """Reverse Cuthill-McKee order of L^2 (small bandwidth for the banded LDL^T)."""
    import scipy.sparse.csgraph as csg

    L = D.laplacian
    p = csg.reverse_cuthill_mckee((abs(L) @ abs(L)).tocsr(), symmetric_mode=True)
    return tuple(int(i) for i in p)


def _modes_with_gap(lam: np.ndarray, K: int, extra: int) -> int:
    """K, raised (by at most ``extra``) while lambda_{K+2} equals lambda_{K+1} (relative
    LARGE_N_CLUSTER_RTOL): a
    degenerate eigenvalue (a cycle's lambda_2 = lambda_3) is split between the modal part and the
    ball part only at a loss, so the whole cluster goes into the modal part."""
    k = K
    while 0 < k < K + extra and k + 2 < len(lam) and lam[k + 1] <= lam[k] * (1.0 + LARGE_N_CLUSTER_RTOL):
        k += 1
    return k


def _certificate_data(D: SparsePsi, K: int, order: tuple) -> tuple[Any, tuple, tuple, Any, float]:
    """(tau, d, phi) for K modes with a proven matrix inequality, and the K = 0 tau_0.

    Raises
    ------
    NotCertified
        If no margin in the count-bounded list passes the exact inertia test.
    """
    lam, vec = _low_modes(D, K + 2)
    if not lam[1] > 0:
        raise NotCertified("large-N bound: lambda_2 is not positive (disconnected graph?)")
    N = D.n_agents
    last = None
    for attempt in range(4):
        eps = LARGE_N_MARGIN_RTOL * 10.0 ** attempt
        tau0 = _up((1.0 + eps) / lam[1])
        if not modal_matrix_pd(N, D.edges, ModalCertificate(tau=tau0, d=(), phi=(), order=order, scale=(), tree=())):
            last = "tau_0"
            continue
        tau = _up((1.0 + eps) / lam[K + 1]) if K else tau0
        d = tuple(_up(max(1.0 / lam[k] - to_float(tau), 0.0) + eps / lam[k]) for k in range(1, K + 1))
        phi = tuple(tuple(_dyadic(float(vec[i, k]), PHI_BITS) for i in range(N)) for k in range(1, K + 1))
        probe = ModalCertificate(tau=tau, d=d, phi=phi, order=order, scale=(), tree=())
        if modal_matrix_pd(N, D.edges, probe):
            return tau, d, phi, tau0, float(lam[1])
        last = "modal"
    raise NotCertified(f"large-N bound: the {last} matrix inequality could not be proven")


# --- branch and bound over directions --------------------------------------------------------------


@dataclass
class _Node:
    lo: np.ndarray
    hi: np.ndarray
    ub: float = 0.0
    c: np.ndarray | None = None
    w: np.ndarray | None = None
    lb: float = 0.0
    axis: int = -1
    kids: tuple = ()


def _evaluate(D: SparsePsi, node: _Node, phi_f: np.ndarray, d_f: np.ndarray, s_f: np.ndarray) -> None:
    m, K = D.dimension, len(d_f)
    dd = np.repeat(d_f, m)
    q0 = (node.lo + node.hi) / 2
    p0 = s_f * q0
    g = sum(d_f[k] * np.outer(phi_f[k], p0[k * m:(k + 1) * m]) for k in range(K))
    val, w, c = D.lp_max(g)
    F = max(D.support_float(g, c), val, 0.0)
    free = [a for a in range(len(q0)) if node.lo[a] != node.hi[a]]
    worst = 0.0
    for mask in range(1 << len(free)):
        pe = node.lo.copy()
        for b, a in enumerate(free):
            if mask >> b & 1:
                pe[a] = node.hi[a]
        pe = s_f * pe
        ip = float((dd * p0 * pe).sum())
        worst = math.inf if ip <= 0 else max(worst, float((dd * pe * pe).sum()) / ip ** 2)
    node.ub = F * F * worst
    node.c, node.w = c, w
    node.lb = max(val, 0.0) ** 2 / float((dd * p0 * p0).sum())


def _bnb(D: SparsePsi, phi_f, d_f, s_f, max_nodes: int) -> tuple[list[_Node], float, Any, int, int]:
    """Float branch and bound; (face roots, best lower value, its LP vertex w, nodes, leaves)."""
    dim = D.dimension * len(d_f)
    roots: list[_Node] = []
    heap: list[tuple[float, int, _Node]] = []
    count = 0
    best_lb, best_w = -1.0, None
    for a in range(dim):
        for sg in (1.0, -1.0):
            lo, hi = -np.ones(dim), np.ones(dim)
            lo[a] = hi[a] = sg
            nd = _Node(lo, hi)
            _evaluate(D, nd, phi_f, d_f, s_f)
            count += 1
            roots.append(nd)
            heapq.heappush(heap, (-nd.ub, count, nd))
            if nd.lb > best_lb:
                best_lb, best_w = nd.lb, nd.w
    while heap and count + 2 <= max_nodes:
        ub, _, nd = heap[0]
        if -ub <= best_lb * (1.0 + LARGE_N_BNB_RTOL):
            break
        heapq.heappop(heap)
        free = [a for a in range(dim) if nd.lo[a] != nd.hi[a]]
        a = max(free, key=lambda t: (nd.hi[t] - nd.lo[t], -t))
        mid = (nd.lo[a] + nd.hi[a]) / 2
        left = _Node(nd.lo.copy(), nd.hi.copy())
        right = _Node(nd.lo.copy(), nd.hi.copy())
        left.hi[a] = mid
        right.lo[a] = mid
        nd.axis, nd.kids = a, (left, right)
        for ch in (left, right):
            _evaluate(D, ch, phi_f, d_f, s_f)
            count += 1
            heapq.heappush(heap, (-ch.ub, count, ch))
            if ch.lb > best_lb:
                best_lb, best_w = ch.lb, ch.w
    return roots, best_lb, best_w, count, len(heap)


def _tokens(root: _Node) -> tuple:
    out: list = []
    stack = [root]
    while stack:
        nd = stack.pop()
        if nd.kids:
            out.append(("split", nd.axis))
            stack.append(nd.kids[1])
            stack.append(nd.kids[0])
        else:
            c = nd.c if nd.c is not None else np.zeros(0)
            out.append(("leaf", tuple(fmpq_from_float(float(x)) for x in c)))
    return tuple(out)


# --- lower bound: ascent and exact witness ---------------------------------------------------------


def _ascent(D: SparsePsi, w: np.ndarray, steps: int) -> tuple[np.ndarray, float]:
    """Successive linearisation from a vertex w of P (f never decreases; count-bounded)."""
    f = D.objective(w)
    for _ in range(steps):
        _, w2, _ = D.lp_max(D.potential(w))
        f2 = D.objective(w2)
        if not f2 > f * (1.0 + FLOAT_EQ_RTOL):
            break
        w, f = w2, f2
    return w, f


def _witness(D: SparsePsi, w: np.ndarray) -> tuple[list[list[flint.fmpq]], Any]:
    """A rational state x in Psi near the input w, and ||z(x)||^2 exactly.

    x is the float potential -y (L y = w) on a dyadic grid, then shrunk towards consensus by the
    exact factor s <= 1 that puts every eta_i = -(L x)_i back into V_i (V_i convex, 0 inside);
    finally every action of every agent is tested exactly (0 in phi_i(eta_i)).
    """
    N, m = D.n_agents, D.dimension
    y = -D.potential(w)
    scale = max(float(np.abs(y).max()), TINY)
    bits = 50 - math.frexp(scale)[1]
    den = flint.fmpz(2) ** bits if bits >= 0 else flint.fmpz(1)
    x = [[flint.fmpq(round(y[i, c] * 2.0 ** bits), 1) / den if bits >= 0 else flint.fmpq(round(y[i, c]))
          for c in range(m)] for i in range(N)]
    eta = _eta(D, x)
    s = flint.fmpq(1)
    for i in range(N):
        c = D.cells[D.cell_of[i]]
        for a, b in zip(c.A_exact, c.b_exact):
            v = sum((flint.fmpq(ak) * e for ak, e in zip(a, eta[i])), flint.fmpq(0))
            if v > 0 and flint.fmpq(b) < s * v:
                s = flint.fmpq(b) / v
    if s != 1:
        x = [[s * v for v in row] for row in x]
        eta = [[s * v for v in row] for row in eta]
    bad = [i for i in range(N) if not agent_in_psi(D.cells[D.cell_of[i]].U, eta[i])]
    if bad:
        raise NotCertified(f"large-N witness is not in Psi (agents {bad[:5]})")
    z2 = flint.fmpq(0)
    for i, j in D.edges:
        for c in range(m):
            t = x[i][c] - x[j][c]
            z2 += t * t
    return x, z2


def _eta(D: SparsePsi, x: list) -> list[list[flint.fmpq]]:
    N, m = D.n_agents, D.dimension
    eta = [[flint.fmpq(0)] * m for _ in range(N)]
    for i, j in D.edges:
        for c in range(m):
            t = x[i][c] - x[j][c]
            eta[i][c] -= t
            eta[j][c] += t
    return eta


def _lower_from(q: Any) -> float:
    """A float a with a^2 <= q (q >= 0 rational)."""
    v = math.sqrt(max(to_float(q), 0.0)) * (1.0 - OUTWARD_ROUND_RTOL)
    while v > 0 and fmpq_from_float(v) * fmpq_from_float(v) > q:
        v = math.nextafter(v, 0.0)
    return max(v, 0.0)


def _best_ascent(D: SparsePsi, seeds: list, witness_hint: Any) -> np.ndarray:
    """The best end point of the ascent over the seeds, the hint's input and six Fiedler directions."""
    N, m = D.n_agents, D.dimension
    if witness_hint is not None:
        try:
            xh = np.asarray(witness_hint, dtype=float).reshape(N, m)
        except (TypeError, ValueError):
            raise InvalidInput(f"witness_hint must be an array of shape ({N}, {m})") from None
        if not np.all(np.isfinite(xh)):
            raise InvalidInput("witness_hint has non-finite entries")
        seeds.append(-(D.laplacian @ xh))
    _, vec = _low_modes(D, 2)
    for j in range(6):
        a = math.pi * j / 6
        seeds.append(D.lp_max(np.outer(vec[:, 1], [math.cos(a), math.sin(a)] + [0.0] * (m - 2)))[1])
    best_w: Any = None
    best_f = -1.0
    for w0 in seeds:
        w, f = _ascent(D, w0, ASCENT_STEPS)
        if f > best_f:
            best_w, best_f = w, f
    return best_w


# --- driver ----------------------------------------------------------------------------------------


def large_n_worst_case(S, *, modes: int = DEFAULT_MODES, max_nodes: int = DEFAULT_MAX_NODES,
                       witness_hint: Any = None) -> LargeNResult:
    """Certified enclosure of sup_{x in Psi} ||z|| for a consensus system with many agents.

    Parameters
    ----------
    S : System
        Connected graph, rational action sets (float sets count by their binary values).
    modes : int
        K >= 0, the number of slow modes bounded geometrically (0: the corrected bound only); raised
        by up to 2 to keep a degenerate eigenvalue cluster whole (``result.modes`` is the K used).
    max_nodes : int
        Branch-and-bound budget (LP solves), >= 2 m K.
    witness_hint : array (N, m), optional
        A state believed to lie in Psi (a simulation's end state): its input w = -(L⊗I)x seeds the
        ascent (the witness is certified exactly whatever the hint).

    Returns
    -------
    LargeNResult

    Raises
    ------
    InvalidInput
        Bad arguments or system (an action set failing (A1)).
    NotCertified
        A certificate could not be built or verified (algebraic cells, inertia test failed).
    SolverFailure
        An LP status other than OPTIMAL.

    Examples
    --------
    >>> from nnverify.loop.graphs import triangle_strip_graph
    >>> from nnverify.loop.system import make_system
    >>> from nnverify.study.design import triangle_actions
    >>> S = make_system(triangle_strip_graph(100), triangle_actions(0.01, 0.0))
    >>> r = large_n_worst_case(S)
    >>> r.gap < 1.2, r.lower_sq_exact <= r.upper_sq_exact <= r.corrected_sq_exact
    (True, True)
    """
    if isinstance(modes, bool) or not isinstance(modes, int) or modes < 0:
        raise InvalidInput(f"modes must be an int >= 0, got {modes!r}")
    t0 = time.perf_counter()
    D = build_sparse_psi(S)
    N, m = D.n_agents, D.dimension
    if N < 3:
        raise InvalidInput("large-N bound: needs at least 3 agents")
    K = min(modes, N - 2)
    if K:
        K = min(_modes_with_gap(_low_modes(D, min(K + 4, N))[0], K, 2), N - 2)
    if isinstance(max_nodes, bool) or not isinstance(max_nodes, int) or max_nodes < 2 * m * K:
        raise InvalidInput(f"max_nodes must be an int >= 2 m K = {2 * m * K}, got {max_nodes!r}")
    timings: dict[str, float] = {"setup": time.perf_counter() - t0}
    t = time.perf_counter()
    order = _order(D)
    tau, d, phi, tau0, lam2 = _certificate_data(D, K, order)
    timings["matrix_inequality"] = time.perf_counter() - t
    t = time.perf_counter()
    d_f = np.array([to_float(x) for x in d])
    phi_f = np.array([[to_float(v) for v in row] for row in phi]) if K else np.zeros((0, N))
    scale = tuple(fmpq_from_float(1.0 / math.sqrt(x)) for x in d_f for _ in range(m))
    s_f = np.array([to_float(x) for x in scale])
    seeds: list[np.ndarray] = []
    nodes = leaves = 0
    tree: tuple = ()
    if K:
        roots, _, bnb_w, nodes, leaves = _bnb(D, phi_f, d_f, s_f, max_nodes)
        tree = tuple(_tokens(r) for r in roots)
        seeds.append(bnb_w)
    timings["bnb"] = time.perf_counter() - t
    cert = ModalCertificate(tau=tau, d=d, phi=phi, order=order, scale=scale, tree=tree)
    t = time.perf_counter()
    upper_sq = verify_modal(N, D.edges, cert, D.vertices, D.cell_of, D.rho, m)
    corrected_sq = tau0 * sum(D.rho, flint.fmpq(0))
    upper_sq = min(upper_sq, corrected_sq)
    timings["verify"] = time.perf_counter() - t
    t = time.perf_counter()
    best_w = _best_ascent(D, seeds, witness_hint)
    x, lower_sq = _witness(D, best_w)
    timings["witness"] = time.perf_counter() - t
    if lower_sq > upper_sq:
        raise NotCertified("large-N bound: the witness exceeds the certified upper bound (defect)")
    lower, upper = _lower_from(lower_sq), sqrt_up(upper_sq)
    timings["total"] = time.perf_counter() - t0
    xf = np.array([[to_float(v) for v in row] for row in x])
    return LargeNResult(lower=lower, upper=upper, lower_sq_exact=lower_sq, upper_sq_exact=upper_sq,
                        corrected_sq_exact=corrected_sq, witness=xf, witness_exact=tuple(tuple(r) for r in x),
                        certificate=cert, modes=K, lambda2=lam2, gap=upper / lower if lower > 0 else math.inf, nodes=nodes,
                        leaves=leaves, lp_solves=D.lp_solves, timings=timings)


def verify_large_n(S, result: LargeNResult) -> Any:
    """Re-check a :class:`LargeNResult` from the system's data; returns the proven bound on sup ||z||^2.

    Raises
    ------
    NotCertified
        If the witness is not in Psi, its value differs, or the certificate fails.
    """
    if not isinstance(result, LargeNResult):
        raise InvalidInput(f"expected a LargeNResult, got {type(result).__name__}")
    D = build_sparse_psi(S)
    x = [list(r) for r in result.witness_exact]
    eta = _eta(D, x)
    if any(not agent_in_psi(D.cells[D.cell_of[i]].U, eta[i]) for i in range(D.n_agents)):
        raise NotCertified("large-N witness is not in Psi")
    z2 = sum(((x[i][c] - x[j][c]) ** 2 for i, j in D.edges for c in range(D.dimension)), flint.fmpq(0))
    if z2 != result.lower_sq_exact:
        raise NotCertified("large-N witness value does not match lower_sq_exact")
    bound = verify_modal(D.n_agents, D.edges, result.certificate, D.vertices, D.cell_of, D.rho, D.dimension)
    if result.upper_sq_exact not in (bound, result.corrected_sq_exact):
        raise NotCertified("large-N certificate proves a different bound than upper_sq_exact")
    if result.upper_sq_exact != bound:
        tau0_cert = ModalCertificate(tau=result.corrected_sq_exact / sum(D.rho, flint.fmpq(0)), d=(), phi=(),
                                     order=result.certificate.order, scale=(), tree=())
        if not modal_matrix_pd(D.n_agents, D.edges, tau0_cert):
            raise NotCertified("large-N corrected bound: tau_0 is not proven >= 1/lambda_2")
    if result.lower_sq_exact > result.upper_sq_exact:
        raise NotCertified("large-N witness exceeds the certified bound")
    return result.upper_sq_exact
