"""Bounds on the formation error of the nearest-neighbor formation law (Proposition 2).

Closed loop (eq:cl_z_nnc): x' = Phi(-(B ⊗ I_m) D_z e), e_k = ||z_k||^2 - d_k^2. With
r = ||e(x0)|| (or a given initial error) the error stays in {||e|| <= r} (J = ||e||^2/4 is
non-increasing along Krasovskii solutions, ``proofs/prop2_steps.py``: ``prop2.sublevel``), and the
steady states lie in Psi = {x : -(b_i ⊗ I) D_z e in int V_{U_i}(0) for all i}.

:func:`formation_bounds` reports, for one system (SPEC ``bound``):

* ``paper_bound`` = delta / c_2 as the proof of Proposition 2 states it (delta = sum_i delta_i,
  c_1 = min_k d_k^2, c_2 = sqrt(sum_k (d_k^2 - c_1))), null when c_2 = 0 or r >= c_1;
* ``corrected_bound``: a proven bound on ||e|| over ALL of Psi ∩ {||e|| <= r} (every component:
  flips, mirror images, singular frameworks), with its method in ``extra.corrected_method``:
  ``tree`` — sqrt(sum delta_i^2 / (lambda_2 (c_1 - r))) (``proofs/prop2_corrected.py``);
  ``gram`` — sqrt(sum delta_i^2 / (s_0^2 - kappa r)) for graphs whose adjacent edges close
  triangles (the triangle, K_4; :mod:`nnverify.bounds.formation_gram`); ``sublevel (tight)`` — r
  itself, when an exactly verified equilibrium has ||e|| >= r / FORMATION_TIGHT_GAP, so that no
  bound below that holds (the sublevel set contains near-singular stressed frameworks that are
  equilibria). Null with ``corrected_reason`` otherwise. The rigid singular-value bound
  sqrt(sum delta_i^2) / s_lo of :mod:`nnverify.bounds.formation_cert` holds only on the certified
  neighbourhood of one realisation p~; it is reported as ``extra.neighbourhood_bound``, not as a
  bound on the steady state;
* ``worst_case`` = {lower, upper} for sup ||e|| over Psi ∩ {||e|| <= r} (the whole set):
  ``lower`` from an optimised equilibrium re-checked exactly (``witness``; the search starts from
  every flip class reached by random realisations, from singular frameworks and from the
  ``witness_hint``; then the collinear self-stressed critical points of J, where y = 0, and their
  polished neighbours, :mod:`nnverify.bounds.formation_stress`), ``upper`` = min(r, refined
  whole-set bound).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, replace
from typing import Any, Literal

import flint
import numpy as np

import nnverify.bounds.formation_balance as fb_balance
import nnverify.bounds.formation_cert as fb_cert
import nnverify.bounds.formation_exact as X
import nnverify.bounds.formation_geom as fb_geom
import nnverify.bounds.formation_gram as fb_gram
import nnverify.bounds.formation_stress as fb_stress
import nnverify.bounds.formation_witness as fb_witness
from nnverify.bounds._determinism import single_threaded
from nnverify.bounds.consensus import BoundReport
from nnverify.bounds.formation_geom import FormationData, gauss_newton_realisation
from nnverify.bounds.formation_large_n import (
    SPARSE_RIGID_MIN_AGENTS,
    rigid_certificate_sparse,
)
from nnverify.bounds.sampled import formation_sampled_bound
from nnverify.bounds.wc_cells import cell_data
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import lambda2 as graph_lambda2
from nnverify.loop.system import System
from nnverify.numbers.exact import parse_coordinate
from nnverify.tolerances import (
    BOUND_MARGIN_RTOL,
    FORMATION_TIGHT_GAP,
    OUTWARD_ROUND_RTOL,
    WITNESS_MARGIN,
    WITNESS_PULL_IN,
)

__all__ = ["FormationBoundReport", "formation_bounds"]

Effort = Literal["fast", "full"]
_EFFORT = {"fast": {"samples": 400, "lp": 0, "starts": 1, "rays": False, "maxiter": 25, "stages": (1.0,),
                    "components": 5, "component_maxiter": 30, "stress_points": 3, "stress_kicks": 2},
           "full": {"samples": 8000, "lp": 24, "starts": 2, "rays": True, "maxiter": 100, "stages": (0.1, 1.0),
                    "components": 24, "component_maxiter": 100, "stress_points": 6, "stress_kicks": 4}}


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
        :class:`~nnverify.bounds.formation_cert.TreeCertificate` or
        :class:`~nnverify.bounds.formation_gram.GramCertificate` behind ``corrected_bound`` (whole set).
    neighbourhood_certificate : object or None
        :class:`~nnverify.bounds.formation_cert.RigidCertificate`: the bound on the certified
        neighbourhood of one realisation only (``extra.neighbourhood_bound``).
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
    neighbourhood_certificate: Any = None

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
    # the force balance sum_i y_i = 0 sharpens sum_i delta_i^2 when the vertex enumeration is small
    balanced = fb_balance.balanced_force_sq(cells, m)
    if balanced is not None and balanced < delta_sq_sum:
        delta_sq_sum = balanced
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
    if corrected is None and lower is not None and lower * FORMATION_TIGHT_GAP >= r_up:
        # r is proven (sublevel set of J) and, up to FORMATION_TIGHT_GAP, attained by an exact witness
        corrected, cor = r_up, replace(cor, method="sublevel (tight)")
    elif corrected is None:
        corrected_reason = (f"{corrected_reason}; the best exactly verified equilibrium has ||e|| = {lower} < "
                            f"r / {FORMATION_TIGHT_GAP} (r = {r_up:.6g}), so r is not shown tight either")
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
    extra["corrected_method"] = cor.method if corrected is not None else None
    extra["force_sq_bound"] = {"value": float(delta_sq_sum), "source": "force balance (exact vertex enumeration)"
                               if balanced is not None and balanced == delta_sq_sum else "sum_i delta_i^2"}
    if cor.neighbourhood is not None:
        nb = cor.neighbourhood
        extra.update({"neighbourhood_bound": nb.bound, "neighbourhood_set":
                      "Psi ∩ {||e|| <= r} ∩ {dist(x, orbit of p~) < rho_+} (one realisation's component only)",
                      "rho_minus": nb.rho_minus, "rho_plus": nb.rho_plus, "sigma_lower": nb.s_lo,
                      "x0_distance": nb.x0_distance})
    return FormationBoundReport(
        problem="formation", agents=n, edges=M, dimension=m, lambda2=lam2, delta_i=list(deltas),
        paper_bound=paper_bound, corrected_bound=corrected, worst_case={"lower": lower, "upper": upper},
        witness=None if wit is None else wit.x.tolist(), paper_bound_holds=holds,
        corrected_reason=None if corrected is not None else corrected_reason, extra=extra,
        initial_error=r_up, c1=c1, c2=c2, paper_reason=paper_reason, certificate=cert,
        witness_exact=None if wit is None else wit.x_exact, neighbourhood_certificate=cor.neighbourhood)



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
    anchor_f: np.ndarray | None = None
    method: str | None = None
    neighbourhood: Any = None


def _corrected_bound(S: Any, F: FormationData, lam2: float, c1_exact: Any, r_sq: Any, delta_sq_sum: Any,
                     d2: list[Any], x0_exact: Any) -> _Corrected:
    """A bound over the whole set Psi ∩ {||e|| <= r} (tree or Gram), or the reasons there is none."""
    n, m, M = S.n_agents, S.dimension, S.n_edges
    if M == n - 1:
        cert, reason = fb_cert.tree_certificate(F, lam2, c1_exact, r_sq, delta_sq_sum)
        if cert is None:
            return _Corrected(reason=reason)
        return _Corrected(bound=cert.bound, reason=reason, refined=cert.refined, certificate=cert, method="tree")
    gram, reason = fb_gram.gram_certificate(F, r_sq, delta_sq_sum, d2_exact=d2)
    if gram is not None:
        return _Corrected(bound=gram.bound, refined=gram.refined, certificate=gram, method="gram")
    reasons = [f"Gram bound: {reason}"]
    neighbourhood, anchor_f = None, None
    if S.x0 is not None:
        # many agents: the same certificate, built sparse and checked by banded exact elimination
        rigid = fb_cert.rigid_certificate if n < SPARSE_RIGID_MIN_AGENTS else rigid_certificate_sparse
        rc, rreason = rigid(F, np.asarray(S.x0, dtype=float), r_sq, delta_sq_sum, d2_exact=d2, x0_exact=x0_exact)
        if rc is not None:
            neighbourhood = rc
            anchor_f = np.array([float(v) for v in rc.anchor])
            reasons.append(f"the rigid singular-value bound {rc.bound:.6g} holds only near the realisation p~ of d "
                           "that x0 starts at (other flips and singular frameworks of the sublevel set are outside "
                           "its certified neighbourhood); it is extra.neighbourhood_bound")
        else:
            reasons.append(f"rigid bound: {rreason}")
    if n * m - M < m * (m + 1) // 2:
        reasons.append(f"over-braced graph (M = {M} > N m - m(m+1)/2 = {n * m - m * (m + 1) // 2}): every "
                       "configuration has a self-stress w(x), and states with e = t w(x) are equilibria in Psi "
                       "for any action sets, so no bound decreasing with delta_i holds; only r is proven")
    return _Corrected(reason="; ".join(reasons), anchor_f=anchor_f, neighbourhood=neighbourhood)


def _witness(S: Any, F: FormationData, cells: list[Any], d2: list[Any], r_sq: Any, r_float: float, effort: Effort,
             gen: np.random.Generator, cor: _Corrected, x0_exact: Any, witness_hint: Any = None) -> Any:
    """The best exactly checked state of Psi ∩ {||e|| <= r} (a lower bound on the worst case), or None."""
    n, m = S.n_agents, S.dimension
    anchor_f = cor.anchor_f
    if anchor_f is None:
        base = np.asarray(S.x0, dtype=float).reshape(-1) if S.x0 is not None else None
        if base is None:
            base = gen.standard_normal(n * m)
        anchor_f, _res = gauss_newton_realisation(F, base)
    opts = _EFFORT[effort]
    hint = None
    stressed: list[np.ndarray] = []
    if witness_hint is not None:
        hint = np.asarray(witness_hint, dtype=float).reshape(-1)
        if hint.size != n * m or not np.all(np.isfinite(hint)):
            raise InvalidInput(f"formation_bounds: witness_hint must be a finite ({n}, {m}) state")
    extra_starts = [np.asarray(S.x0, dtype=float).reshape(-1)] if S.x0 is not None and effort == "full" else []
    # 1) vertices of the linearised worst case, realised and shrunk to feasibility
    cand = fb_witness.lp_candidates(F, cells, anchor_f, r_float, opts["lp"], gen, margin=WITNESS_MARGIN)
    cand += fb_witness.ray_candidates(F, cells, anchor_f, r_float, 2, gen)
    cand += fb_witness.sample_candidates(F, cells, anchor_f, r_float, opts["samples"], gen, margin=WITNESS_MARGIN)
    if opts["starts"] and (effort == "full" or n <= 20):  # fast: polish small systems only (SLSQP is O(N^3))
        # 2) SLSQP on the true constraints from the best LP candidates and from rays
        cand.sort(key=lambda x: -float(np.sum(fb_geom.error(F, x) ** 2)))
        starts = cand[: opts["starts"]]
        if opts["rays"]:
            starts += fb_witness.starts_near(F, cells, anchor_f, r_float, opts["starts"], gen, extra_starts)
        cand += fb_witness.optimise(F, cells, r_float, starts, margin=WITNESS_MARGIN, maxiter=opts["maxiter"],
                                    centre=anchor_f, stages=opts["stages"])
        # 3) the other components of the sublevel set: every flip class and the singular frameworks
        #    near which the large-||e|| equilibria sit (none when the Gram bound holds: then perturbed
        #    realisations); and the simulation's end state (a point of the
        #    closed Psi up to the sampling error), polished into the open Psi by the same search
        #    (in order; it stops at the first result within FORMATION_TIGHT_GAP of the proven upper end)
        comp = itertools.chain([hint] if hint is not None else [],
                               fb_witness.component_starts(F, opts["components"], gen,
                                                           collapse=cor.method != "gram"))
        known = r_float if cor.refined is None else min(r_float, cor.refined)
        stop = known / FORMATION_TIGHT_GAP * (1 + 2 * WITNESS_MARGIN)
        cand += fb_witness.optimise(F, cells, r_float, comp, margin=WITNESS_MARGIN,
                                    maxiter=opts["component_maxiter"], centre=anchor_f, stages=(1.0,),
                                    stop_at=stop)
        # 4) collinear self-stressed critical points of J (y = 0 at the designed state) and kicked
        #    copies polished by the optimiser: the saddles near which the large-||e|| equilibria sit
        #    (:mod:`nnverify.bounds.formation_stress`); a spawned generator, so the draws above are
        #    those of the search without this step, and checked after it: the witness can only improve
        x0_f = None if S.x0 is None else np.asarray(S.x0, dtype=float).reshape(-1)
        stressed = fb_stress.stress_candidates(F, cells, r_float, anchor_f, x0_f, fb_stress.spawned(gen), stop,
                                               points=opts["stress_points"], kicks=opts["stress_kicks"],
                                               maxiter=opts["component_maxiter"])
    if S.x0 is not None:
        cand.append(np.asarray(S.x0, dtype=float).reshape(-1))  # x0 itself, when it lies in Psi
    if hint is not None:
        cand.append(hint)
    cand.sort(key=lambda x: -float(np.sum(fb_geom.error(F, x) ** 2)))
    cand.append(anchor_f)
    wit = fb_witness.best_witness(F, cells, d2, r_sq, cand, anchor_float=anchor_f)
    better = [x for x in stressed if wit is None or float(np.linalg.norm(fb_geom.error(F, x))) > wit.lower]
    better.sort(key=lambda x: -float(np.sum(fb_geom.error(F, x) ** 2)))
    w = fb_witness.best_witness(F, cells, d2, r_sq, better, anchor_float=anchor_f) if better else None
    if w is not None and (wit is None or X.diff_sign(w.e_sq, wit.e_sq) > 0):
        wit = w
    if hint is not None:
        # the end state validated: its request shrunk by 1 - f (Newton steps; an end state slides on
        # cell boundaries, the closed Psi) until the exact check puts it strictly inside Psi
        for f in WITNESS_PULL_IN[1:]:
            w = fb_witness.exact_check(F, cells, d2, r_sq, fb_witness.pull_requests_in(F, hint, 1.0 - f))
            if w is not None:
                if wit is None or X.diff_sign(w.e_sq, wit.e_sq) > 0:
                    wit = w
                break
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
    if cert is not None and hasattr(cert, "kappa_sq"):
        extra.update({"gram_s0_sq": float(cert.s0_sq), "gram_kappa": float(cert.kappa_sq) ** 0.5})
    return extra


def _exceeds_paper(e_sq: Any, c2_sq: Any, cells: list[Any]) -> bool:
    """Exactly/rigorously: ||e||^2 c_2^2 > (sum_i delta_i)^2, using rho_i >= delta_i^2."""

    with flint.ctx.workprec(256):
        dsum = sum((flint.arb(c.delta_sq_upper).sqrt() for c in cells), flint.arb(0))
        return bool(X.arb_of(e_sq) * X.arb_of(c2_sq) > dsum * dsum)
