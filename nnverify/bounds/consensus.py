"""Steady-state bounds of nearest-neighbor consensus (Proposition 1) with certified enclosures.

For a system S (graph G, action sets U_i satisfying (A1), delta_i of (eq:defCv)):

* ``paper_bound`` = sum_i delta_i, exactly as Proposition 1 states it;
* ``corrected_bound`` = sqrt(sum_i delta_i^2 / lambda_2), proven in :mod:`proofs.prop1`
  (y = (L⊗I)x lies in Im(L⊗I) = 1^perp so ||z||^2 = y^T (L^+⊗I) y <= ||y||^2 / lambda_2,
  and ||y_i|| <= delta_i on Psi); it is reported outward-rounded from a rational
  mu <= lambda_2 and rho_i >= delta_i^2 proven exactly;
* ``worst_case`` = certified {lower, upper} of sup ||z|| over Psi (:mod:`nnverify.bounds.worst_case`);
* ``paper_bound_holds``: False if lower > paper_bound, True if upper <= paper_bound, else None,
  each comparison decided rigorously (ball arithmetic, exact when the balls touch).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify import __version__
from nnverify.bounds._determinism import single_threaded
from nnverify.bounds.large_n import large_n_applies, large_n_worst_case
from nnverify.bounds.large_n_lp import build_sparse_psi
from nnverify.bounds.sampled import consensus_sampled_bound
from nnverify.bounds.wc_certificate import EXACT_MAX_N
from nnverify.bounds.wc_witness import sqrt_up
from nnverify.bounds.worst_case import (
    psi_problem,
    psi_worst_case,
    spectral_upper,
    witness_json,
)
from nnverify.errors import NotCertified, Undecided
from nnverify.loop.graphs import lambda2
from nnverify.numbers.sign import ball, exact_sign

__all__ = ["BoundReport", "consensus_bounds", "corrected_bound", "paper_bound"]


@dataclass(frozen=True)
class BoundReport:
    """Every key of SPEC ``bound`` (see :meth:`as_json`), plus certificates and timings.

    Attributes
    ----------
    problem : str
        "consensus" (or "formation" for :func:`nnverify.bounds.formation.formation_bounds`).
    agents, edges, dimension : int
        N, M, m.
    lambda2 : float
        Algebraic connectivity of L = B B^T.
    delta_i : list of float
        delta_i of (eq:defCv) per agent.
    paper_bound : float
        The bound exactly as the paper's proposition states it.
    corrected_bound : float or None
        A proven bound (None with ``corrected_reason`` where none applies).
    worst_case : dict
        {"lower": a, "upper": b} (``upper`` None with "reason" only where no bound applies).
    witness : list or None
        State x (N points) attaining ``lower``.
    paper_bound_holds : bool or None
    extra : dict
        Additional keys merged into the JSON (version, exact values, certificate, timings).
    result : object
        The underlying :class:`nnverify.bounds.worst_case.WorstCaseResult` (or formation analogue).
    """

    problem: str
    agents: int
    edges: int
    dimension: int
    lambda2: float
    delta_i: list
    paper_bound: float
    corrected_bound: float | None
    worst_case: dict
    witness: list | None
    paper_bound_holds: bool | None
    corrected_reason: str | None = None
    extra: dict = field(default_factory=dict)
    result: Any = None

    def as_json(self) -> dict[str, Any]:
        """The SPEC ``bound`` object (required keys first, then the extra keys)."""

        out: dict[str, Any] = {
            "problem": self.problem,
            "agents": self.agents,
            "edges": self.edges,
            "dimension": self.dimension,
            "lambda2": self.lambda2,
            "delta_i": list(self.delta_i),
            "paper_bound": self.paper_bound,
            "corrected_bound": self.corrected_bound,
            "worst_case": dict(self.worst_case),
            "witness": self.witness,
            "paper_bound_holds": self.paper_bound_holds,
        }
        if self.corrected_bound is None:
            out["corrected_reason"] = self.corrected_reason or "no proven bound applies"
        out["version"] = __version__
        for k, v in self.extra.items():
            out.setdefault(k, v)
        return out


def _arb_sqrt_of(q) -> flint.arb:
    if isinstance(q, flint.fmpq):
        return (flint.arb(q.p) / flint.arb(q.q)).sqrt()

    # radius relative to the value: 80 significant digits are accurate to 10^-70 |q|, not 10^-70
    return ball(q, 300).sqrt()


def compare_sqrt_with_sum(a_sq, d_sq: list) -> int | None:
    """Sign of sqrt(a_sq) - sum_i sqrt(d_sq[i]), decided rigorously.

    Uses 300-bit ball arithmetic; when the balls overlap, decides equality exactly with sympy.
    Returns -1, 0 or 1 (None only if even sympy cannot decide).
    """
    prev = flint.ctx.prec
    flint.ctx.prec = 300
    try:
        diff = _arb_sqrt_of(a_sq) - sum((_arb_sqrt_of(d) for d in d_sq), flint.arb(0))
        if diff > 0:
            return 1
        if diff < 0:
            return -1
    finally:
        flint.ctx.prec = prev
    import sympy as sp

    def s(q):
        return sp.Rational(int(q.p), int(q.q)) if isinstance(q, flint.fmpq) else sp.sympify(q)

    expr = sp.sqrt(s(a_sq)) - sum(sp.sqrt(s(d)) for d in d_sq)
    try:  # the balls overlap: decide exactly in the number field of the data (0 included)
        return exact_sign(expr)
    except Undecided:
        return None  # undecided: never a numerical cutoff


def compare_with_paper(a_sq, cells) -> int | None:
    """Sign of sqrt(a_sq) - sum_i delta_i, from exact delta_i^2 or from proven enclosures.

    Cells enclosed in ball arithmetic (``delta_sq_exact`` None) give
    sum_i sqrt(lo_i) <= sum_i delta_i <= sum_i sqrt(hi_i); the sign is returned when the
    enclosure decides it, else None (then ``paper_bound_holds`` stays undecided).
    """
    if all(c.delta_sq_exact is not None for c in cells):
        return compare_sqrt_with_sum(a_sq, [c.delta_sq_exact for c in cells])
    with flint.ctx.workprec(300):
        a = _arb_sqrt_of(a_sq)
        lo = sum((_arb_sqrt_of(c.delta_sq_lower if c.delta_sq_exact is None else c.delta_sq_exact) for c in cells),
                 flint.arb(0))
        hi = sum((_arb_sqrt_of(c.delta_sq_upper if c.delta_sq_exact is None else c.delta_sq_exact) for c in cells),
                 flint.arb(0))
        if a - hi > 0:
            return 1
        if a - lo < 0:
            return -1
    return None


def paper_bound(S) -> float:
    """Proposition 1's bound delta = sum_i delta_i (float).

    Raises
    ------
    InvalidInput
        If ``S`` is not a System or some U_i fails (A1).
    """

    return float(sum(c.delta for c in psi_problem(S).cells))


def corrected_bound(S) -> float:
    """The proven bound sqrt(sum_i delta_i^2 / lambda_2) on ||z|| over Psi, rounded outward.

    The value is sqrt(sum_i rho_i / mu) rounded up, with rational rho_i >= delta_i^2 and
    0 < mu <= lambda_2 proven exactly (:func:`nnverify.bounds.worst_case.spectral_upper`); it exceeds
    the exact formula by a relative 1e-9 at most (1e-6 for N > 40, where mu <= lambda_2 is
    proven by a factorisation with a ball-arithmetic residual bound instead of exact minors). Proof: :mod:`proofs.prop1`
    (obligation ``prop1.corrected``).

    Raises
    ------
    InvalidInput
        If ``S`` is not a System or some U_i fails (A1).
    """

    q, _ = spectral_upper(psi_problem(S))
    return sqrt_up(q)


@single_threaded
def consensus_bounds(S, *, mode: str = "auto", gap_target: float = 1.05, time_budget: float | None = None,
                     rng: np.random.Generator | int | None = None, max_nodes: int | None = None,
                     period: float | None = None, witness_hint: Any = None) -> BoundReport:
    """Paper, corrected and certified worst-case bounds of the consensus error ||z|| over Psi.

    Parameters
    ----------
    S : System
    mode : {"auto", "fast", "sdp", "exact", "tight"}
        Worst-case engine mode (:func:`nnverify.bounds.worst_case.psi_worst_case`); "fast" (ascent +
        spectral bound, ~10 ms for N <= 7); "tight" (the cheapest stages that certify
        upper/lower <= ``gap_target``, ~30 ms for N <= 7) is meant for Monte Carlo over many systems.
    gap_target, time_budget, rng, max_nodes
        Passed to :func:`nnverify.bounds.worst_case.psi_worst_case` (``time_budget`` is deprecated
        and ignored: results depend on the input and the seed only).
    witness_hint : array (N, m), optional
        A state believed to lie in Psi (a simulation's end state), tried as a witness.
        In "auto" mode above :data:`nnverify.bounds.large_n.LARGE_N_MIN_AGENTS` agents (rational
        sets, no ``period``) the worst case comes from the sparse modal certificate of
        :mod:`nnverify.bounds.large_n` instead (``gap_target``, ``rng``, ``max_nodes`` apply to the
        dense engine only); if it is not certified, the dense engine runs, with a note.
    period : float, optional
        Sampling period h > 0: adds ``sampled_data`` (a proven bound on limsup ||z(t)|| of the
        zero-order-hold loop, :func:`nnverify.bounds.sampled.consensus_sampled_bound`).

    Returns
    -------
    BoundReport

    Raises
    ------
    InvalidInput
        If ``S`` is not a System, or some U_i fails (A1).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> from nnverify.loop.system import make_system
    >>> S = make_system(path_graph(2), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    >>> r = consensus_bounds(S)
    >>> r.paper_bound_holds, round(r.worst_case["lower"], 6), round(r.worst_case["upper"], 6)
    (True, 0.707107, 0.707107)
    """

    t0 = time.perf_counter()
    large, large_note = _try_large_n(S, mode, period, witness_hint, t0)
    if large is not None:
        return large
    P = psi_problem(S)
    wc = psi_worst_case(S, mode=mode, gap_target=gap_target, time_budget=time_budget, rng=rng, max_nodes=max_nodes,
                        witness_hint=witness_hint)
    cmp_low = compare_with_paper(wc.lower_sq_exact, P.cells)
    cmp_up = compare_with_paper(wc.upper_sq_exact, P.cells)
    if cmp_low == 1:
        holds: bool | None = False
    elif cmp_up is not None and cmp_up <= 0:
        holds = True
    else:
        holds = None
    corr = corrected_bound(S)
    delta_f = [float(c.delta) for c in P.cells]
    lam2 = float(lambda2(S.graph))
    paper = float(sum(delta_f))
    mu_note = wc.certificate.get("mu") if wc.certificate.get("kind") == "spectral" else None
    extra = {
        "version": __version__,
        "delta_i_exact": [None if c.delta_sq_exact is None else _sqrt_str(c.delta_sq_exact) for c in P.cells],
        "paper_bound_exact": (None if any(c.delta_sq_exact is None for c in P.cells)
                              else " + ".join(_sqrt_str(c.delta_sq_exact) for c in P.cells)),
        "corrected_bound_formula": float(np.sqrt(sum(d * d for d in delta_f) / lam2)),
        "worst_case_method": wc.upper_method,
        "worst_case_gap": wc.gap,
        "worst_case_exact": {"lower_sq": _q(wc.lower_sq_exact), "upper_sq": _q(wc.upper_sq_exact)},
        "witness_exact": witness_json(wc)["x_exact"],
        "invariant_set": "closed Psi = {x : 0 in phi_i(-(L x)_i) for all i}",
        "certificate": {"kind": wc.certificate.get("kind"), "nodes": wc.nodes,
                        "verified": _verified_how(P, wc.certificate.get("kind")),
                        **({"mu": _q(mu_note)} if mu_note is not None else {})},
        "mode": mode,
    }
    if wc.notes or large_note:
        extra["worst_case_notes"] = list(wc.notes) + ([large_note] if large_note else [])
    if period is not None:
        extra["sampled_data"] = consensus_sampled_bound(S, period, continuous_upper_sq=wc.upper_sq_exact).as_json()
    extra["timings"] = dict(wc.timings) | {"total": time.perf_counter() - t0}
    return BoundReport(
        problem="consensus",
        agents=P.n_agents,
        edges=len(P.edges),
        dimension=P.dimension,
        lambda2=lam2,
        delta_i=delta_f,
        paper_bound=paper,
        corrected_bound=corr,
        worst_case={"lower": wc.lower, "upper": wc.upper},
        witness=wc.witness.tolist(),
        paper_bound_holds=holds,
        extra=extra,
        result=wc,
    )


# --- large N (nnverify.bounds.large_n), used in "auto" mode above LARGE_N_MIN_AGENTS agents ---------


def _try_large_n(S, mode: str, period, witness_hint, t0: float) -> tuple[BoundReport | None, str | None]:
    """The large-N report when it applies and is certified; else (None, note or None)."""
    if mode != "auto" or period is not None or not large_n_applies(S):
        return None, None
    try:
        return _large_n_report(S, large_n_worst_case(S, witness_hint=witness_hint), t0), None
    except NotCertified as exc:  # reported, then the dense engine's fallback
        return None, f"large-N engine not certified: {exc}"


def _large_n_report(S, r, t0: float) -> BoundReport:
    """The BoundReport of a :class:`nnverify.bounds.large_n.LargeNResult` (modal certificate)."""
    D = build_sparse_psi(S)
    cells = [D.cells[t] for t in D.cell_of]
    cmp_low = compare_with_paper(r.lower_sq_exact, cells)
    cmp_up = compare_with_paper(r.upper_sq_exact, cells)
    holds = False if cmp_low == 1 else (True if cmp_up is not None and cmp_up <= 0 else None)
    delta_f = [float(c.delta) for c in cells]
    extra = {
        "version": __version__,
        "delta_i_exact": [None if c.delta_sq_exact is None else _sqrt_str(c.delta_sq_exact) for c in cells],
        "paper_bound_exact": (None if any(c.delta_sq_exact is None for c in cells)
                              else " + ".join(_sqrt_str(c.delta_sq_exact) for c in cells)),
        "corrected_bound_formula": float(np.sqrt(sum(d * d for d in delta_f) / r.lambda2)),
        "worst_case_method": f"modal (K = {r.modes})",
        "worst_case_gap": r.gap,
        "worst_case_exact": {"lower_sq": _q(r.lower_sq_exact), "upper_sq": _q(r.upper_sq_exact)},
        "witness_exact": witness_json(r)["x_exact"],
        "invariant_set": "closed Psi = {x : 0 in phi_i(-(L x)_i) for all i}",
        "certificate": {"kind": "modal", "nodes": r.nodes, "leaves": r.leaves, "lp_solves": r.lp_solves,
                        "verified": "exact rationals (banded fraction-free elimination, weak LP duality)"},
        "mode": "auto",
        "timings": dict(r.timings) | {"total": time.perf_counter() - t0},
    }
    return BoundReport(problem="consensus", agents=D.n_agents, edges=len(D.edges), dimension=D.dimension,
                       lambda2=r.lambda2, delta_i=delta_f, paper_bound=float(sum(delta_f)),
                       corrected_bound=sqrt_up(r.corrected_sq_exact), worst_case={"lower": r.lower, "upper": r.upper},
                       witness=r.witness.tolist(), paper_bound_holds=holds, extra=extra, result=r)


def _verified_how(P, kind) -> str:

    if kind in ("spectral", "enumeration"):
        return "exact rationals"
    if P.arithmetic == "rational" and P.n <= EXACT_MAX_N:
        return "exact rationals (LDL^T of the residual)"
    return "256-bit ball arithmetic (LDL^T of the residual, every pivot proven > 0)"


def _sqrt_str(d2) -> str:
    """sqrt(delta_i^2) as a sympy-parsable string, without sympy for rationals."""
    if isinstance(d2, flint.fmpq):
        p, q = int(d2.p), int(d2.q)
        rp, rq = _isqrt_exact(p), _isqrt_exact(q)
        if rp is not None and rq is not None:
            return f"{rp}/{rq}" if rq != 1 else str(rp)
        return f"sqrt({p}/{q})" if q != 1 else f"sqrt({p})"
    import sympy as sp

    return str(sp.sqrt(d2))


def _isqrt_exact(k: int) -> int | None:
    import math

    r = math.isqrt(k)
    return r if r * r == k else None


def _q(q) -> str:
    return f"{int(q.p)}/{int(q.q)}" if q.q != 1 else str(int(q.p))
