"""Stages of :func:`nnverify.bounds.worst_case.psi_worst_case` (enumeration, SDP + branch-and-bound,
weighted bound, witness) acting on one mutable search state; every budget is a count."""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnverify.tolerances import HINT_SKIP_RTOL
from nnverify.errors import CertificateRejected, InvalidInput, NotCertified, SolverFailure
from nnverify.bounds._types import CertifiedWitness
from nnverify.bounds.wc_bnb import Node, branch_and_bound, tree_certificate
from nnverify.bounds.wc_certificate import round_certificate
from nnverify.bounds.wc_enum import count_bases, enumerate_max
from nnverify.bounds.wc_local import ascend
from nnverify.bounds.wc_sdp import solve_relaxation
from nnverify.bounds.wc_weighted import weighted_bound
from nnverify.bounds.wc_witness import certify_exact_v, certify_witness

__all__ = ["BNB_MAX_NODES"]

#: Branch-and-bound node budgets (counts, never seconds) per mode; each split solves two SDPs.
BNB_MAX_NODES = {"auto": 9, "sdp": 33, "exact": 1, "fast": 1, "tight": 9}


def _check_options(mode: Any, gap_target: Any, time_budget: Any, restarts: Any, max_nodes: Any) -> float:
    """Validate the options of :func:`psi_worst_case`; returns gap_target as a float."""
    if mode not in ("auto", "fast", "sdp", "exact", "tight"):
        raise InvalidInput(f"mode must be 'auto', 'fast', 'sdp', 'exact' or 'tight', got {mode!r}")
    try:
        gap = float(gap_target)
    except (TypeError, ValueError):
        raise InvalidInput(f"gap_target must be a number >= 1, got {gap_target!r}") from None
    if not (gap >= 1.0) or not np.isfinite(gap):
        raise InvalidInput(f"gap_target must be a finite number >= 1, got {gap_target!r}")
    if time_budget is not None:
        if not isinstance(time_budget, (int, float)) or isinstance(time_budget, bool) or not time_budget >= 0:
            raise InvalidInput(f"time_budget must be a number >= 0, got {time_budget!r}")
        warnings.warn("psi_worst_case: time_budget is ignored (results must not depend on the clock); "
                      "use max_nodes", DeprecationWarning, stacklevel=3)
    for name, v in (("restarts", restarts), ("max_nodes", max_nodes)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1):
            raise InvalidInput(f"{name} must be an int >= 1, got {v!r}")
    return gap


@dataclass
class _Search:
    """Mutable state of one worst-case computation (best bound, best point, timings)."""

    P: Any
    upper_sq: Any
    method: str
    certificate: dict
    v_best: np.ndarray
    f_best: float
    nodes: int = 1
    exact_v: Any = None
    timings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    @contextlib.contextmanager
    def timed(self, stage: str) -> Iterator[None]:
        t = time.perf_counter()
        try:
            yield
        finally:
            self.timings[stage] = time.perf_counter() - t

    def offer_upper(self, q: Any, method: str, certificate: dict) -> None:
        if q < self.upper_sq:
            self.upper_sq, self.method, self.certificate = q, method, certificate

    def offer_point(self, v: np.ndarray, f: float) -> None:
        if f > self.f_best:
            self.v_best, self.f_best = v, f


def _hint_state(P: Any, hint: Any) -> np.ndarray | None:
    if hint is None:
        return None
    x = np.asarray(hint, dtype=float)
    if x.shape != (P.n_agents, P.dimension) or not np.all(np.isfinite(x)):
        raise InvalidInput(f"witness_hint must be a finite ({P.n_agents}, {P.dimension}) state, got shape {x.shape}")
    return x


def _enumeration_stage(st: _Search, mode: str, max_enumeration: int) -> None:
    """Exact vertex enumeration: lower = upper (max of a convex function is at a vertex)."""
    with st.timed("enumeration"):
        res = enumerate_max(st.P, max_bases=max(max_enumeration, 10**6) if mode == "exact" else max_enumeration)
    st.offer_upper(res.value_sq, "enumeration", {"kind": "enumeration", "bases": res.bases, "vertices": res.vertices})
    st.exact_v = res.v
    val = int(res.value_sq.p) / int(res.value_sq.q)
    if val >= st.f_best:
        st.v_best, st.f_best = res.v_float, val


def _sdp_stage(st: _Search, gap_target: float, max_nodes: int) -> None:
    """Shor + RLT relaxation (rounded dual certificate), then branch-and-bound on it."""
    P = st.P
    rlt = "full" if len(P.G) <= 48 else "none"
    with st.timed("sdp"):
        try:
            sol = solve_relaxation(P, rlt=rlt)
            cert = round_certificate(P, sol)
        except (SolverFailure, NotCertified) as exc:
            st.notes.append(f"sdp: {exc}")
            return
    try:
        st.offer_point(*ascend(P, sol.X[1:, 0]))
    except SolverFailure as exc:
        st.notes.append(f"ascent from the SDP point: {exc}")
    root = Node(cuts=(), sol=sol, cert=cert)
    with st.timed("bnb"):
        out = branch_and_bound(P, root, lower_sq=st.f_best, best_v=st.v_best, gap_target=gap_target,
                               max_nodes=max_nodes, rlt=rlt)
    st.nodes = out.nodes
    st.offer_point(out.best_v, out.lower_sq)
    st.offer_upper(out.upper_sq, "sdp" if out.nodes == 1 else "sdp+bnb",
                   {"kind": "sdp", "tree": tree_certificate(root), "rlt": rlt})


def _gap_reached(st: _Search, gap_target: float) -> bool:
    """upper^2 <= gap_target^2 * lower^2 for the best certified upper and the best float point so far.

    A decision on floats computed from the input and the seed only (never on the clock); the
    exact witness of the last stage may sit a relative 2^-40 below the float point."""
    return st.f_best > 0 and int(st.upper_sq.p) / int(st.upper_sq.q) <= gap_target ** 2 * st.f_best


def _tight_stages(st: _Search, gap_target: float, max_nodes: int, max_enumeration: int, *,
                  sdp_max_n: int, weighted_max_n: int) -> None:
    """Mode "tight": the cheapest stage first, each later one only while upper/lower > gap_target.

    Spectral bound (done by the caller) -> weighted bound (an N-weight SDP, ~1 ms) -> Shor+RLT SDP
    at the root -> branch-and-bound on it (``max_nodes``, stops at the target) -> exact
    enumeration when at most ``max_enumeration`` bases.
    """
    P = st.P
    if _gap_reached(st, gap_target):
        return
    if P.n_agents <= weighted_max_n:
        _weighted_stage(st)
        if _gap_reached(st, gap_target):
            return
    if P.n <= sdp_max_n:
        _sdp_stage(st, gap_target, max_nodes)
        if _gap_reached(st, gap_target):
            return
    if P.arithmetic == "rational" and count_bases(P) <= max_enumeration:
        _enumeration_stage(st, "auto", max_enumeration)


def _weighted_stage(st: _Search) -> None:
    """Weighted spectral bound (dual of Shor with ball constraints), when nothing better was certified."""
    with st.timed("weighted"):
        try:
            wq, nu = weighted_bound(st.P)
        except (SolverFailure, NotCertified) as exc:
            st.notes.append(f"weighted: {exc}")
            return
    st.offer_upper(wq, "weighted", {"kind": "weighted", "nu": nu})


def _witness_stage(st: _Search, hint: np.ndarray | None = None) -> CertifiedWitness:
    """The exact witness: the enumeration's exact maximiser, else the best float point rounded into Psi;
    a hinted state (e.g. a simulation's end state) replaces it when it certifies a larger value."""
    with st.timed("witness"):
        wit = certify_exact_v(st.P, st.exact_v) if st.exact_v is not None else None
        if wit is None:
            wit = certify_witness(st.P, st.P.state_from_v(st.v_best))
        # the hint is certified only when its float value may beat the witness (f(hint) < lower^2
        # by more than the rounding of the exact witness cannot: the float test decides nothing else)
        if hint is not None and st.P.objective(st.P.v_from_state(hint)) > wit.lower ** 2 * (1 - HINT_SKIP_RTOL):
            try:
                alt = certify_witness(st.P, hint)
            except NotCertified:
                alt = None
            if alt is not None and alt.z_sq > wit.z_sq:
                wit = alt
    if wit.z_sq > st.upper_sq:
        raise CertificateRejected("internal inconsistency: the certified witness exceeds the certified upper bound")
    return wit


