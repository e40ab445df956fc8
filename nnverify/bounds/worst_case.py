"""Certified worst case of the consensus error over the invariant set Psi.

For the nearest-neighbor consensus loop (eq:cl_nnc_x) the Lyapunov function
V = 1/2 x^T (L⊗I) x has V' = sum_i <(Lx)_i, w_i>, w_i in conv phi_i(-(Lx)_i); by Lemma 2 every
nonzero selected action makes its term <= -1/2 ||u||^2 < 0, so the solutions converge to the
*closed* set

.. math:: \\Psi = \\{x : -(L\\otimes I)x_i \\in V_{U_i}(0)\\ \\forall i\\}

(every agent's nearest action includes 0; the paper writes int(.)). This module computes a
certified enclosure lower <= sup_{x in Psi} ||z|| <= upper, z = (B^T⊗I)x:

* ``lower``: a rational witness x proven to lie in Psi exactly (0 in phi_i for every action of
  every agent), found by successive-linearisation ascent (and branch-and-bound incumbents);
* ``upper``: the smallest of (a) the spectral bound sum_i rho_i / mu with rho_i >= delta_i^2 and
  a rational mu <= lambda_2 proven by an exact positive-definiteness test of L + 11^T - mu I;
  (b) a Shor + RLT semidefinite relaxation solved by Clarabel (status OPTIMAL only), whose
  rounded dual multipliers are re-verified exactly; (c) branch-and-bound on (b) when the gap is
  wide; (d) exact vertex enumeration (max of a convex function is at a vertex) for small
  rational systems, which makes lower = upper; (e) for larger systems, the weighted spectral
  bound sum_i nu_i rho_i (dual of the Shor relaxation with ball constraints, weights optimised
  by Clarabel and re-verified, :mod:`nnverify.bounds.wc_weighted`).

Mode "tight" (the Monte Carlo study's default for consensus) runs these from the cheapest up --
spectral, weighted, SDP, branch-and-bound, enumeration -- and stops as soon as upper/lower <=
``gap_target`` is certified.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import flint
import numpy as np

from nnverify import tolerances
from nnverify.tolerances import MU_BACKOFF
from nnverify.bounds.wc_problem import EXACT_MINORS_MAX_N
from nnverify.errors import CertificateRejected, InvalidInput, NotCertified
from nnverify.numbers.exact import to_float
from nnverify.loop.system import System
from nnverify.bounds.wc_problem import build_problem
from nnverify.bounds.wc_witness import in_psi_problem as _in
from nnverify.numbers.exact import to_fmpq
from nnverify.numbers.psd import is_pd_by_factor, is_pd_rational
from nnverify.bounds.wc_enum import count_bases
from nnverify.bounds.wc_local import cold_start, local_search
from nnverify.bounds.wc_witness import sqrt_up
from nnverify.bounds.wc_bnb import verify_tree
from nnverify.bounds.wc_witness import z_norm_sq_exact
from nnverify.loop.graphs import Graph, lambda2
from nnverify.bounds.wc_weighted import verify_weighted
from nnverify.bounds._determinism import single_threaded
from nnverify.bounds.wc_stages import (
    BNB_MAX_NODES,
    _check_options,
    _enumeration_stage,
    _hint_state,
    _sdp_stage,
    _Search,
    _tight_stages,
    _weighted_stage,
    _witness_stage,
)

__all__ = [
    "WorstCaseResult",
    "in_psi",
    "psi_problem",
    "psi_worst_case",
    "spectral_upper",
    "verify_worst_case",
]

Mode = Literal["auto", "fast", "sdp", "exact", "tight"]

#: Largest reduced dimension n = (N - 1) m given to the SDP in "auto" mode (twice that in "sdp"):
#: beyond it Clarabel's interior point iterations on the lifted problem get slow (seconds to
#: minutes) and the spectral bound is used instead.
SDP_MAX_N = 18

#: Largest N for the weighted spectral bound (dual of Shor with ball constraints, an
#: (N-1) x (N-1) LMI in N weights) when the SDP is not used.
WEIGHTED_MAX_N = 60


@dataclass(frozen=True)
class WorstCaseResult:
    """Certified enclosure of sup ||z|| over Psi.

    Attributes
    ----------
    lower, upper : float
        lower^2 <= ``lower_sq_exact`` and upper^2 >= ``upper_sq_exact`` (outward rounding).
    lower_sq_exact, upper_sq_exact : flint.fmpq
        ||z(witness)||^2 exactly, and the certified bound on sup ||z||^2.
    witness : ndarray (N, m)
        Float view of the rational witness state (in Psi exactly).
    witness_exact : tuple of tuples of fmpq
    upper_method : str
        "enumeration", "sdp", "sdp+bnb", "weighted" or "spectral".
    certificate : dict
        ``{"kind": ..., ...}``: the data :func:`verify_worst_case` re-checks.
    gap : float
        upper / lower (inf when lower = 0).
    nodes : int
        Branch-and-bound nodes (1 without branching).
    timings : dict
        Seconds per stage (floats only; informative, never used in a decision).
    notes : tuple of str
        Stages that failed and were skipped (solver status, certificate not verified).
    """

    lower: float
    upper: float
    lower_sq_exact: Any
    upper_sq_exact: Any
    witness: np.ndarray
    witness_exact: tuple
    upper_method: str
    certificate: dict
    gap: float
    nodes: int = 1
    timings: dict = field(default_factory=dict)
    notes: tuple = ()


def _system_parts(S) -> tuple[Any, tuple]:

    if not isinstance(S, System):
        raise InvalidInput(f"expected an nnverify.loop.system.System, got {type(S).__name__}")
    return S.graph, tuple(S.action_sets)


def psi_problem(S):
    """The reduced worst-case problem of a system (cached on the system).

    Raises
    ------
    InvalidInput
        If ``S`` is not a System or some U_i fails (A1).
    """

    cache = getattr(S, "_cache", None)
    if isinstance(cache, dict) and "nnverify.psi_problem" in cache:
        return cache["nnverify.psi_problem"]
    G, sets = _system_parts(S)
    P = build_problem(G, sets, where=getattr(S, "label", "system"))
    if isinstance(cache, dict):
        cache["nnverify.psi_problem"] = P
    return P


def in_psi(S, x: Any) -> bool:
    """Deprecated: :func:`nnverify.loop.system.in_psi` with ``closed=True, exact=True``.

    Exact test that the state ``x`` (N x m, rationals/ints or floats by their binary value)
    lies in the closed invariant set Psi: 0 in phi_i(-(L⊗I)x)_i for every agent i.

    Raises
    ------
    InvalidInput
        If ``x`` has the wrong shape or non-finite entries.
    """
    warnings.warn("nnverify.bounds.worst_case.in_psi is deprecated; use nnverify.loop.system.in_psi(S, x, "
                  "closed=True, exact=True), the same set", DeprecationWarning, stacklevel=2)
    P = psi_problem(S)
    xe = _exact_state(x, P.n_agents, P.dimension)
    return _in(P, xe)[0]


def _exact_state(x: Any, N: int, m: int) -> list[list[flint.fmpq]]:

    try:
        rows = [list(r) for r in x]
    except TypeError:
        raise InvalidInput(f"state x must be a sequence of {N} points of dimension {m}") from None
    if len(rows) != N or any(len(r) != m for r in rows):
        raise InvalidInput(f"state x must have shape ({N}, {m})")
    out = []
    for i, r in enumerate(rows):
        row = []
        for k, c in enumerate(r):
            if isinstance(c, (float, np.floating)):
                if not np.isfinite(c):
                    raise InvalidInput(f"state x[{i}][{k}] = {c!r} is not finite")
                c = float(c)
            elif isinstance(c, np.integer):
                c = int(c)
            row.append(to_fmpq(c))
        out.append(row)
    return out


def spectral_upper(problem) -> tuple[flint.fmpq, flint.fmpq]:
    """Rigorous (sum_i rho_i) / mu >= sum_i delta_i^2 / lambda_2, and the rational mu <= lambda_2.

    mu is proven <= lambda_2 by checking L + 11^T - mu I positive definite (its eigenvalues are
    N on span 1 and lambda_k - mu on 1^perp): exactly (fraction-free LU minors) for N <= 40,
    by a float Cholesky factor with a ball-arithmetic residual bound beyond
    (:func:`nnverify.numbers.psd.is_pd_by_factor`).

    Raises
    ------
    NotCertified
        If no rational mu > 0 passes the exact test (which would contradict connectedness).
    """

    hit = problem._cache.get("spectral_upper")
    if hit is not None:
        return hit
    L = problem.laplacian
    N = problem.n_agents
    lam2 = float(np.linalg.eigvalsh(L.astype(float))[1]) if N < 500 else None
    if lam2 is None:

        lam2 = lambda2(Graph(N, problem.edges))
    factors = MU_BACKOFF if N <= EXACT_MINORS_MAX_N else MU_BACKOFF[1:]
    for factor in factors:
        mu = flint.fmpq(int(lam2 * factor * (1 << 48)), 1 << 48)
        if mu <= 0 or mu >= N:
            continue
        M = [[flint.fmpq(int(L[i, j]) + 1) - (mu if i == j else 0) for j in range(N)] for i in range(N)]
        if is_pd_rational(M) if N <= EXACT_MINORS_MAX_N else is_pd_by_factor(M):
            rho = sum((c.delta_sq_upper for c in problem.cells), flint.fmpq(0))
            problem._cache["spectral_upper"] = (rho / mu, mu)
            return rho / mu, mu
    raise NotCertified("could not prove a positive lower bound on lambda_2 exactly")


@single_threaded
def psi_worst_case(
    S,
    *,
    mode: Mode = "auto",
    gap_target: float = 1.05,
    time_budget: float | None = None,
    restarts: int | None = None,
    rng: np.random.Generator | int | None = None,
    max_enumeration: int = 2000,
    max_nodes: int | None = None,
    witness_hint: Any = None,
) -> WorstCaseResult:
    """Certified enclosure of sup_{x in Psi} ||z|| for a consensus system.

    Parameters
    ----------
    S : System
    mode : {"auto", "fast", "sdp", "exact", "tight"}
        "fast": ascent (3 restarts) and the spectral bound only;
        "auto": adds exact enumeration when at most ``max_enumeration`` bases, else the SDP
        (for (N-1) m <= SDP_MAX_N) and branch-and-bound while upper/lower > ``gap_target``;
        "sdp": SDP (+ branch-and-bound), no enumeration; "exact": enumeration (raises when
        too large); "tight" (for Monte Carlo): ascent (3 restarts, seeded with ``witness_hint``),
        then each stage only while upper/lower > ``gap_target`` -- spectral bound, weighted
        bound, SDP at the root, branch-and-bound, exact enumeration (at most
        ``max_enumeration`` bases).
    gap_target : float
        Branch-and-bound stops once upper/lower <= gap_target (>= 1).
    time_budget : float, optional
        Deprecated and ignored (a DeprecationWarning): results depend on the input and the seed
        only; the branch-and-bound budget is ``max_nodes``.
    restarts : int, optional
        Ascent restarts (default 3 in "fast", 6 otherwise).
    rng : Generator, int or None
        Randomness of the restarts (default seed 0: results are reproducible).
    max_enumeration : int
        Largest number of bases "auto" enumerates.
    max_nodes : int, optional
        Branch-and-bound nodes (default :data:`BNB_MAX_NODES` of the mode: 9 in "auto" and "tight",
        33 in "sdp").
    witness_hint : array (N, m), optional
        A state believed to lie in the closed Psi (e.g. the end state of a simulation that reached
        Psi): it seeds the ascent and is certified exactly as a candidate witness.

    Returns
    -------
    WorstCaseResult

    Raises
    ------
    InvalidInput
        Bad arguments, or an action set failing (A1).
    NotCertified
        If a certificate cannot be verified (never returned unverified).
    """

    gap_target = _check_options(mode, gap_target, time_budget, restarts, max_nodes)
    gen = np.random.default_rng(0 if rng is None else rng)
    t0 = time.perf_counter()
    cold_start()  # the LP steps' warm starts begin from nothing: the result is a function of the input
    P = psi_problem(S)
    spec_sq, mu = spectral_upper(P)
    st = _Search(P=P, upper_sq=spec_sq, method="spectral", v_best=np.zeros(P.n), f_best=0.0,
                 certificate={"kind": "spectral", "mu": mu, "rho": [c.delta_sq_upper for c in P.cells]})
    st.timings["setup"] = time.perf_counter() - t0
    hint = _hint_state(P, witness_hint)
    with st.timed("ascent"):
        v_hint = P.v_from_state(hint) if hint is not None else None
        # the ascent starts only from points of P (float check); the exact witness check comes later
        feasible = v_hint is not None and bool(np.all(
            P.slack(v_hint) >= -tolerances.get("geometry_atol") * (1.0 + np.abs(P.G).max())))
        seeds = [v_hint] if feasible and v_hint is not None else None
        n_starts = restarts if restarts is not None else (3 if mode in ("fast", "tight") else 6)
        st.offer_point(*local_search(P, restarts=n_starts, rng=gen, seeds=seeds))
    if mode == "tight":
        _tight_stages(st, gap_target, int(max_nodes) if max_nodes is not None else BNB_MAX_NODES[mode],
                      max_enumeration, sdp_max_n=SDP_MAX_N, weighted_max_n=WEIGHTED_MAX_N)
    else:
        _ordered_stages(st, mode, gap_target, max_nodes, max_enumeration)
    wit = _witness_stage(st, hint)
    upper = sqrt_up(st.upper_sq)
    st.timings["total"] = time.perf_counter() - t0
    return WorstCaseResult(
        lower=wit.lower, upper=upper, lower_sq_exact=wit.z_sq, upper_sq_exact=st.upper_sq,
        witness=wit.x_float, witness_exact=tuple(tuple(r) for r in wit.x), upper_method=st.method,
        certificate=st.certificate, gap=(upper / wit.lower) if wit.lower > 0 else float("inf"),
        nodes=st.nodes, timings=st.timings, notes=tuple(st.notes))


def _ordered_stages(st: _Search, mode: str, gap_target: float, max_nodes: int | None, max_enumeration: int) -> None:
    """Modes "auto", "sdp", "exact": enumeration when affordable (auto) or asked (exact), else the SDP."""
    P = st.P
    use_enum = mode == "exact" or (mode == "auto" and P.arithmetic == "rational"
                                   and count_bases(P) <= max_enumeration)
    if use_enum:
        _enumeration_stage(st, mode, max_enumeration)
    elif (mode == "auto" and P.n <= SDP_MAX_N) or (mode == "sdp" and P.n <= 2 * SDP_MAX_N):
        _sdp_stage(st, gap_target, int(max_nodes) if max_nodes is not None else BNB_MAX_NODES[mode])
    if mode in ("auto", "sdp") and st.method == "spectral" and P.n_agents <= WEIGHTED_MAX_N:
        _weighted_stage(st)


def verify_worst_case(S, result: WorstCaseResult) -> flint.fmpq:
    """Independently re-check a :class:`WorstCaseResult`; returns the certified bound on sup ||z||^2.

    Re-checks that the witness lies in Psi and has ||z||^2 = ``lower_sq_exact`` exactly, and
    re-verifies the upper certificate from the system's own data: the spectral bound (exact PD
    test), the SDP / branch-and-bound tree (exact residual PSD checks, region covering), or the
    enumeration (an independent brute force over every basis, :func:`_brute_force_vertex_max`).

    Raises
    ------
    NotCertified
        If any check fails.
    """

    if not isinstance(result, WorstCaseResult):
        raise InvalidInput(f"expected a WorstCaseResult, got {type(result).__name__}")
    P = psi_problem(S)
    x = [list(r) for r in result.witness_exact]
    ok, bad = _in(P, x)
    if not ok:
        raise NotCertified(f"witness is not in Psi (agents {bad})")
    if z_norm_sq_exact(P, x) != result.lower_sq_exact:
        raise NotCertified("witness value does not match lower_sq_exact")
    cert = result.certificate
    kind = cert.get("kind")
    if kind == "spectral":
        mu = cert["mu"]
        N = P.n_agents
        L = P.laplacian
        M = [[flint.fmpq(int(L[i, j]) + 1) - (mu if i == j else 0) for j in range(N)] for i in range(N)]
        if not (0 < mu < N) or not (is_pd_rational(M) if N <= EXACT_MINORS_MAX_N else is_pd_by_factor(M)):
            raise NotCertified("spectral certificate: mu is not proven <= lambda_2")
        bound = sum((c.delta_sq_upper for c in P.cells), flint.fmpq(0)) / mu
    elif kind == "sdp":
        bound = verify_tree(P, cert["tree"])
    elif kind == "weighted":

        bound = verify_weighted(P, list(cert["nu"]))
    elif kind == "enumeration":
        bound = _brute_force_vertex_max(S, P)
    else:
        raise NotCertified(f"unknown certificate kind {kind!r}")
    if bound != result.upper_sq_exact:
        raise NotCertified("certificate proves a different bound than upper_sq_exact")
    if result.lower_sq_exact > bound:
        raise CertificateRejected("witness exceeds the certified upper bound")
    return bound


def _brute_force_vertex_max(S, P, *, max_subsets: int = 300_000) -> flint.fmpq:
    """max ||z||^2 over Psi by brute force, written independently of ``wc_enum``.

    Rebuilds the reduced problem from the graph and the cells' exact H-representations
    (w_i = v_i for i < N, w_N = -sum_i v_i, constraints <a, w_i> <= b), solves EVERY subset of n
    constraint rows exactly (no per-agent decomposition, no float pre-filter), keeps the exactly
    feasible unique solutions (the vertices) and returns the largest v^T (Lhat^{-1} ⊗ I) v, with
    Lhat the grounded Laplacian inverted exactly.
    """
    import itertools
    from math import comb

    N, m = P.n_agents, P.dimension
    n = (N - 1) * m
    L = [[int(v) for v in row] for row in np.asarray(P.laplacian)]
    Lhat_inv = flint.fmpq_mat([[L[i][j] for j in range(N - 1)] for i in range(N - 1)]).inv()
    rows: list[tuple[list[flint.fmpq], flint.fmpq]] = []
    for i, c in enumerate(P.cells):
        for a, b in zip(c.A_exact, c.b_exact):
            coef = [flint.fmpq(0)] * n
            for k in range(N - 1):
                if i == N - 1 or k == i:
                    for d in range(m):
                        coef[k * m + d] = flint.fmpq(a[d]) * (-1 if i == N - 1 else 1)
            rows.append((coef, flint.fmpq(b)))
    if comb(len(rows), n) > max_subsets:
        raise NotCertified(f"enumeration certificate: {comb(len(rows), n)} bases exceed the independent checker's limit")
    best = flint.fmpq(0)
    for sub in itertools.combinations(range(len(rows)), n):
        M = flint.fmpq_mat([rows[r][0] for r in sub])
        if M.rank() < n:
            continue
        v = M.solve(flint.fmpq_mat([[rows[r][1]] for r in sub]))
        vv = [v[k, 0] for k in range(n)]
        if any(sum((cf * x for cf, x in zip(coef, vv) if cf != 0), flint.fmpq(0)) > b for coef, b in rows):
            continue
        val = flint.fmpq(0)
        for a_ in range(N - 1):
            for b_ in range(N - 1):
                q = Lhat_inv[a_, b_]
                if q != 0:
                    val += q * sum((vv[a_ * m + d] * vv[b_ * m + d] for d in range(m)), flint.fmpq(0))
        best = max(best, val)
    return best


def _fmt_exact(q: flint.fmpq) -> str:
    return f"{int(q.p)}/{int(q.q)}" if q.q != 1 else str(int(q.p))


def witness_json(result: WorstCaseResult) -> dict[str, Any]:
    """Plain-JSON view of the witness (floats and exact 'p/q' strings)."""
    return {"x": result.witness.tolist(), "x_exact": [[_fmt_exact(c) for c in r] for r in result.witness_exact],
            "z_norm_sq_exact": _fmt_exact(result.lower_sq_exact), "z_norm": to_float(result.lower_sq_exact) ** 0.5}
