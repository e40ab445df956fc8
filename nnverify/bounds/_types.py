"""Result types of the worst-case engines (bottom of :mod:`nnverify.bounds`; no engine imports)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["BnbOutcome", "CertifiedWitness", "EnumerationResult", "SampledDataBound"]


@dataclass(frozen=True)
class EnumerationResult:
    """Exact max of ||z||^2 over the reduced polytope P by vertex enumeration.

    Attributes
    ----------
    value_sq : flint.fmpq
        max ||z||^2 over Psi, exactly.
    v : list of fmpq
        An exact maximiser (reduced coordinates).
    v_float : ndarray
        Its float image.
    vertices, bases : int
        Feasible bases found, and bases solved.
    """

    value_sq: Any
    v: list
    v_float: np.ndarray
    vertices: int
    bases: int


@dataclass(frozen=True)
class CertifiedWitness:
    """A rational state proven to lie in Psi, with ||z||^2 exactly.

    Attributes
    ----------
    x : list of lists of fmpq
        The state (N x m).
    x_float : ndarray
        Its float image.
    z_sq : flint.fmpq
        ||z||^2 = ||(B^T ⊗ I) x||^2 exactly.
    lower : float
        A float with lower^2 <= z_sq.
    shrink : flint.fmpq
        The factor applied towards consensus to enter Psi (1 if none).
    """

    x: list
    x_float: np.ndarray
    z_sq: Any
    lower: float
    shrink: Any


@dataclass(frozen=True)
class BnbOutcome:
    """Result of branch-and-bound on the SDP bound (counts only, no times).

    Attributes
    ----------
    upper_sq : flint.fmpq
        Largest certified leaf bound (a bound on max ||z||^2 over Psi).
    lower_sq : float
        Best float objective found by the ascents at the nodes.
    best_v : ndarray
        Its reduced point.
    nodes, leaves : int
        Nodes solved (root included) and leaves of the final tree.
    """

    upper_sq: Any
    lower_sq: float
    best_v: np.ndarray
    nodes: int
    leaves: int


@dataclass(frozen=True)
class SampledDataBound:
    """A proven bound on limsup ||error(t)|| of the zero-order-hold loop with period h.

    Attributes
    ----------
    period : float
        h.
    upper : float or None
        The bound (rounded up); None with ``reason`` where no bound is proven.
    method : str
        How it was obtained (see docs/sampled_data.md).
    continuous_upper : float or None
        The continuous-time certified bound the sampled bound starts from (h -> 0 limit).
    details : dict
        The constants of the derivation (plain floats).
    reason : str or None
        Why ``upper`` is None.
    """

    period: float
    upper: float | None
    method: str
    continuous_upper: float | None = None
    details: dict = field(default_factory=dict)
    reason: str | None = None

    def as_json(self) -> dict[str, Any]:
        """SPEC ``sampled_data`` object: period, upper, method, then the derivation's constants."""
        out: dict[str, Any] = {"period": self.period, "upper": self.upper, "method": self.method}
        if self.reason is not None:
            out["reason"] = self.reason
        out["continuous_upper"] = self.continuous_upper
        out.update(self.details)
        return out
