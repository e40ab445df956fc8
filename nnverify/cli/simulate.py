"""``nnverify simulate``: simulate the nearest-neighbor closed loop (SPEC section 4).

Initial state: ``--x0 FILE`` (a JSON list of N points, or an object with an ``x0`` list; SPEC
number semantics), else ``--seed S`` (x0_i ~ N(0, I_m) i.i.d.), else the system file's ``x0``,
else the default seed 0.  Exit 0 when the simulation ran; 1 when it was cut short by the
Zeno guard (``--max-events``); 2 on bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, fmt, show_progress
from nnverify.errors import InvalidInput
from nnverify.geometry.actionset import read_json_file
from nnverify.loop.sim_plot import check_plot_path, plot_trajectories
from nnverify.loop.simulation import DEFAULT_SEED, DEFAULT_T_END, simulate
from nnverify.loop.system import load_system
from nnverify.numbers.exact import parse_coordinate
from nnverify.progress import phase

#: Most sampling periods ``--method sampled`` will run (t_end / step); each is recorded.
MAX_SAMPLED_STEPS = 1_000_000


def add_parser(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``nnverify simulate``."""
    parser.add_argument("system", metavar="SYSTEM", help="system file (SPEC section 3)")
    parser.add_argument("--problem", choices=("consensus", "formation"), default="consensus")
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--x0", metavar="FILE", help="initial state: JSON list of N points or {\"x0\": [...]}")
    src.add_argument("--seed", type=int, metavar="S", help="draw a random initial state x0_i ~ N(0, I) with this seed (default: the file's x0, "
                          "else seed 0)")
    parser.add_argument("--t-end", type=float, default=None, metavar="T", help="final time (default 100)")
    parser.add_argument("--method", choices=("event", "sampled"), default="event",
                        help="exact event-driven Krasovskii solution (default) or zero-order hold")
    parser.add_argument("--step", type=float, default=None, metavar="h", help="sampling period (sampled method)")
    parser.add_argument("--exact", action="store_true", help="event method in exact arithmetic (rationals, or the number field of algebraic data)")
    parser.add_argument("--max-events", type=int, default=20000, metavar="K", help="Zeno guard (default 20000)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--plot", metavar="PNG", help="draw the trajectories with the actions taken")


def _load_x0(path: str, n: int, m: int) -> Any:

    data = read_json_file(path)
    if isinstance(data, dict):
        if "x0" not in data:
            raise InvalidInput(f"{path}: expected a list of {n} points or an object with an 'x0' list")
        data = data["x0"]
    if not isinstance(data, list) or len(data) != n:
        got = f"{len(data)} entries" if isinstance(data, list) else type(data).__name__
        raise InvalidInput(f"{path}: x0 must be a list of N = {n} points of dimension {m}, got {got}")
    for i, p in enumerate(data):
        if not isinstance(p, list) or len(p) != m:
            raise InvalidInput(f"{path}: x0[{i}] must be a list of {m} coordinates")

    return [[parse_coordinate(c, where=f"{path}: x0[{i}][{j}]") for j, c in enumerate(p)] for i, p in enumerate(data)]


def run(args: argparse.Namespace) -> int:
    """Run the simulation and report it (human-readable or ``--json``)."""
    if args.plot:
        check_plot_path(args.plot)  # before any work: a wrong suffix must not cost a simulation
    S = load_system(args.system)
    if args.plot and S.dimension not in (1, 2):
        raise InvalidInput(f"--plot: trajectories can be drawn for m = 1 or 2, {S.label} has m = {S.dimension}")
    if args.t_end is not None and not (args.t_end > 0 and math.isfinite(args.t_end)):
        raise InvalidInput(f"--t-end must be finite and > 0, got {args.t_end}")
    if args.method == "sampled" and args.step is None:
        raise InvalidInput("--method sampled needs --step h (the sampling period)")
    if args.method == "event" and args.step is not None:
        raise InvalidInput("--step is only used with --method sampled")
    if args.step is not None and not (args.step > 0 and math.isfinite(args.step)):
        raise InvalidInput(f"--step must be finite and > 0, got {args.step}")
    if args.step is not None:
        steps = (DEFAULT_T_END if args.t_end is None else args.t_end) / args.step
        if not steps <= MAX_SAMPLED_STEPS:
            raise InvalidInput(f"--step {args.step:g}: the horizon would take {steps:.3g} sampling periods; at most "
                               f"{MAX_SAMPLED_STEPS:,} are allowed (use a larger --step or a shorter --t-end)")
    if args.exact and args.method != "event":
        raise InvalidInput("--exact needs --method event")
    if args.max_events < 1:
        raise InvalidInput(f"--max-events must be >= 1, got {args.max_events}")
    x0 = None
    rng = None
    if args.x0 is not None:
        x0 = _load_x0(args.x0, S.n_agents, S.dimension)
    elif args.seed is not None:
        if args.seed < 0:
            raise InvalidInput(f"--seed must be a non-negative integer, got {args.seed}")
        rng = args.seed
    elif S.x0 is None:
        rng = DEFAULT_SEED
    if rng is not None:  # same rule as simulate(): x0_i ~ N(0, I_m) i.i.d.
        import numpy as np

        x0 = np.random.default_rng(rng).standard_normal((S.n_agents, S.dimension))
    with phase(f"simulate: {args.problem} ({args.method})", enabled=show_progress(args)):
        res = simulate(S, x0, problem=args.problem, method=args.method, t_end=args.t_end, step=args.step,
                       exact=args.exact, max_events=args.max_events)
    res.seed = rng
    if args.plot:
        _plot(res, S, args.plot)
    payload = res.as_json()
    if args.json:
        emit_json(payload)
    else:
        w = sys.stdout.write
        w(f"{S.label}: {args.problem} ({args.method}), N = {S.n_agents}, m = {S.dimension}\n")
        w(f"  status: {res.status}" + (f" at t = {fmt(res.t_reached)}" if res.reached_psi else "") + "\n")
        w(f"  final error: {fmt(res.final_error)}   max error: {fmt(res.max_error)}\n")
        w(f"  switches: {res.switches}   sliding intervals: {res.sliding_intervals}   events: {res.n_events}\n")
        if res.message:
            w(f"  note: {res.message}\n")
        if args.plot:
            w(f"  plot written to {args.plot}\n")
    return EXIT_FAILS if res.status == "max_events" else EXIT_OK


def _plot(res: Any, S: Any, path: str) -> None:

    plot_trajectories(res, S, path)
