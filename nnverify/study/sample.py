"""One Monte Carlo sample: build its system, simulate it exactly, bound it (private).

A *task* names a sample without carrying its data: ``(source, problem, index, seed, config)``.
The worker rebuilds the sample from its own seeded generator, so running tasks in any process,
in any order, gives the same outcome. The outcome holds the error curve on the common grid and
the per-sample numbers the study reports; trajectories are not shipped back (re-draw a sample
by index to plot it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from nnverify.tolerances import EQUAL_DISTANCES_RTOL, TINY
from nnverify.errors import InvalidInput, NNVerifyError, SolverFailure
from nnverify.study.design import PROBLEM_CODES, StudyDesign, draw_sample, sample_rng
from nnverify.loop.system import make_system
from nnverify.loop.system import edge_vectors, formation_error
from nnverify.loop.simulation import simulate
from nnverify.loop.simulation import batch_arrays, simulate_sampled_batch
from nnverify.geometry.actionset import action_set
from nnverify.loop.graphs import Graph
from nnverify.bounds.consensus import consensus_bounds, corrected_bound, paper_bound
from nnverify.loop.graphs import lambda2
from nnverify.bounds.formation import formation_bounds
from nnverify.geometry.voronoi import delta

__all__ = ["SampleConfig", "SampleOutcome", "UserSource", "build_sample", "curve_on_grid", "run_chunk"]


#: sampling period of a formation sample whose event-driven run failed (see _event_or_sampled)
FALLBACK_STEP = 0.01


@dataclass(frozen=True)
class SampleConfig:
    """Settings shared by every sample of a study (picklable)."""

    t_end: float
    method: str = "event"
    step: float | None = None
    bounds: bool = True
    delta_check_samples: int = 100
    design: StudyDesign = field(default_factory=StudyDesign)
    segment: float = 10.0
    slide_step: float = 0.5
    bound_effort: str = "fast"
    sampled_until: float = 60.0
    #: False: consensus bounds without the worst-case engine (paper and corrected bounds only;
    #: for large N, where the engine is too slow for a study)
    worst_case: bool = True


@dataclass(frozen=True)
class UserSource:
    """Random initial states for a user's system (``--system``).

    Consensus: x0 = base + uniform([-a, a]^(N x m)). Formation: x0 = base + a disc/ball
    perturbation per agent, halved until ||e(x0)|| < start_fraction * c_1 (c_1 = min_k d_k^2),
    where base realises the desired distances (the file's x0 when it already does, else a
    least-squares realisation computed once).
    """

    system: Any
    base: np.ndarray
    scale: float
    start_fraction: float = 0.9
    deltas: tuple[float, ...] | None = None


@dataclass
class SampleOutcome:
    """Everything the study keeps of one sample.

    ``curve[j]`` is ||z(t_j)|| (consensus) or ||e(t_j)|| (formation) on the common grid,
    evaluated from the exact piecewise solution. Bounds are NaN when not available for the
    sample, with the reason in ``notes``.
    """

    index: int
    problem: str
    n_agents: int
    n_edges: int
    deltas: list[float]
    edges: tuple[tuple[int, int], ...]
    distances: np.ndarray | None
    knots_t: np.ndarray
    knots_x: np.ndarray | None
    knots_v: np.ndarray | None
    knots_err: np.ndarray | None
    initial_error: float
    final_error: float
    max_error: float
    reached_psi: bool
    t_reached: float | None
    switches: int
    sliding_intervals: int
    paper_bound: float = math.nan
    corrected_bound: float = math.nan
    worst_lower: float = math.nan
    worst_upper: float = math.nan
    lambda2: float = math.nan
    delta_deviation: float = math.nan
    certified: bool = True
    status: str = ""
    n_events: int = 0
    sim_seconds: float = 0.0
    bound_seconds: float = 0.0
    notes: list[str] = field(default_factory=list)
    final_state: np.ndarray | None = None  # end state (the bound engines try it as a witness)

    def as_json(self) -> dict[str, Any]:
        def f(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "index": self.index,
            "agents": self.n_agents,
            "edges": self.n_edges,
            "delta_i": [f(d) for d in self.deltas],
            "initial_error": f(self.initial_error),
            "final_error": f(self.final_error),
            "max_error": f(self.max_error),
            "reached_psi": bool(self.reached_psi),
            "t_reached": f(self.t_reached),
            "switches": int(self.switches),
            "sliding_intervals": int(self.sliding_intervals),
            "paper_bound": f(self.paper_bound),
            "corrected_bound": f(self.corrected_bound),
            "worst_case": {"lower": f(self.worst_lower), "upper": f(self.worst_upper)},
            "lambda2": f(self.lambda2),
            "status": self.status,
            "events": self.n_events,
            "certified": self.certified,
            "delta_deviation": f(self.delta_deviation),
            "notes": list(self.notes),
        }


def _count(v: Any) -> int:
    if v is None:
        return 0
    if isinstance(v, (int, np.integer)):
        return int(v)
    try:
        return len(v)
    except TypeError:
        return int(v)


def build_sample(source: Any, problem: str, index: int, seed: int, design: StudyDesign) -> tuple[Any, np.ndarray, dict]:
    """The system and initial state of sample ``index``; ``source`` is "paper" or a UserSource."""

    if source == "paper":
        s = draw_sample(problem, index, seed=seed, design=design)

        sets = [action_set(P, exact=False, name=f"U_{i + 1}") for i, P in enumerate(s.action_points)]
        S = make_system(Graph(s.n_agents, s.edges), agent_actions=sets, distances=s.distances, x0=s.x0,
                        name=f"{problem} sample {index}")
        return S, s.x0, {"deltas": list(map(float, s.deltas)), "design_sample": s}
    if isinstance(source, UserSource):
        S = source.system
        rng = sample_rng(seed, problem, index)
        n, m = S.n_agents, S.dimension
        if problem == "consensus":
            x0 = source.base + rng.uniform(-source.scale, source.scale, size=(n, m))
        else:

            d2 = np.asarray(S.distances, dtype=float) ** 2
            c1 = float(d2.min())
            g = rng.normal(size=(n, m))
            g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), TINY)
            r = source.scale * rng.uniform(0.0, 1.0, size=(n, 1)) ** (1.0 / m)
            p = g * r
            x0 = source.base + p
            for _ in range(60):
                if np.linalg.norm(formation_error(S, x0)) < source.start_fraction * c1:
                    break
                p = p / 2.0
                x0 = source.base + p
            else:  # pragma: no cover - base itself realises the distances, so halving ends
                raise InvalidInput(f"{S.label}: could not draw a formation start with ||e(0)|| < c_1")
        return S, x0, {"deltas": None if source.deltas is None else list(source.deltas)}
    raise InvalidInput(f"Monte Carlo source must be 'paper' or a UserSource, got {source!r}")


def curve_on_grid(o: SampleOutcome, grid: np.ndarray) -> np.ndarray:
    """The error norm of outcome ``o`` at the times ``grid``.

    Event-driven knots: x is affine between knots, so x(t) = x_k + (t - t_k) u_k is exact and the
    error norm is computed from it (after the last knot x stays at the end state, in Psi).
    Sampled-data knots: the error norms at the sampling instants, interpolated linearly (the
    stated approximation of the sampled method); constant after the last knot.
    """
    T = o.knots_t
    if o.knots_err is not None:
        return np.interp(grid, T, o.knots_err)
    X, V = o.knots_x, o.knots_v
    k = np.clip(np.searchsorted(T, grid, side="right") - 1, 0, max(len(T) - 2, 0))
    if len(T) >= 2:
        dt = np.clip(grid - T[k], 0.0, None)
        Xg = X[k] + dt[:, None, None] * V[k]
        after = grid >= T[-1]
        Xg[after] = X[-1]
    else:
        Xg = np.broadcast_to(X[-1], (grid.size,) + X.shape[1:])
    i = np.array([e[0] for e in o.edges])
    j = np.array([e[1] for e in o.edges])
    Z = Xg[:, i, :] - Xg[:, j, :]
    if o.problem == "consensus":
        return np.sqrt(np.einsum("tkm,tkm->t", Z, Z))
    E = np.einsum("tkm,tkm->tk", Z, Z) - np.asarray(o.distances) ** 2
    return np.sqrt(np.einsum("tk,tk->t", E, E))


def _initial_error(S: Any, x0: np.ndarray, problem: str) -> float:

    if problem == "consensus":
        return float(np.linalg.norm(edge_vectors(S, x0)))
    return float(np.linalg.norm(formation_error(S, x0)))


def _outcome(S: Any, problem: str, index: int, meta: dict, e0: float, **kw: Any) -> SampleOutcome:
    d = meta["deltas"]
    return SampleOutcome(
        index=int(index), problem=problem, n_agents=S.n_agents, n_edges=S.n_edges,
        deltas=d if d is not None else [math.nan] * S.n_agents, edges=tuple(S.graph.edges),
        distances=None if S.distances is None else np.asarray(S.distances, dtype=float), initial_error=e0, **kw,
    )


def _event(S: Any, x0: np.ndarray, problem: str, index: int, meta: dict, cfg: SampleConfig) -> SampleOutcome:

    e0 = _initial_error(S, x0, problem)
    t0 = time.perf_counter()
    res = simulate(S, x0, problem=problem, method="event", t_end=cfg.t_end, slide_step=cfg.slide_step,
                   validated=problem == "formation")
    t_reached = res.t_reached
    return _outcome(
        S, problem, index, meta, e0,
        knots_t=np.asarray(res.times, dtype=float), knots_x=np.asarray(res.states, dtype=float),
        knots_v=np.asarray(res.velocities, dtype=float), knots_err=None,
        final_error=float(res.final_error), max_error=float(res.max_error), reached_psi=bool(res.reached_psi),
        t_reached=None if t_reached is None else float(t_reached), switches=_count(res.switches),
        sliding_intervals=_count(res.sliding_intervals), certified=bool(res.certified), status=str(res.status),
        n_events=int(res.n_events), sim_seconds=time.perf_counter() - t0,
        final_state=np.asarray(res.final_state, dtype=float),
        notes=[] if res.certified or problem != "formation" else [_refusal(res.message)],
    )


def _event_or_sampled(S: Any, x0: np.ndarray, problem: str, index: int, meta: dict, cfg: SampleConfig) -> SampleOutcome:
    """The event-driven run; formation runs the float simulator cannot continue (a singular
    equivalent-control system, e.g. symmetric sliding of a user's system) fall back to the
    sampled-data method for that sample (not certified, with a note)."""
    try:
        return _event(S, x0, problem, index, meta, cfg)
    except SolverFailure as exc:
        if problem != "formation":
            raise
        h = cfg.step if cfg.step is not None else FALLBACK_STEP
        out = _sampled_group([(S, x0, index, meta)], problem, replace(cfg, method="sampled", step=h))[0]
        out.certified = False
        out.notes.append(f"event-driven run failed ({exc}); sampled-data run with h = {h:g}")
        return out


def _refusal(message: str) -> str:
    """The validated replay's reason for not certifying a formation run (one short note)."""
    reason = message.split("not certified: ")[-1].split(" near ")[0]
    return f"formation run not certified: {reason}"


def _sampled_group(items: list[tuple[Any, np.ndarray, int, dict]], problem: str, cfg: SampleConfig) -> list[SampleOutcome]:
    """Zero-order-hold runs of systems of one shape as one batch, in segments of ``cfg.segment``.

    After each segment only the systems not yet in Psi (some action nonzero) are continued, so
    the batch shrinks as samples settle; a system whose actions are all 0 at a sample stays there.
    The few samples still moving at ``cfg.sampled_until`` (an agent with a tiny delta_i moves
    at speed delta_i and may need hundreds of time units) continue from their sampled state with
    the event-driven simulator, whose cost does not grow with the time span.
    """

    t0 = time.perf_counter()
    systems = [it[0] for it in items]
    A = batch_arrays(systems, problem=problem)
    n = len(items)
    X = np.stack([it[1] for it in items]).astype(float)
    h = float(cfg.step)
    times: list[list[np.ndarray]] = [[] for _ in range(n)]
    errs: list[list[np.ndarray]] = [[] for _ in range(n)]
    switches = np.zeros(n, dtype=int)
    t_reached = np.full(n, np.nan)
    active = np.arange(n)
    t_now = 0.0
    t_stop = min(cfg.t_end, cfg.sampled_until)
    while active.size and t_now < t_stop - 1e-12:  # ends a float time loop at t_stop (not a tolerance)
        seg = min(cfg.segment, t_stop - t_now)
        r = simulate_sampled_batch(
            A["incidence"][active], A["actions"][active], X[active], step=h, t_end=seg, problem=problem,
            distances=None if problem == "consensus" else A["distances"][active],
        )
        first = 0 if t_now == 0.0 else 1
        for q, a in enumerate(active):
            times[a].append(t_now + r.times[first:])
            errs[a].append(r.errors[q, first:])
        switches[active] += np.asarray(r.switches, dtype=int)
        X[active] = r.final_state
        tr = np.asarray(r.t_reached, dtype=float)
        hit = np.isfinite(tr)
        t_reached[active[hit]] = t_now + tr[hit]
        t_now += float(r.times[-1])
        active = active[~np.asarray(r.reached_psi, dtype=bool)]
    continued: dict[int, Any] = {}
    if active.size and cfg.t_end > t_now:

        for a in active:
            S = items[a][0]
            res = simulate(S, X[a], problem=problem, method="event", t_end=cfg.t_end - t_now,
                           slide_step=cfg.slide_step)
            span = float(res.times[-1])
            ts = np.linspace(0.0, span, 200)[1:] if span > 0 else np.zeros(0)
            times[a].append(t_now + ts)
            errs[a].append(res.error_curve(ts))
            switches[a] += int(res.switches)
            if res.reached_psi and res.t_reached is not None:
                t_reached[a] = t_now + float(res.t_reached)
            continued[a] = res
    per = (time.perf_counter() - t0) / max(n, 1)
    out = []
    for a, (S, x0, index, meta) in enumerate(items):
        T = np.concatenate(times[a])
        E = np.concatenate(errs[a])
        reached = bool(np.isfinite(t_reached[a]))
        if reached:  # after t_reached the state is constant: keep the knots up to there
            keep = T <= t_reached[a] + 0.5 * h
            T, E = T[keep], E[keep]
        final = float(continued[a].final_error) if a in continued else float(E[-1])
        o = _outcome(
            S, problem, index, meta, _initial_error(S, x0, problem), knots_t=T, knots_x=None, knots_v=None,
            knots_err=E, final_error=final, max_error=float(max(E.max(), final)), reached_psi=reached,
            t_reached=float(t_reached[a]) if reached else None, switches=int(switches[a]),
            sliding_intervals=int(continued[a].sliding_intervals) if a in continued else 0,
            certified=False, status=("psi" if reached else "t_end") + ("" if a not in continued else
                                                                        " (event-driven after t = %g)" % t_stop),
            n_events=int(T.size), sim_seconds=per,
            final_state=np.asarray(continued[a].final_state if a in continued else X[a], dtype=float),
        )
        out.append(o)
    return out


def _closed_form_bounds(S: Any, out: SampleOutcome) -> None:
    """Consensus paper and corrected bounds only (no worst-case engine), with a note saying so."""
    t0 = time.perf_counter()
    try:
        out.paper_bound = float(paper_bound(S))
        out.corrected_bound = float(corrected_bound(S))
        out.lambda2 = float(lambda2(S.graph))
        out.notes.append("worst case over Psi not computed (paper and corrected bounds only)")
    except NNVerifyError as exc:
        out.notes.append(f"bounds failed: {type(exc).__name__}: {exc}")
    finally:
        out.bound_seconds = time.perf_counter() - t0


def bound_rng(seed: int, problem: str, index: int) -> np.random.Generator:
    """The generator of sample ``index``'s bound searches: ``SeedSequence(seed, spawn_key=(code, index, 1))``.

    A child of the sample's own seed sequence (which draws the sample), so the searches depend on
    the master seed and the index only, not on the worker, the chunk or the order of the samples.
    """
    code = PROBLEM_CODES[problem]
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(code, int(index), 1)))


def _bounds(S: Any, problem: str, initial_error: float, out: SampleOutcome, effort: str,
            rng: np.random.Generator | None = None) -> None:
    t0 = time.perf_counter()
    # warm start: the end state of a run that reached Psi is a point of the closed Psi (the exact
    # witness check decides; a float end state off Psi is simply not taken)
    hint = out.final_state if out.reached_psi and out.final_state is not None else None
    try:
        if problem == "consensus":

            # "full": the cheapest stages that certify upper/lower <= 1.05 (SDP, branch-and-bound, exact
            # enumeration only on what is left), seeded with the end state
            rep = consensus_bounds(S, mode="fast" if effort == "fast" else "tight", rng=rng, witness_hint=hint)
        else:

            rep = formation_bounds(S, initial_error=initial_error, effort=effort, rng=rng, witness_hint=hint)
        j = rep.as_json() if hasattr(rep, "as_json") else dict(rep)
    except ImportError as exc:
        out.notes.append(f"bounds not computed: {exc}")
        return
    except NNVerifyError as exc:
        out.notes.append(f"bounds failed: {type(exc).__name__}: {exc}")
        return
    finally:
        out.bound_seconds = time.perf_counter() - t0

    def num(v: Any) -> float:
        try:
            x = float(v)
        except (TypeError, ValueError):
            return math.nan
        return x if math.isfinite(x) else math.nan

    out.paper_bound = num(j.get("paper_bound"))
    if j.get("paper_bound") is not None and not math.isfinite(out.paper_bound):
        out.notes.append("paper bound is infinite/undefined for this sample")
    if problem == "formation" and S.distances is not None:
        d2 = np.asarray(S.distances, dtype=float) ** 2
        c2sq = float(np.sum(d2 - d2.min()))
        if c2sq <= EQUAL_DISTANCES_RTOL * float(np.sum(d2)):
            # all d_k equal (N = 3 on the circle): c_2 = 0 and delta / c_2 is undefined
            out.notes.append("c_2 = 0 (all desired distances equal): the paper's bound delta/c_2 is undefined; "
                             "these samples are left out of the paper-bound counts")
            out.paper_bound = math.inf
    out.corrected_bound = num(j.get("corrected_bound"))
    if j.get("corrected_bound") is None and j.get("corrected_reason"):
        out.notes.append(f"no corrected bound: {j['corrected_reason']}")
    wc = j.get("worst_case") or {}
    out.worst_lower = num(wc.get("lower"))
    out.worst_upper = num(wc.get("upper"))
    if wc.get("upper") is None and wc.get("reason"):
        out.notes.append(f"no worst-case upper: {wc['reason']}")
    out.lambda2 = num(j.get("lambda2"))


def run_chunk(task: tuple) -> list[SampleOutcome]:
    """Run one task ``(source, problem, indices, seed, config)``; see the module docstring.

    Event-driven: each sample on its own. Sampled: the chunk's samples (all of one shape, as the
    caller groups them) as one batch. Then the per-sample delta check and bounds.
    """
    source, problem, indices, seed, cfg = task
    built = [build_sample(source, problem, k, seed, cfg.design) + (k,) for k in indices]
    items = [(S, x0, k, meta) for S, x0, meta, k in built]
    if cfg.method == "event":
        outs = [_event_or_sampled(S, x0, problem, k, meta, cfg) for S, x0, k, meta in items]
    else:
        outs = _sampled_group(items, problem, cfg)
    for (S, x0, k, meta), out in zip(items, outs):
        if source == "paper" and k < cfg.delta_check_samples:
            try:

                out.delta_deviation = max(abs(delta(U, exact=False, certify=False).value - d) / d
                                          for U, d in zip(S.action_sets, meta["deltas"]))
            except ImportError as exc:
                out.notes.append(f"delta not checked: {exc}")
        if cfg.bounds and problem == "consensus" and not cfg.worst_case:
            _closed_form_bounds(S, out)
        elif cfg.bounds:
            _bounds(S, problem, out.initial_error, out, cfg.bound_effort, rng=bound_rng(seed, problem, k))
    return outs
