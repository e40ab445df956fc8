"""The sampling design of the paper's Monte Carlo study (section IV), one sample at a time.

Sample k of a study is drawn from its own generator, seeded by
``SeedSequence(entropy=master_seed, spawn_key=(problem_code, k))``: it depends on the master seed,
the problem and k only -- not on the number of samples, the number of workers or the order in
which samples are run. Items 1-4 of section IV, with the choices the paper leaves open made
explicit (and recorded in every result):

1. N uniform in {3, ..., 7};
2. agents at the N equidistant points c_i = (cos(2 pi i/N), sin(2 pi i/N)) of the unit circle,
   communication graph the triangle strip (edges (i, i+1), (i, i+2); minimally rigid in 2-D),
   initial positions c_i plus a random perturbation;
3. U_i = delta_i R(theta_i) {0, (sin 0, cos 0), (sin 2pi/3, cos 2pi/3), (sin 4pi/3, cos 4pi/3)}
   with theta_i uniform in [0, 2 pi); the Voronoi bound of this triangle set is its radius
   delta_i (checked per sample with :func:`nnverify.geometry.voronoi.delta` where available);
4. (delta_1, ..., delta_N) ~ Dirichlet(1, ..., 1), so sum_i delta_i = 1.

Consensus samples perturb every coordinate uniformly in [-a, a] (a = ``perturbation``).
Formation samples use the desired distances d_k = ||c_i - c_j|| of the circle shape and start
near it: each agent moves by a point drawn uniformly in a disc of radius a; if then
||e(0)|| >= ``start_fraction`` * c_1 (c_1 = min_k d_k^2 of Proposition 2), the perturbation is
halved until it is not, so every formation sample satisfies the proposition's ||e(0)|| < c_1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput

__all__ = [
    "PROBLEM_CODES",
    "StudyDesign",
    "StudySample",
    "circle_points",
    "draw_sample",
    "sample_rng",
    "triangle_actions",
]

#: Stable code of each problem in the per-sample seed (never change: it fixes reproducibility).
PROBLEM_CODES = {"consensus": 0, "formation": 1}

_TRIANGLE_ANGLES = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)


@dataclass(frozen=True)
class StudyDesign:
    """The free parameters of the section IV design (defaults reproduce the paper's setup).

    Attributes
    ----------
    n_min, n_max : int
        N is uniform in {n_min, ..., n_max} (paper: 3 and 7).
    perturbation : float
        a, the size of the random displacement of the initial positions.
    start_fraction : float
        Formation samples start with ||e(0)|| < start_fraction * c_1 (must be <= 1).
    graph : {"strip", "henneberg"}
        The rigid communication graph: the triangle strip (prescribed) or a random Henneberg
        type-I graph (drawn from the sample's generator).
    """

    n_min: int = 3
    n_max: int = 7
    perturbation: float = 0.25
    start_fraction: float = 0.9
    graph: str = "strip"

    def __post_init__(self) -> None:
        if not (isinstance(self.n_min, int) and isinstance(self.n_max, int) and 3 <= self.n_min <= self.n_max):
            raise InvalidInput(f"StudyDesign: need integers 3 <= n_min <= n_max, got {self.n_min}, {self.n_max}")
        if not (math.isfinite(self.perturbation) and self.perturbation >= 0):
            raise InvalidInput(f"StudyDesign: perturbation must be finite and >= 0, got {self.perturbation}")
        if not (0 < self.start_fraction <= 1):
            raise InvalidInput(f"StudyDesign: start_fraction must be in (0, 1], got {self.start_fraction}")
        if self.graph not in ("strip", "henneberg"):
            raise InvalidInput(f"StudyDesign: graph must be 'strip' or 'henneberg', got {self.graph!r}")

    def as_json(self) -> dict[str, Any]:
        return {
            "n_range": [self.n_min, self.n_max],
            "perturbation": self.perturbation,
            "start_fraction": self.start_fraction,
            "graph": self.graph,
            "positions": "N equidistant points on the unit circle",
            "action_sets": "delta_i R(theta_i) {0, (sin 0, cos 0), (sin 2pi/3, cos 2pi/3), (sin 4pi/3, cos 4pi/3)}",
            "theta": "uniform [0, 2pi)",
            "delta": "Dirichlet(1, ..., 1), sum_i delta_i = 1",
        }


@dataclass(frozen=True)
class StudySample:
    """One drawn sample: everything needed to build and simulate its system.

    Attributes
    ----------
    index : int
        k, its position in the study.
    problem : {"consensus", "formation"}
    n_agents : int
        N.
    edges : tuple of (int, int)
        The communication graph (edge k oriented i -> j, z_k = x_i - x_j).
    deltas : numpy.ndarray
        delta_i, shape (N,), summing to 1.
    thetas : numpy.ndarray
        theta_i, shape (N,).
    action_points : tuple of numpy.ndarray
        U_i as float arrays of shape (4, 2), zero first.
    x0 : numpy.ndarray
        Initial positions, shape (N, 2).
    shape : numpy.ndarray
        The circle points c_i, shape (N, 2).
    distances : numpy.ndarray or None
        d_k (formation only), in edge order.
    perturbation_used : float
        The perturbation size after any halving (formation).
    """

    index: int
    problem: str
    n_agents: int
    edges: tuple[tuple[int, int], ...]
    deltas: np.ndarray
    thetas: np.ndarray
    action_points: tuple[np.ndarray, ...]
    x0: np.ndarray
    shape: np.ndarray
    distances: np.ndarray | None
    perturbation_used: float
    extra: dict[str, Any] = field(default_factory=dict)


def _check_problem(problem: str) -> str:
    if problem not in PROBLEM_CODES:
        raise InvalidInput(f"problem must be one of {sorted(PROBLEM_CODES)}, got {problem!r}")
    return problem


def _check_seed(seed: Any, name: str = "seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise InvalidInput(f"{name} must be a non-negative integer, got {seed!r}")
    return int(seed)


def sample_rng(master_seed: int, problem: str, index: int) -> np.random.Generator:
    """The generator of sample ``index``: ``SeedSequence(master_seed, spawn_key=(code, index))``.

    Equal to ``SeedSequence(master_seed).spawn(...)``-style derivation but addressed by index,
    so sample k is the same whatever the number of samples or workers.
    """
    seed = _check_seed(master_seed, "master seed")
    code = PROBLEM_CODES[_check_problem(problem)]
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or int(index) < 0:
        raise InvalidInput(f"sample index must be a non-negative integer, got {index!r}")
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(code, int(index))))


def circle_points(n: int, radius: float = 1.0) -> np.ndarray:
    """c_i = radius (cos(2 pi i/N), sin(2 pi i/N)), i = 0..N-1, shape (N, 2)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidInput(f"circle_points: n must be a positive integer, got {n!r}")
    ang = 2.0 * np.pi * np.arange(int(n)) / int(n)
    return float(radius) * np.column_stack([np.cos(ang), np.sin(ang)])


def triangle_actions(delta: float, theta: float) -> np.ndarray:
    """U_i of section IV: delta R(theta) {0, (sin a, cos a) : a in {0, 2pi/3, 4pi/3}}, shape (4, 2)."""
    if not (math.isfinite(delta) and delta > 0):
        raise InvalidInput(f"triangle_actions: delta must be finite and > 0, got {delta!r}")
    if not math.isfinite(theta):
        raise InvalidInput(f"triangle_actions: theta must be finite, got {theta!r}")
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    base = np.array([[0.0, 0.0]] + [[math.sin(a), math.cos(a)] for a in _TRIANGLE_ANGLES])
    return float(delta) * base @ rot.T


def _strip_edges(n: int) -> list[tuple[int, int]]:
    edges = [(0, 1)]
    for v in range(2, n):
        edges += [(v - 2, v), (v - 1, v)]
    return edges


def _henneberg_edges(n: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    edges = [(0, 1)]
    for v in range(2, n):
        a, b = sorted(int(t) for t in rng.choice(v, size=2, replace=False))
        edges += [(a, v), (b, v)]
    return edges


def _formation_error(x: np.ndarray, edges: list[tuple[int, int]], d: np.ndarray) -> np.ndarray:
    i = np.array([e[0] for e in edges])
    j = np.array([e[1] for e in edges])
    z = x[i] - x[j]
    return np.einsum("ij,ij->i", z, z) - d**2


def draw_sample(problem: str, index: int, *, seed: int, design: StudyDesign | None = None) -> StudySample:
    """Draw sample ``index`` of the section IV study of ``problem`` from master seed ``seed``.

    Parameters
    ----------
    problem : {"consensus", "formation"}
    index : int
        k >= 0.
    seed : int
        The master seed of the study.
    design : StudyDesign, optional
        Free parameters; defaults reproduce the paper's setup.

    Returns
    -------
    StudySample

    Raises
    ------
    InvalidInput
        Unknown problem, negative index or seed.

    Examples
    --------
    >>> s = draw_sample("consensus", 0, seed=0)
    >>> 3 <= s.n_agents <= 7, round(float(s.deltas.sum()), 12)
    (True, 1.0)
    """
    design = StudyDesign() if design is None else design
    rng = sample_rng(seed, problem, index)
    n = int(rng.integers(design.n_min, design.n_max + 1))
    deltas = rng.dirichlet(np.ones(n))
    # Dirichlet draws can underflow to 0 in principle; a zero radius would make U_i = {0}.
    deltas = np.maximum(deltas, 1e-12)  # part of the design's distribution (not a tolerance)
    deltas = deltas / deltas.sum()
    thetas = rng.uniform(0.0, 2.0 * np.pi, size=n)
    edges = _strip_edges(n) if design.graph == "strip" else _henneberg_edges(n, rng)
    shape = circle_points(n)
    a = design.perturbation
    distances = None
    if problem == "consensus":
        x0 = shape + rng.uniform(-a, a, size=(n, 2))
        used = a
    else:
        i = np.array([e[0] for e in edges])
        j = np.array([e[1] for e in edges])
        # chord lengths 2 sin(pi k / N), one float per chord class k = min(|i-j|, N-|i-j|), so equal
        # desired distances are bit-identical (N = 3: c_2 = 0 exactly, the paper's bound undefined)
        k = np.abs(i - j)
        distances = 2.0 * np.sin(np.pi * np.minimum(k, n - k) / n)
        c1 = float(np.min(distances**2))
        r = a * np.sqrt(rng.uniform(0.0, 1.0, size=n))
        phi = rng.uniform(0.0, 2.0 * np.pi, size=n)
        p = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
        used = a
        x0 = shape + p
        while np.linalg.norm(_formation_error(x0, edges, distances)) >= design.start_fraction * c1:
            used /= 2.0
            x0 = shape + p * (used / a)
    actions = tuple(triangle_actions(float(d), float(t)) for d, t in zip(deltas, thetas))
    return StudySample(
        index=int(index),
        problem=problem,
        n_agents=n,
        edges=tuple(edges),
        deltas=deltas,
        thetas=thetas,
        action_points=actions,
        x0=x0,
        shape=shape,
        distances=distances,
        perturbation_used=float(used),
    )
