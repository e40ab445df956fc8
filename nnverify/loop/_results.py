"""Result types of the simulation (the bottom of :mod:`nnverify.loop`, beside :mod:`._types`): sliding intervals, simulation results."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal
import numpy as np
from nnverify import __version__
from nnverify.errors import InvalidInput
from nnverify.loop.sim_plot import draw_error, draw_phase



DEFAULT_T_END = 100.0
"""Default final time T of :func:`simulate` (event mode usually stops earlier, in Psi)."""


DEFAULT_SEED = 0
"""Seed of the random initial state when neither x0 nor a seed is given."""


Problem = Literal["consensus", "formation"]


@dataclass(frozen=True)
class SlidingInterval:
    """One sliding episode of one agent: eta_i stays on the surfaces between ``actions``.

    Attributes
    ----------
    agent : int
    actions : tuple of int
        Rows of ``U_i.points`` whose cells meet where agent i slides (card >= 2).
    t_start, t_end : float
    weights_start, weights_end : tuple of float
        Convex weights (same order as ``actions``) at the start and at the end.
    """

    agent: int
    actions: tuple[int, ...]
    t_start: float
    t_end: float
    weights_start: tuple[float, ...]
    weights_end: tuple[float, ...]


@dataclass
class SimulationResult:
    """A simulated trajectory of the nearest-neighbor closed loop.

    Attributes
    ----------
    problem : {"consensus", "formation"}
    method : {"event", "sampled"}
    times : ndarray (K+1,)
        Knot times: events (event mode; plus integration knots on formation sliding arcs) or the
        sampling grid (sampled mode).
    states : ndarray (K+1, N, m)
        x at the knots, time first; x is affine between consecutive knots (event mode, except on
        formation sliding arcs where the knots are integration steps). :attr:`states_time_last`
        (alias :attr:`y`, with :attr:`t` for the times) is the same data with time last,
        shape (N, m, K+1), as python-control and ``scipy.integrate.solve_ivp`` lay it out.
    velocities : ndarray (K, N, m)
        u on each interval.
    supports, weights : list
        Per interval, per agent: the actions used (rows of ``U_i.points``) and their convex
        weights (one action with weight 1 unless sliding).
    actions : ndarray (K, N) of int
        The action per interval and agent, -1 where the agent slides.
    sliding : list of SlidingInterval
    switches : int
        Number of changes of an agent's action (support) between consecutive intervals.
    sliding_intervals : int
        ``len(sliding)`` (event mode); in sampled mode the number of chattering episodes
        (an agent alternating between actions at consecutive samples).
    reached_psi : bool
        Whether the run ended in Psi (every agent's input 0).
    t_reached : float or None
    status : str
        "psi", "t_end", "max_events" (Zeno guard) or "stationary".
    final_state, final_error, max_error
        x at the end, ||z|| (consensus) or ||e|| (formation) at the end, and its maximum over
        the knots (for consensus ||z(t)||^2 is convex on each affine piece, so this is the
        maximum over the whole trajectory).
    exact_times, exact_states : list or None
        Exact knots in exact mode (fmpq, or FieldElem of the run's number field).
    certified : bool
        False when some part was integrated numerically (formation sliding arcs) or sampled.
    rationalised : bool
        True when exact mode replaced irrational data by binary floats (exact formation runs and
        transcendental data only; exact consensus runs on algebraic data stay in Q(theta)).
    seed : int or None
        Seed of the random initial state (None when x0 was given).
    t_end : float
    n_events : int
    message : str
    """

    problem: str
    method: str
    times: np.ndarray
    states: np.ndarray
    velocities: np.ndarray
    supports: list
    weights: list
    actions: np.ndarray
    sliding: list[SlidingInterval]
    switches: int
    sliding_intervals: int
    reached_psi: bool
    t_reached: float | None
    status: str
    final_state: np.ndarray
    final_error: float
    max_error: float
    t_end: float
    n_events: int
    seed: int | None = None
    certified: bool = True
    rationalised: bool = False
    exact_times: list | None = None
    exact_states: list | None = None
    message: str = ""
    validation: Any = None  # formation, validated=True: the ball-arithmetic replay (sim_validate.Replay)
    _system: Any = field(default=None, repr=False)

    def state_at(self, t: Any) -> np.ndarray:
        """x(t) by interpolation between knots (exact on affine pieces); constant after the end.

        Vectorised: a scalar ``t`` gives shape (N, m), an array of times of shape S gives shape
        S + (N, m).
        """
        ts = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(ts)) or np.any(ts < 0):
            raise InvalidInput(f"state_at: times must be finite and >= 0, got {t!r}")
        flat = ts.reshape(-1)
        knots = self.times
        k = np.clip(np.searchsorted(knots, flat, side="right") - 1, 0, max(len(knots) - 2, 0))
        if len(knots) == 1 or self.velocities.shape[0] == 0:
            X = np.broadcast_to(self.states[-1], (flat.size,) + self.states.shape[1:]).copy()
        else:
            dt = (flat - knots[k])[:, None, None]
            X = self.states[k] + dt * self.velocities[k]
            after = flat >= knots[-1]
            X[after] = self.states[-1]
        return X.reshape(ts.shape + self.states.shape[1:])

    @property
    def states_time_last(self) -> np.ndarray:
        """The knots' states with time as the last axis, shape (N, m, K+1) (python-control's
        and ``solve_ivp``'s layout); a read-only view of :attr:`states` (shape (K+1, N, m))."""
        v = np.moveaxis(self.states, 0, -1)
        v.flags.writeable = False
        return v

    @property
    def y(self) -> np.ndarray:
        """Alias of :attr:`states_time_last`: shape (N, m, K+1), time last."""
        return self.states_time_last

    @property
    def t(self) -> np.ndarray:
        """Alias of :attr:`times` (shape (K+1,)), to pair with :attr:`y`."""
        return self.times

    def plot(self, ax: Any = None, kind: str = "phase", **kwargs: Any) -> Any:
        """Draw the run on a matplotlib Axes and return it (no backend is chosen).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; default ``matplotlib.pyplot.gca()`` (the current figure).
        kind : {"phase", "error"}
            "phase": x_i(t) in the plane (m = 2) or against t (m = 1), each piece coloured by
            the action taken, sliding pieces dashed; "error": ||z(t)|| (consensus) or ||e(t)||
            (formation) against t.
        **kwargs
            ``title=`` (both kinds), ``points=`` (error: samples between the knots).
        """
        if kind not in ("phase", "error"):
            raise InvalidInput(f"plot: kind must be 'phase' or 'error', got {kind!r}")
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.gca()
        return draw_phase(self, ax, **kwargs) if kind == "phase" else draw_error(self, ax, **kwargs)

    def to_dataframe(self) -> Any:
        """The knots as a pandas DataFrame: one row per (time, agent), columns ``t``, ``agent``,
        ``x_1`` .. ``x_m``, ``action`` (the action on the interval starting at t; -1 sliding,
        missing at the last knot) and ``error`` (the error norm at t).

        Raises
        ------
        ImportError
            pandas is not installed (it is optional: ``pip install pandas``).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SimulationResult.to_dataframe needs pandas, an optional dependency of "
                              "nnverify: pip install pandas") from None
        K1, n, m = self.states.shape
        acts = np.full((K1, n), -2, dtype=np.int64)
        if self.actions.size:
            acts[: min(K1, self.actions.shape[0])] = self.actions[: K1]
        frame = {"t": np.repeat(self.times, n), "agent": np.tile(np.arange(n), K1)}
        for c in range(m):
            frame[f"x_{c + 1}"] = self.states[:, :, c].reshape(-1)
        frame["action"] = pd.array(np.where(acts.reshape(-1) == -2, pd.NA, acts.reshape(-1)), dtype="Int64")
        frame["error"] = np.repeat(_error_norms(self._system, self.problem, self.states), n) \
            if self._system is not None else np.nan
        return pd.DataFrame(frame)

    def switching_times(self, agent: int | None = None) -> np.ndarray:
        """Times at which ``agent``'s action (support) changes, or any agent's when None.

        Event mode only (``supports`` recorded); includes the arrival in Psi.
        """
        if self.method != "event":
            raise InvalidInput("switching_times: available for method 'event' (sampled runs record actions)")
        n = self.final_state.shape[0]
        if agent is not None and (isinstance(agent, bool) or not isinstance(agent, (int, np.integer))
                                  or not 0 <= agent < n):
            raise InvalidInput(f"switching_times: agent must be an int in [0, {n}), got {agent!r}")
        agents = range(n) if agent is None else [int(agent)]
        sups = list(self.supports)
        if self.reached_psi:
            sups.append(tuple((0,) for _ in range(n)))
        out = [float(self.times[k]) for k in range(1, len(sups))
               if any(sups[k][i] != sups[k - 1][i] for i in agents)]
        return np.array(out)

    def error_at(self, t: float) -> float:
        """||z(t)|| (consensus) or ||e(t)|| (formation)."""
        return float(_error_norms(self._system, self.problem, self.state_at(t)[None])[0])

    def error_curve(self, ts: Any) -> np.ndarray:
        """The error norm at the times ``ts`` (array-like), vectorised."""
        ts = np.asarray(ts, dtype=float)
        if ts.ndim != 1 or not np.all(np.isfinite(ts)) or np.any(ts < 0):
            raise InvalidInput("error_curve: ts must be a 1-D array of finite times >= 0")
        X = self.state_at(ts) if len(ts) else np.zeros((0,) + self.final_state.shape)
        return _error_norms(self._system, self.problem, X)

    def as_json(self) -> dict[str, Any]:
        """The SPEC ``simulate`` JSON keys (plus nothing else)."""

        return {
            "problem": self.problem,
            "method": self.method,
            "seed": self.seed,
            "version": __version__,
            "final_state": self.final_state.tolist(),
            "final_error": float(self.final_error),
            "max_error": float(self.max_error),
            "switches": int(self.switches),
            "sliding_intervals": int(self.sliding_intervals),
            "reached_psi": bool(self.reached_psi),
            "t_reached": None if self.t_reached is None else float(self.t_reached),
            "t_end": float(self.t_end),
        }


@dataclass
class SampledBatchResult:
    """Sampled-data (zero-order hold) simulation of a batch of systems of one shape.

    Attributes
    ----------
    times : ndarray (K+1,)
        k h, k = 0..K.
    errors : ndarray (batch, K+1)
        ||z(t_k)|| (consensus) or ||e(t_k)|| (formation).
    final_state : ndarray (batch, N, m)
    states : ndarray (batch, K'+1, N, m) or None
        Every ``record_every``-th state when requested.
    switches : ndarray (batch,) of int
        Action changes summed over agents.
    reached_psi : ndarray (batch,) of bool
        Every agent's action is 0 at the last sample (then x stays put forever).
    t_reached : ndarray (batch,)
        First sample time with every action 0 (nan when never).
    step, t_end : float
    """

    times: np.ndarray
    errors: np.ndarray
    final_state: np.ndarray
    states: np.ndarray | None
    switches: np.ndarray
    reached_psi: np.ndarray
    t_reached: np.ndarray
    step: float
    t_end: float
    chatter: np.ndarray | None = None


def _error_norms(S: Any, problem: str, X: np.ndarray) -> np.ndarray:
    tails = np.asarray([p for p, _ in S.graph.edges], dtype=int)
    heads = np.asarray([q for _, q in S.graph.edges], dtype=int)
    Z = X[..., tails, :] - X[..., heads, :]
    if problem == "consensus":
        return np.sqrt(np.sum(Z * Z, axis=(-2, -1)))
    d2 = np.asarray(S.distances, dtype=float) ** 2
    E = np.sum(Z * Z, axis=-1) - d2
    return np.sqrt(np.sum(E * E, axis=-1))
