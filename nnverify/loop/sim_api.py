"""Input validation, model construction and result assembly for nnverify.loop.simulation (private)."""

from __future__ import annotations

import math
from typing import Any

from fractions import Fraction

import flint
import numpy as np

from nnverify import tolerances
from nnverify.errors import InvalidInput
from nnverify.loop._types import System
from nnverify.loop.system_exact import exact_state
from nnverify.numbers.exact import fmpq_from_float, to_exact, to_float, to_fmpq
from nnverify.numbers.field import unify
from nnverify.numbers.trans import TransReal
from nnverify.loop.sim_core import Model
from nnverify.loop._results import DEFAULT_T_END
from nnverify.loop.sim_events import EventOptions, run
from nnverify.loop.sim_result import assemble
from nnverify.loop.sim_queue import run_queue
from nnverify.loop.sim_sparse import run_sparse
from nnverify.loop.sim_sparse_result import assemble_sparse
from nnverify.loop.sim_sampled import sampled_single
from nnverify.loop.sim_validate import replay


SPARSE_MIN_AGENTS = 24  # engine "auto": below this the scalar engine is faster (no array overhead)


def _check_system(S: Any):

    if not isinstance(S, System):
        raise InvalidInput(f"simulate: S must be an nnverify.loop.system.System, got {type(S).__name__}")
    return S


def _check_problem(S: Any, problem: Any) -> str:
    if problem not in ("consensus", "formation"):
        raise InvalidInput(f"simulate: problem must be 'consensus' or 'formation', got {problem!r}")
    if problem == "formation" and S.distances is None:
        raise InvalidInput(f"{S.label}: problem 'formation' needs desired 'distances' (one per edge)")
    return problem


def _check_time(value: Any, name: str, *, allow_inf: bool) -> float:
    if isinstance(value, bool):
        raise InvalidInput(f"simulate: {name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"simulate: {name} must be a number, got {value!r}") from None
    if math.isnan(v) or v <= 0 or (math.isinf(v) and not allow_inf):
        raise InvalidInput(f"simulate: {name} must be {'> 0' if allow_inf else 'finite and > 0'}, got {value!r}")
    return v


def initial_state(S: Any, x0: Any, rng: Any) -> tuple[np.ndarray, tuple | None, int | None]:
    """(float x0, exact x0 or None, seed or None) following :func:`simulate`'s rules."""

    N, m = S.n_agents, S.dimension
    seed = None
    if x0 is None:
        if S.x0 is not None:
            return np.array(S.x0, dtype=float), S.x0_exact, None
        if rng is None:
            rng = 0
        if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
            seed = int(rng)
        elif not isinstance(rng, np.random.Generator):
            raise InvalidInput(f"simulate: rng must be a numpy Generator, an int seed or None, got {type(rng).__name__}")
        gen = np.random.default_rng(rng)
        return gen.standard_normal((N, m)), None, seed
    if isinstance(x0, np.ndarray) and x0.dtype.kind == "f":
        arr = x0
        xe = None
    else:
        try:
            xe = exact_state(S, x0, name="x0")
        except InvalidInput:
            xe = None
        arr = x0
    try:
        xf = np.array(arr, dtype=float)
    except (TypeError, ValueError):
        if xe is None:
            raise InvalidInput(f"simulate: x0 must be N = {N} points of dimension {m}") from None

        xf = np.array([[to_float(c) for c in row] for row in xe], dtype=float)
    if xf.shape != (N, m):
        raise InvalidInput(f"simulate: x0 must have shape (N, m) = ({N}, {m}) for {S.label}, got {xf.shape}")
    if not np.all(np.isfinite(xf)):
        raise InvalidInput("simulate: x0 contains NaN or infinite entries")
    return xf, xe, None


def _rational(c: Any) -> tuple[Any, bool]:
    """fmpq for c (exactly if rational, else its float's binary value) and a 'rationalised' flag."""
    if isinstance(c, flint.fmpq):
        return c, False
    if isinstance(c, (int, Fraction)) and not isinstance(c, bool):
        return to_fmpq(c), False
    if isinstance(c, float):
        return fmpq_from_float(c), False
    v = to_exact(c)
    if isinstance(v, flint.fmpq):
        return v, False
    return fmpq_from_float(to_float(v)), True


def _exact_rows(U: Any) -> list[list[Any]]:
    """U's actions as exact scalars: fmpq, or elements of U's number field (floats: binary values)."""
    if U.arithmetic == "rational" or U.exact_points is None:
        return U.exact_rational_points()
    return U.field_points()


def _one_field(groups: list[list[Any]]) -> list[list[Any]] | None:
    """The groups' values lifted into ONE number field Q(theta) (rationals stay fmpq), or None.

    None when some value is transcendental (a TransReal: its zero test may be undecidable, so
    the event loop cannot run on it) or no common field exists within the degree limit.
    """
    flat = [to_exact(c) for g in groups for c in g]
    if any(isinstance(v, TransReal) for v in flat):
        return None
    flat = unify(flat)  # one minimal polynomial for the whole run: ties are exact residue tests
    if any(isinstance(v, TransReal) for v in flat):
        return None
    out, k = [], 0
    for g in groups:
        out.append(flat[k:k + len(g)])
        k += len(g)
    return out


def exact_data(S: Any, problem: str, xe: Any, xf: np.ndarray) -> tuple[Model, list[list[Any]], bool]:
    """(model, x_init, rationalised) of an exact event run.

    Consensus: actions, x0 (and nothing else) in one number field Q(theta) of the system's
    constants: every tie in phi and every event time (a linear equation) exact, nothing rounded.
    Formation (cubic event equations, roots certified in fmpq) and transcendental data: the
    irrational values are replaced by their binary floats and the run is flagged rationalised.
    """
    formation = problem == "formation"
    acts = [_exact_rows(U) for U in S.action_sets]
    if xe is not None:
        x0 = [list(row) for row in xe]
    else:
        x0 = [[fmpq_from_float(float(c)) for c in row] for row in xf]
    d2 = list(S.distances_squared_exact) if formation else []
    N, m = S.n_agents, S.dimension
    groups = [[c for row in rows for c in row] for rows in acts] + [[c for row in x0 for c in row], d2]
    lifted = None if formation else _one_field(groups)
    rationalised = False
    if lifted is None:  # rationalise: exact rationals kept, irrational values -> binary floats
        conv = [[_rational(c) for c in g] for g in groups]
        rationalised = any(f for g in conv for _, f in g)
        lifted = [[v for v, _ in g] for g in conv]
    sets = []
    for U, vals in zip(S.action_sets, lifted[:len(acts)]):
        sets.append([tuple(vals[r * m:(r + 1) * m]) for r in range(U.size)])
    xv = lifted[len(acts)]
    x_init = [list(xv[i * m:(i + 1) * m]) for i in range(N)]
    model = Model(N, m, S.graph.edges, sets, lifted[-1] if formation else None, exact=True, zero=flint.fmpq(0))
    return model, x_init, rationalised


def build_model(S: Any, problem: str, *, exact: bool):
    """The float Model (exact=False) or the exact one with the system's own x0 (see exact_data)."""
    if not exact:
        formation = problem == "formation"
        acts = [[tuple(float(c) for c in row) for row in U.points] for U in S.action_sets]
        d2 = [float(d) ** 2 for d in S.distances] if formation else None
        return Model(S.n_agents, S.dimension, S.graph.edges, acts, d2, exact=False, zero=0.0), False
    xf = np.zeros((S.n_agents, S.dimension)) if S.x0 is None else np.array(S.x0, dtype=float)
    model, _, rationalised = exact_data(S, problem, S.x0_exact, xf)
    return model, rationalised


def run_simulation(S: Any, x0: Any, *, problem: str, method: str, t_end: Any, step: Any, rng: Any,
                   exact: bool, max_events: int, atol: Any, time_atol: Any, slide_step: float,
                   record_every: int, engine: str = "auto", validated: bool = False):
    S = _check_system(S)
    problem = _check_problem(S, problem)
    if method not in ("event", "sampled"):
        raise InvalidInput(f"simulate: method must be 'event' or 'sampled', got {method!r}")
    if engine not in ("auto", "sparse", "queue", "dense"):
        raise InvalidInput(f"simulate: engine must be 'auto', 'sparse', 'queue' or 'dense', got {engine!r}")
    if engine in ("sparse", "queue") and (method != "event" or problem != "consensus"):
        raise InvalidInput(f"simulate: engine {engine!r} is an event-driven consensus simulator "
                           f"(got method {method!r}, problem {problem!r})")

    T = DEFAULT_T_END if t_end is None else _check_time(t_end, "t_end", allow_inf=(method == "event"))
    if not isinstance(max_events, (int, np.integer)) or isinstance(max_events, bool) or max_events < 1:
        raise InvalidInput(f"simulate: max_events must be a positive int, got {max_events!r}")
    if not isinstance(exact, bool):
        raise InvalidInput(f"simulate: exact must be True or False, got {exact!r}")
    xf, xe, seed = initial_state(S, x0, rng)
    if method == "sampled":
        if step is None:
            raise InvalidInput("simulate: method 'sampled' needs step h > 0")
        h = _check_time(step, "step", allow_inf=False)
        if exact:
            raise InvalidInput("simulate: exact=True is available for method 'event' only")
        if not isinstance(record_every, (int, np.integer)) or record_every < 1:
            raise InvalidInput(f"simulate: record_every must be a positive int, got {record_every!r}")

        return sampled_single(S, xf, problem=problem, step=h, t_end=T, seed=seed,
                              atol=tolerances.resolve(atol, "tie_atol"), record_every=int(record_every))
    if step is not None:
        raise InvalidInput("simulate: step is only used with method 'sampled'")
    if not isinstance(validated, bool):
        raise InvalidInput(f"simulate: validated must be True or False, got {validated!r}")
    if validated and (problem != "formation" or exact):
        raise InvalidInput("simulate: validated=True is for problem 'formation' in float event mode "
                           "(consensus runs are exact with exact=True)")
    ss = _check_time(slide_step, "slide_step", allow_inf=False)

    if exact:
        model, x_init, rationalised = exact_data(S, problem, xe, xf)
        T_model: Any = None
        if math.isfinite(T):  # an exact rational t_end is kept exactly, a float as its binary value
            T_model = to_fmpq(t_end) if isinstance(t_end, (flint.fmpq, int, Fraction)) else _rational(T)[0]
    else:
        model, rationalised = build_model(S, problem, exact=False)
        x_init = xf.tolist()
        T_model = T if math.isfinite(T) else None
    # consensus in exact mode decides every tie exactly; formation event times are irrational
    # (rounded to 2^-200), so exact formation runs keep the float tie tolerances (in fmpq)
    exact_ties = exact and problem == "consensus"
    opts = EventOptions(
        t_end=T_model, max_events=int(max_events),
        tie_atol=0.0 if exact_ties else tolerances.resolve(atol, "tie_atol"),
        geometry_atol=0.0 if exact_ties else tolerances.get("geometry_atol"),
        time_atol=0.0 if exact_ties else tolerances.resolve(time_atol, "event_time_atol"),
        slide_step=ss, slide_max_steps=200000,
    )
    if problem == "consensus" and engine == "queue":
        trace = run_queue(model, x_init, opts)
        return assemble_sparse(S, problem, model, trace, T, seed=seed, rationalised=rationalised)
    if problem == "consensus" and (engine == "sparse" or (engine == "auto" and S.n_agents >= SPARSE_MIN_AGENTS)):
        trace = run_sparse(model, x_init, opts)
        return assemble_sparse(S, problem, model, trace, T, seed=seed, rationalised=rationalised)
    trace = run(model, x_init, opts)
    if validated:
        _validate(model, x_init, trace, T_model)

    return assemble(S, problem, model, trace, T, seed=seed, rationalised=rationalised)


def _validate(model: Model, x_init: list, trace: Any, T_model: Any) -> None:
    """Replace the float run's certified flag by the ball-arithmetic replay's verdict."""
    rep = replay(model, x_init, trace, T_model)
    trace.validation = rep
    trace.certified = rep.certified and trace.status in ("psi", "t_end")
    if not trace.certified:
        why = rep.reason or f"the run ended with status {trace.status!r}"
        trace.message = (trace.message + "; " if trace.message else "") + f"not certified: {why}"
