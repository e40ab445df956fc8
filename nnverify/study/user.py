"""A user's system as the source of a Monte Carlo study (random initial states around its x0)."""

from __future__ import annotations

import math
from typing import Any
import numpy as np
from nnverify.tolerances import NEWTON_RTOL, REALISATION_STOP_RTOL
from nnverify.study.design import PROBLEM_CODES
from nnverify.study.sample import UserSource
from nnverify.errors import InvalidInput
from nnverify.loop.system import System, formation_error
from nnverify.geometry.voronoi import delta



def user_source(system: Any, problem: str, *, seed: int = 0, scale: float | None = None) -> UserSource:
    """Random-initial-state source for a user's :class:`~nnverify.loop.system.System`.

    Consensus samples start at the file's ``x0`` (or 0) plus a uniform perturbation in
    [-a, a]^(N m), a = ``scale`` (default: 1, or the spread of ``x0``). Formation samples start
    near a realisation of the desired distances (the file's ``x0`` if ||e(x0)|| < c_1/2, else a
    least-squares realisation found from a seeded random start), perturbed per agent and halved
    until ||e(0)|| < 0.9 c_1, the region where Proposition 2 claims to apply.

    Raises
    ------
    InvalidInput
        Formation without distances, distances that cannot be realised, a bad scale.
    """

    if not isinstance(system, System):
        raise InvalidInput(f"user_source: expected an nnverify System, got {type(system).__name__}")
    if problem not in PROBLEM_CODES:
        raise InvalidInput(f"problem must be one of {sorted(PROBLEM_CODES)}, got {problem!r}")
    def delta_or_nan(U: Any) -> float:
        try:
            return float(delta(U, exact=False, certify=False).value)
        except InvalidInput:  # (A1) fails: the cell is unbounded; the study still simulates
            return math.nan

    deltas = tuple(delta_or_nan(U) for U in system.action_sets)
    n, m = system.n_agents, system.dimension
    x_file = None if system.x0 is None else np.asarray(system.x0, dtype=float)
    if problem == "consensus":
        base = np.zeros((n, m)) if x_file is None else x_file
        if scale is None:
            spread = 0.0 if x_file is None else float(np.ptp(x_file))
            scale = max(1.0, 0.25 * spread)
    else:
        if system.distances is None:
            raise InvalidInput(f"{system.label}: a formation study needs 'distances' in the system file")
        d2 = np.asarray(system.distances, dtype=float) ** 2
        c1 = float(d2.min())
        if x_file is not None and np.linalg.norm(formation_error(system, x_file)) < 0.5 * c1:
            base = x_file
        else:
            base = _realise(system, seed)
        if scale is None:
            scale = 0.25 * float(np.sqrt(c1))
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidInput(f"user_source: scale must be finite and > 0, got {scale!r}")
    return UserSource(system=system, base=np.asarray(base, dtype=float), scale=float(scale), deltas=deltas)


def _realise(system: Any, seed: int) -> np.ndarray:
    """x with e(x) ~ 0 by least squares from seeded random starts (formation, no usable x0)."""
    from scipy.optimize import least_squares


    n, m = system.n_agents, system.dimension
    d = np.asarray(system.distances, dtype=float)
    c1 = float(np.min(d**2))
    rng = np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(99,)))
    best = None
    for _ in range(20):
        x = rng.normal(scale=float(d.mean()), size=n * m)
        sol = least_squares(lambda v: formation_error(system, v.reshape(n, m)), x, xtol=NEWTON_RTOL, ftol=NEWTON_RTOL,
                            gtol=NEWTON_RTOL)
        err = float(np.linalg.norm(sol.fun))
        if best is None or err < best[0]:
            best = (err, sol.x.reshape(n, m))
        if err < REALISATION_STOP_RTOL * max(1.0, c1):
            break
    assert best is not None
    if best[0] >= 0.5 * c1:
        raise InvalidInput(
            f"{system.label}: the desired distances could not be realised in R^{m} "
            f"(best ||e|| = {best[0]:.3g} >= c_1/2 = {0.5 * c1:.3g}); give an x0 near the desired shape"
        )
    return best[1] - best[1].mean(axis=0)
