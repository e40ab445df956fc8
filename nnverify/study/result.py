"""The result object of a Monte Carlo study and its exceedance counts (private; re-exported by
:mod:`nnverify.study.montecarlo`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnverify import __version__
from nnverify.errors import InvalidInput
from nnverify.study.sample import SampleOutcome
from nnverify.study.stats import ErrorStatistics, exceedance_counts

__all__ = ["MonteCarloResult", "check_int", "counts", "violations"]


@dataclass
class MonteCarloResult:
    """Outcome of one Monte Carlo study (one problem).

    Attributes
    ----------
    problem : {"consensus", "formation"}
    seed : int
        Master seed.
    samples : int
        K.
    source : str
        "paper" (section IV design) or the user's system file/name.
    times : numpy.ndarray
        The common grid, shape (n,).
    curves : numpy.ndarray
        Error norms on the grid, shape (K, n): ||z(t)|| (consensus) or ||e(t)|| (formation).
    statistics : ErrorStatistics
        Band, envelope and mean of ``curves``.
    outcomes : list of SampleOutcome
        Per-sample numbers, in sample order.
    counts : dict
        Exceedance counts (see :func:`_counts`).
    design : dict
        The design parameters (JSON).
    method : str
        How trajectories were computed.
    workers : int
    seconds : float
        Wall time of the study.
    version : str
    """

    problem: str
    seed: int
    samples: int
    source: str
    times: np.ndarray
    curves: np.ndarray
    statistics: ErrorStatistics
    outcomes: list[SampleOutcome]
    counts: dict[str, Any]
    design: dict[str, Any]
    method: str
    workers: int
    seconds: float
    version: str = __version__
    notes: list[str] = field(default_factory=list)
    validation: dict[str, Any] | None = None
    horizon: float = math.nan
    #: (A, B) when only samples A..B-1 of a larger study were run (a part), else None
    samples_range: tuple[int, int] | None = None

    def column(self, name: str) -> np.ndarray:
        """Per-sample values of an outcome field (``"final_error"``, ``"paper_bound"``, ...)."""
        if not self.outcomes or not hasattr(self.outcomes[0], name):
            raise InvalidInput(f"MonteCarloResult.column: unknown field {name!r}")
        return np.array([np.nan if getattr(o, name) is None else getattr(o, name) for o in self.outcomes],
                        dtype=float)

    @property
    def error_symbol(self) -> str:
        return "||z||" if self.problem == "consensus" else "||e||"

    def as_json(self, *, curves: bool = False, per_sample: bool = True) -> dict[str, Any]:
        """JSON object: seed, samples, version, statistics, counts, per-sample numbers."""
        out: dict[str, Any] = {
            "problem": self.problem,
            "seed": self.seed,
            "samples": self.samples,
            "version": self.version,
            "source": self.source,
            "method": self.method,
            "workers": self.workers,
            "seconds": self.seconds,
            "design": self.design,
            "error": self.error_symbol,
            "counts": self.counts,
            "statistics": self.statistics.as_json(),
            "notes": self.notes,
            "horizon": self.horizon if math.isfinite(self.horizon) else None,
            "validation": self.validation,
        }
        if self.samples_range is not None:
            out["samples_range"] = list(self.samples_range)
        if per_sample:
            out["per_sample"] = [o.as_json() for o in self.outcomes]
        if curves:
            out["curves"] = self.curves.tolist()
        return out


def check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < minimum:
        raise InvalidInput(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def counts(outcomes: list[SampleOutcome]) -> dict[str, Any]:
    """Exceedance counts of the two views (reached by simulation / allowed by Psi)."""

    def col(name: str) -> np.ndarray:
        return np.array([getattr(o, name) for o in outcomes], dtype=float)

    final, paper, corr = col("final_error"), col("paper_bound"), col("corrected_bound")
    undefined = int(np.sum(np.isposinf(paper)))
    paper = np.where(np.isposinf(paper), np.nan, paper)
    lo, hi = col("worst_lower"), col("worst_upper")
    return {
        "samples": len(outcomes),
        "reached_psi": int(sum(o.reached_psi for o in outcomes)),
        "bounds_failed": int(sum(any(n.startswith("bounds failed") for n in o.notes) for o in outcomes)),
        "with_paper_bound": int(np.isfinite(paper).sum()),
        "paper_bound_undefined": undefined,
        "with_corrected_bound": int(np.isfinite(corr).sum()),
        "with_worst_case_lower": int(np.isfinite(lo).sum()),
        "with_worst_case_upper": int(np.isfinite(hi).sum()),
        "final_exceeds_paper": exceedance_counts(final, paper),
        "final_exceeds_corrected": exceedance_counts(final, corr),
        "final_exceeds_worst_upper": exceedance_counts(final, hi),
        "final_exceeds_worst_lower": exceedance_counts(final, lo),
        "worst_lower_exceeds_paper": exceedance_counts(lo, paper),
        "worst_upper_exceeds_paper": exceedance_counts(hi, paper),
        "worst_lower_exceeds_corrected": exceedance_counts(lo, corr),
        "max_final_error": float(np.nanmax(final)) if final.size else None,
        "max_final_over_paper": _max_ratio(final, paper),
        "max_worst_lower_over_paper": _max_ratio(lo, paper),
        "max_final_over_worst_upper": _max_ratio(final, hi),
        "median_final_over_worst_lower": _median_ratio(final, lo),
    }


def _median_ratio(a: np.ndarray, b: np.ndarray) -> float | None:
    ok = np.isfinite(a) & np.isfinite(b) & (b > 1e-12)  # a summary ratio, only over positive bounds (not a tolerance)
    return float(np.median(a[ok] / b[ok])) if np.any(ok) else None


def _max_ratio(a: np.ndarray, b: np.ndarray) -> float | None:
    ok = np.isfinite(a) & np.isfinite(b) & (b > 0)
    return float(np.max(a[ok] / b[ok])) if np.any(ok) else None


def violations(counts: dict[str, Any]) -> list[str]:
    """The exceedance counts that mean 'something does not hold', as readable phrases.

    This is the one rule for what a Monte Carlo study counts as a violation: ``nnverify
    montecarlo`` exits 1 when it returns anything, and the report lists the same phrases.

    Parameters
    ----------
    counts : dict
        :attr:`MonteCarloResult.counts`.

    Returns
    -------
    list of str
        One phrase per non-zero violation count (empty when everything holds).
    """
    keys = {
        "final_exceeds_paper": "final error above the paper's bound",
        "worst_lower_exceeds_paper": "certified worst case above the paper's bound",
        "final_exceeds_corrected": "final error above the corrected bound",
        "final_exceeds_worst_upper": "final error above the certified worst-case upper bound",
        "worst_lower_exceeds_corrected": "certified worst case above the corrected bound",
        "bounds_failed": "bounds could not be computed (e.g. (A1) fails: unbounded Voronoi cell)",
    }
    return [f"{counts[k]} samples: {v}" for k, v in keys.items() if counts.get(k)]
