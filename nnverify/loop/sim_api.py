"""Input validation, model construction and result assembly for nnverify.loop.simulation (private)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nnverify import tolerances
from nnverify.errors import InvalidInput
from nnverify.loop._types import System
from nnverify.loop.system_exact import exact_state
from nnverify.numbers.exact import fmpq_from_float, to_float
from nnverify.loop.sim_core import Model
from nnverify.loop._results import DEFAULT_T_END
from nnverify.loop.sim_events import EventOptions, run
from nnverify.loop.sim_result import assemble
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
    import flint


    if isinstance(c, flint.fmpq):
        return c, False
    if isinstance(c, int):
        return flint.fmpq(c), False
    if isinstance(c, float):
        return fmpq_from_float(c), False
    try:
        import sympy as sp

        e = sp.nsimplify(c) if not isinstance(c, sp.Basic) else c
        if e.is_Rational:
            return flint.fmpq(int(e.p), int(e.q)), False
    except Exception:  # noqa: BLE001 - not a sympy rational: fall back to its float image
        pass
    return fmpq_from_float(to_float(c)), True


def build_model(S: Any, problem: str, *, exact: bool):

    formation = problem == "formation"
    rationalised = False
    if not exact:
        acts = [[tuple(float(c) for c in row) for row in U.points] for U in S.action_sets]
        d2 = [float(d) ** 2 for d in S.distances] if formation else None
        return Model(S.n_agents, S.dimension, S.graph.edges, acts, d2, exact=False, zero=0.0), False
    import flint

    acts = []
    for U in S.action_sets:
        if U.arithmetic == "rational":
            rows = [tuple(flint.fmpq(c) for c in row) for row in U.exact_rational_points()]
        else:
            rows = []
            for r, row in enumerate(U.points):
                if U.exact_points is not None and U.arithmetic == "algebraic":
                    conv = [_rational(c) for c in U.exact_points[r]]
                    rationalised |= any(f for _, f in conv)
                    rows.append(tuple(v for v, _ in conv))
                else:
                    rows.append(tuple(_rational(float(c))[0] for c in row))
        acts.append(rows)
    d2 = None
    if formation:
        d2 = []
        for v in S.distances_squared_exact:
            q, f = _rational(v)
            rationalised |= f
            d2.append(q)
    return Model(S.n_agents, S.dimension, S.graph.edges, acts, d2, exact=True, zero=flint.fmpq(0)), rationalised


def run_simulation(S: Any, x0: Any, *, problem: str, method: str, t_end: Any, step: Any, rng: Any,
                   exact: bool, max_events: int, atol: Any, time_atol: Any, slide_step: float,
                   record_every: int, engine: str = "auto", validated: bool = False):
    S = _check_system(S)
    problem = _check_problem(S, problem)
    if method not in ("event", "sampled"):
        raise InvalidInput(f"simulate: method must be 'event' or 'sampled', got {method!r}")
    if engine not in ("auto", "sparse", "dense"):
        raise InvalidInput(f"simulate: engine must be 'auto', 'sparse' or 'dense', got {engine!r}")
    if engine == "sparse" and (method != "event" or problem != "consensus"):
        raise InvalidInput("simulate: engine 'sparse' is the event-driven consensus simulator "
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

    model, rationalised = build_model(S, problem, exact=exact)
    if exact:
        if xe is not None:
            x_init = [[_rational(c)[0] for c in row] for row in xe]
            rationalised |= any(_rational(c)[1] for row in xe for c in row)
        else:
            x_init = [[_rational(float(c))[0] for c in row] for row in xf]
        T_model: Any = _rational(T)[0] if math.isfinite(T) else None
    else:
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
