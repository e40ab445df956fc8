"""Bounds on the formation error of the nearest-neighbor formation law (Proposition 2).

Closed loop (eq:cl_z_nnc): x' = Phi(-(B ⊗ I_m) D_z e), e_k = ||z_k||^2 - d_k^2. With
r = ||e(x0)|| (or a given initial error) the error stays in {||e|| <= r} (J = ||e||^2/4 is
non-increasing along Krasovskii solutions, ``proofs/prop2_steps.py``: ``prop2.sublevel``), and the
steady states lie in Psi = {x : -(b_i ⊗ I) D_z e in int V_{U_i}(0) for all i}.

:func:`formation_bounds` reports, for one system (SPEC ``bound``):

* ``paper_bound`` = delta / c_2 as the proof of Proposition 2 states it (delta = sum_i delta_i,
  c_1 = min_k d_k^2, c_2 = sqrt(sum_k (d_k^2 - c_1))), null when c_2 = 0 or r >= c_1;
* ``corrected_bound``: a bound proven in ``proofs/prop2_corrected.py`` — the tree bound
  sqrt(sum delta_i^2 / (lambda_2 (c_1 - r))) or, for minimally rigid frameworks, the certified
  singular-value bound sqrt(sum delta_i^2) / s_lo (see :mod:`nnverify.bounds.formation_cert`);
  null with ``corrected_reason`` otherwise (e.g. over-braced graphs, whose self-stresses give
  equilibria e = t w(x) in Psi whatever the action sets);
* ``worst_case`` = {lower, upper} for sup ||e|| over Psi ∩ {||e|| <= r} (intersected with the
  certified neighbourhood of the realisation p~ of d when the rigid bound is used): ``lower`` from
  an optimised equilibrium re-checked exactly (``witness``), ``upper`` = min(r, refined corrected
  bound).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any, Literal

import flint
import numpy as np

from nnverify.tolerances import BOUND_MARGIN_RTOL, INSIDE_SHRINK, WITNESS_MARGIN
from nnverify.bounds.consensus import BoundReport
from nnverify.errors import InvalidInput
from nnverify.loop.system import System
import nnverify.bounds.formation_exact as X
from nnverify.numbers.exact import parse_coordinate
import nnverify.bounds.formation_cert as fb_cert
import nnverify.bounds.formation_geom as fb_geom
import nnverify.bounds.formation_witness as fb_witness
from nnverify.bounds.formation_geom import FormationData
from nnverify.bounds.wc_cells import cell_data
from nnverify.loop.graphs import lambda2 as graph_lambda2
from nnverify.bounds.formation_geom import gauss_newton_realisation
from nnverify.bounds._determinism import single_threaded
from nnverify.bounds.sampled import formation_sampled_bound
from nnverify.tolerances import OUTWARD_ROUND_RTOL
from nnverify.bounds.formation_large_n import SPARSE_RIGID_MIN_AGENTS, rigid_certificate_sparse

__all__ = ["FormationBoundReport", "formation_bounds"]

Effort = Literal["fast", "full"]
_EFFORT = {"fast": {"samples": 400, "lp": 0, "starts": 1, "rays": False, "maxiter": 25, "stages": (1.0,)},
           "full": {"samples": 8000, "lp": 24, "starts": 2, "rays": True, "maxiter": 100, "stages": (0.1, 1.0)}}


@dataclass(frozen=True)
class FormationBoundReport(BoundReport):
    """Result of :func:`formation_bounds`: bounds-A's :class:`BoundReport` plus formation data.

    ``as_json()`` gives the SPEC ``bound`` object (``problem = "formation"``) followed by the
    extra keys below and ``extra``.

    Attributes
    ----------
    initial_error : float
        r (rounded up): ||e(x0)|| or the given initial error.
    c1, c2 : float
        c_1 = min_k d_k^2 and c_2 = sqrt(sum_k (d_k^2 - c_1)) of the proof of Proposition 2.
    paper_reason : str or None
        Why ``paper_bound`` (delta / c_2) is null: c_2 = 0, or r >= c_1.
    certificate : object or None
        :class:`~nnverify.bounds.formation_cert.TreeCertificate` or ``RigidCertificate`` behind
        ``corrected_bound``.
    witness_exact : tuple or None
        The witness state exactly (flat, fmpq).

    Notes
    -----
    Inherited: ``agents, edges, dimension, lambda2, delta_i, paper_bound, corrected_bound,
    worst_case`` ({"lower", "upper"}), ``witness`` (N points, exactly verified in Psi),
    ``paper_bound_holds`` (False if lower > paper_bound, decided rigorously; True if
    upper <= paper_bound), ``corrected_reason``, ``extra`` (timings, the set, effort).
    """

    initial_error: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    paper_reason: str | None = None
    certificate: Any = None
    witness_exact: tuple | None = None

    @property
    def lower(self) -> float | None:
        """Exactly verified lower end of the worst-case enclosure."""
        return self.worst_case.get("lower")

    @property
    def upper(self) -> float | None:
        """Proven upper end of the worst-case enclosure."""
        return self.worst_case.get("upper")

    @property
    def gap(self) -> float | None:
        """upper / lower (None when lower is 0 or missing)."""
        if self.lower is None or self.upper is None or self.lower <= 0:
            return None
        return self.upper / self.lower

    def as_json(self) -> dict[str, Any]:
        """SPEC ``bound`` keys, then paper_reason, initial_error, c1, c2, gap and ``extra``."""
        base = super().as_json()
        head = {k: base.pop(k) for k in list(base) if k in _SPEC_ORDER}
        out = {k: head[k] for k in _SPEC_ORDER if k in head}
        if self.paper_bound is None:
            out["paper_reason"] = self.paper_reason
        out.update({"initial_error": self.initial_error, "c1": self.c1, "c2": self.c2, "gap": self.gap})
        out.update(base)
        return out


_SPEC_ORDER = ("problem", "agents", "edges", "dimension", "lambda2", "delta_i", "paper_bound", "corrected_bound",
               "corrected_reason", "worst_case", "witness", "paper_bound_holds", "version")


def _check_system(S: Any):

    if not isinstance(S, System):
        raise InvalidInput(f"formation_bounds: expected an nnverify System, got {type(S).__name__}")
    if S.distances is None:
        raise InvalidInput(f"{S.label}: formation_bounds needs desired distances ('distances', one d_k per edge)")
    return S


def _initial_error_sq(S: Any, initial_error: Any) -> tuple[Any, list[Any] | None]:
    """r^2 exactly and the exact flat x0 (or None)."""

    x0_exact = None
    if S.x0 is not None:
        rows = S.x0_exact if S.x0_exact is not None else S.x0.tolist()
        x0_exact = [X.exact_num(parse_coordinate(c, where=f"{S.label}: x0") if not isinstance(c, float)
                                else X.fmpq_from_float(c)) for row in rows for c in row]
    if initial_error is not None:
        numeric = (int, float, str, flint.fmpq, np.floating, np.integer)
        if isinstance(initial_error, bool) or not (isinstance(initial_error, numeric)
                                                   or hasattr(initial_error, "is_Number")):
            raise InvalidInput(f"formation_bounds: initial_error must be a number, got {type(initial_error).__name__}")
        if isinstance(initial_error, np.floating):
            v: Any = float(initial_error)
        elif isinstance(initial_error, np.integer):
            v = int(initial_error)
        else:
            v = initial_error
        r = X.exact_num(parse_coordinate(v, where="formation_bounds: initial_error"))
        if X.sign(r) < 0:
            raise InvalidInput(f"formation_bounds: initial_error must be >= 0, got {initial_error!r}")
        r_sq = X.mul(r, r)
        return r_sq, x0_exact
    if x0_exact is None:
        raise InvalidInput(f"{S.label}: formation_bounds needs an initial state x0 in the system or initial_error=r")
    d2 = [X.exact_num(v) for v in S.distances_squared_exact]
    e, _, _ = X.error_and_force(S.n_agents, S.dimension, S.graph.edges, d2, x0_exact)
    return X.sq_norm(e), x0_exact


def _float_up_sqrt(q: Any) -> float:

    with flint.ctx.workprec(128):
        return X.float_up(X.arb_of(q).sqrt())


@single_threaded
def formation_bounds(S: Any, initial_error: Any = None, *, effort: Effort = "full",
                     rng: np.random.Generator | int | None = 0, period: float | None = None,
                     witness_hint: Any = None) -> FormationBoundReport:
    """Bound the steady-state formation error ||e|| of Proposition 2 for the system ``S``.

    Parameters
    ----------
    S : System
        A formation system (distances d_k given); its ``x0`` defines r = ||e(x0)||.
    initial_error : number, optional
        r, the initial error norm (exact decimal semantics for strings; a float is taken as its
        binary value); overrides ``x0`` for r.
    effort : {"fast", "full"}, keyword-only
        Number of optimisation starts for the witness (fast: 2 starts, meant for Monte Carlo).
    rng : Generator, int or None, keyword-only
        Seed of the start points (default 0: deterministic).
    witness_hint : array (N, m), optional, keyword-only
        A state believed to lie in Psi within the sublevel set (a simulation's end state), tried
        as a witness candidate (the exact check decides).
    period : float, optional, keyword-only
        Sampling period h > 0: adds ``sampled_data`` (a proven bound on limsup ||e(t)|| of the
        zero-order-hold loop, :func:`nnverify.bounds.sampled.formation_sampled_bound`).

    Returns
    -------
    FormationBoundReport

    Raises
    ------
    InvalidInput
        Not a formation system, no x0 and no initial_error, a negative initial error, an action
        set violating (A1).
    NotCertified
        If a certificate fails its independent re-check (a bug, never silently ignored).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> from nnverify.loop.system import make_system
    >>> U = [[0, 0], ["1/10", 0], ["-1/10", 0], [0, "1/10"], [0, "-1/10"]]
    >>> S = make_system(path_graph(3), U, distances=[1, 1], x0=[[0, 0], ["11/10", 0], ["21/10", 0]])
    >>> rep = formation_bounds(S, effort="fast")
    >>> rep.lower <= rep.upper <= rep.initial_error
    True
    """

    t_start = time.perf_counter()
    S = _check_system(S)
    if effort not in _EFFORT:
        raise InvalidInput(f"formation_bounds: effort must be 'fast' or 'full', got {effort!r}")
    try:
        gen = np.random.default_rng(rng)
    except (TypeError, ValueError):
        raise InvalidInput(f"formation_bounds: rng must be a numpy Generator, an int seed or None, got {rng!r}") from None
    n, m, M = S.n_agents, S.dimension, S.n_edges
    cells = [cell_data(U, where=f"{S.label}: action set of agent {i}") for i, U in enumerate(S.action_sets)]
    d2 = [X.exact_num(v) for v in S.distances_squared_exact]
    F = FormationData(n=n, m=m, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                      B=np.asarray(S.incidence, dtype=float), d2=np.asarray(S.distances, dtype=float) ** 2)
    r_sq, x0_exact = _initial_error_sq(S, initial_error)
    r_up = _float_up_sqrt(r_sq)
    r_float = float(np.sqrt(float(X.arb_of(r_sq).mid())))
    lam2 = float(graph_lambda2(S.graph))
    deltas = tuple(float(c.delta) for c in cells)
    delta_sq_sum = sum((c.delta_sq_upper for c in cells), flint.fmpq(0))
    timings: dict[str, float] = {}

    paper = _paper_bound(d2, r_sq, r_float, deltas)
    c1, c2, delta, paper_bound, paper_reason = paper.c1, paper.c2, paper.delta, paper.bound, paper.reason
    t0 = time.perf_counter()
    cor = _corrected_bound(S, F, lam2, paper.c1_exact, r_sq, delta_sq_sum, d2, x0_exact)
    corrected, corrected_reason, refined, cert, set_desc = (cor.bound, cor.reason, cor.refined, cor.certificate,
                                                             cor.set_desc)
    timings["corrected"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    wit = _witness(S, F, cells, d2, r_sq, r_float, effort, gen, cor, x0_exact, witness_hint)
    timings["witness"] = time.perf_counter() - t0

    lower = wit.lower if wit is not None else None
    upper = r_up if refined is None else min(r_up, refined)
    holds = None
    if paper_bound is not None:
        if wit is not None and _exceeds_paper(wit.e_sq, paper.c2_sq_exact, cells):
            holds = False
        elif upper <= paper_bound * (1 - BOUND_MARGIN_RTOL):
            holds = True
    sampled = None
    if period is not None:
        sampled = formation_sampled_bound(S, period, r_upper=r_up, d2_max_upper=float(np.max(F.d2)) * (1 + OUTWARD_ROUND_RTOL),
                                          continuous_upper=upper).as_json()
    timings["total"] = time.perf_counter() - t_start
    extra = _report_extra(effort, set_desc, delta, cert, refined, r_up, timings, wit, sampled)
    return FormationBoundReport(
        problem="formation", agents=n, edges=M, dimension=m, lambda2=lam2, delta_i=list(deltas),
        paper_bound=paper_bound, corrected_bound=corrected, worst_case={"lower": lower, "upper": upper},
        witness=None if wit is None else wit.x.tolist(), paper_bound_holds=holds,
        corrected_reason=None if corrected is not None else corrected_reason, extra=extra,
        initial_error=r_up, c1=c1, c2=c2, paper_reason=paper_reason, certificate=cert,
        witness_exact=None if wit is None else wit.x_exact)



@dataclass(frozen=True)
class _PaperBound:
    """delta / c_2 of Proposition 2 with c_1, c_2 (float and exact), or the reason it does not apply."""

    bound: float | None
    reason: str | None
    c1_exact: Any
    c2_sq_exact: Any
    c1: float
    c2: float
    delta: float


def _paper_bound(d2: list[Any], r_sq: Any, r_float: float, deltas: tuple[float, ...]) -> _PaperBound:
    c1_exact = d2[0]
    for v in d2[1:]:
        if X.diff_sign(v, c1_exact) < 0:
            c1_exact = v
    c2_sq_exact = flint.fmpq(0)
    for v in d2:
        c2_sq_exact = X.add(c2_sq_exact, X.sub(v, c1_exact))
    c1 = float(X.arb_of(c1_exact).mid())
    c2 = float(np.sqrt(max(float(X.arb_of(c2_sq_exact).mid()), 0.0)))
    delta = float(sum(deltas))
    paper_bound, paper_reason = None, None
    r_lt_c1 = X.diff_sign(X.mul(c1_exact, c1_exact), r_sq) > 0
    if X.sign(c2_sq_exact) == 0:
        paper_reason = "c_2 = 0 (all desired distances d_k are equal): delta/c_2 is undefined"
    elif not r_lt_c1:
        paper_reason = f"the initial error r = {r_float:.6g} is not < c_1 = {c1:.6g}: Proposition 2 does not apply"
    else:
        paper_bound = delta / c2
    return _PaperBound(paper_bound, paper_reason, c1_exact, c2_sq_exact, c1, c2, delta)


@dataclass(frozen=True)
class _Corrected:
    """The corrected bound (tree or rigid certificate), or the reason there is none; and the
    anchor p~ of a rigid certificate, which the witness search must stay near."""

    bound: float | None = None
    reason: str | None = None
    refined: float | None = None
    certificate: Any = None
    set_desc: str = "Psi ∩ {||e|| <= r}"
    anchor_q: Any = None
    anchor_f: np.ndarray | None = None
    anchor_radius: float | None = None


def _corrected_bound(S: Any, F: FormationData, lam2: float, c1_exact: Any, r_sq: Any, delta_sq_sum: Any,
                     d2: list[Any], x0_exact: Any) -> _Corrected:
    n, m, M = S.n_agents, S.dimension, S.n_edges
    if M == n - 1:
        cert, reason = fb_cert.tree_certificate(F, lam2, c1_exact, r_sq, delta_sq_sum)
        if cert is None:
            return _Corrected(reason=reason)
        return _Corrected(bound=cert.bound, reason=reason, refined=cert.refined, certificate=cert)
    if S.x0 is None:
        reason = ("no initial state x0: the rigid bound is certified on the neighbourhood of the "
                  "realisation of d that x0 starts in")
        out = _Corrected(reason=reason)
    else:
        # many agents: the same certificate, built sparse and checked by banded exact elimination
        rigid = fb_cert.rigid_certificate if n < SPARSE_RIGID_MIN_AGENTS else rigid_certificate_sparse
        rc, reason = rigid(F, np.asarray(S.x0, dtype=float), r_sq, delta_sq_sum, d2_exact=d2, x0_exact=x0_exact)
        if rc is not None:
            out = _Corrected(bound=rc.bound, reason=reason, refined=rc.bound, certificate=rc,
                             set_desc="Psi ∩ {||e|| <= r} ∩ {dist(x, orbit of p~) < rho_+}", anchor_q=rc.anchor,
                             anchor_f=np.array([float(v) for v in rc.anchor]),
                             anchor_radius=rc.rho_plus * (1 - INSIDE_SHRINK))
        else:
            out = _Corrected(reason=reason)
    if out.reason is not None and n * m - M < m * (m + 1) // 2:
        reason = (f"over-braced graph (M = {M} > N m - m(m+1)/2 = {n * m - m * (m + 1) // 2}): every "
                  "configuration has a self-stress w(x), and states with e = t w(x) are equilibria in Psi "
                  "for any action sets, so no bound decreasing with delta_i holds; only r is proven")
        out = replace(out, reason=reason)
    return out


def _witness(S: Any, F: FormationData, cells: list[Any], d2: list[Any], r_sq: Any, r_float: float, effort: Effort,
             gen: np.random.Generator, cor: _Corrected, x0_exact: Any, witness_hint: Any = None) -> Any:
    """The best exactly checked state of Psi ∩ {||e|| <= r} (a lower bound on the worst case), or None."""
    n, m = S.n_agents, S.dimension
    anchor_q, anchor_f, anchor_radius = cor.anchor_q, cor.anchor_f, cor.anchor_radius
    if anchor_f is None:
        base = np.asarray(S.x0, dtype=float).reshape(-1) if S.x0 is not None else None
        if base is None:
            base = gen.standard_normal(n * m)
        anchor_f, _res = gauss_newton_realisation(F, base)
    opts = _EFFORT[effort]
    extra_starts = [np.asarray(S.x0, dtype=float).reshape(-1)] if S.x0 is not None and effort == "full" else []
    # 1) vertices of the linearised worst case, realised and shrunk to feasibility
    cand = fb_witness.lp_candidates(F, cells, anchor_f, r_float, opts["lp"], gen, margin=WITNESS_MARGIN)
    cand += fb_witness.ray_candidates(F, cells, anchor_f, r_float, 2, gen)
    cand += fb_witness.sample_candidates(F, cells, anchor_f, r_float, opts["samples"], gen, margin=WITNESS_MARGIN)
    if opts["starts"] and (effort == "full" or n <= 20):  # fast: polish small systems only (SLSQP is O(N^3))
        # 2) SLSQP on the true constraints from the best LP candidates and from rays
        #    (rotated starts leave the certified neighbourhood as the witness check measures it)
        cand.sort(key=lambda x: -float(np.sum(fb_geom.error(F, x) ** 2)))
        starts = cand[: opts["starts"]]
        if opts["rays"]:
            starts += fb_witness.starts_near(F, cells, anchor_f, r_float, opts["starts"], gen, extra_starts,
                                             rotations=anchor_q is None)
        cand += fb_witness.optimise(F, cells, r_float, starts, margin=WITNESS_MARGIN, maxiter=opts["maxiter"],
                                    centre=anchor_f, stages=opts["stages"],
                                    anchor=anchor_f if anchor_q is not None else None, anchor_radius=anchor_radius)
    if S.x0 is not None:
        cand.append(np.asarray(S.x0, dtype=float).reshape(-1))  # x0 itself, when it lies in Psi
    if witness_hint is not None:
        hint = np.asarray(witness_hint, dtype=float).reshape(-1)
        if hint.size != n * m or not np.all(np.isfinite(hint)):
            raise InvalidInput(f"formation_bounds: witness_hint must be a finite ({n}, {m}) state")
        cand.append(hint)
    cand.sort(key=lambda x: -float(np.sum(fb_geom.error(F, x) ** 2)))
    cand.append(anchor_f)
    wit = fb_witness.best_witness(F, cells, d2, r_sq, cand, anchor_float=anchor_f, anchor=anchor_q,
                                  anchor_radius=anchor_radius)
    if wit is None and x0_exact is not None:
        # x0 itself, exactly (e.g. algebraic coordinates whose float image leaves the sublevel set)
        wit = fb_witness.exact_check(F, cells, d2, r_sq, np.asarray(S.x0, dtype=float).reshape(-1),
                                     anchor=None, x_exact=x0_exact)
    return wit



def _report_extra(effort: str, set_desc: str, delta: float, cert: Any, refined: float | None, r_up: float,
                  timings: dict[str, float], wit: Any, sampled: dict[str, Any] | None = None) -> dict[str, Any]:
    """The ``extra`` entries of the report: the set bounded, the certificate, timings, reasons."""
    extra = {
        "effort": effort,
        "set": set_desc,
        "delta": delta,
        "certificate": type(cert).__name__ if cert is not None else None,
        "upper_source": "r (sublevel set of J)" if refined is None or refined >= r_up else "corrected bound (refined)",
    }
    if sampled is not None:
        extra["sampled_data"] = sampled
    extra["timings"] = timings
    if wit is None:
        extra["witness_reason"] = ("no candidate state passed the exact check (Psi membership, ||e|| <= r); "
                                   "the realisation search or the optimiser failed")
    if cert is not None and hasattr(cert, "rho_minus"):
        extra.update({"rho_minus": cert.rho_minus, "rho_plus": cert.rho_plus, "sigma_lower": cert.s_lo,
                      "x0_distance": cert.x0_distance})
    return extra


def _exceeds_paper(e_sq: Any, c2_sq: Any, cells: list[Any]) -> bool:
    """Exactly/rigorously: ||e||^2 c_2^2 > (sum_i delta_i)^2, using rho_i >= delta_i^2."""

    with flint.ctx.workprec(256):
        dsum = sum((flint.arb(c.delta_sq_upper).sqrt() for c in cells), flint.arb(0))
        return bool(X.arb_of(e_sq) * X.arb_of(c2_sq) > dsum * dsum)
