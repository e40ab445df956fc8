"""Statistics of Monte Carlo error curves over a common time grid (section IV, Figures 2 and 4).

The paper's statistics plots show, at every time t of a common grid, the band holding the central
95 % of the samples (2.5th to 97.5th percentile, "blue area"), the min/max envelope of all samples
("red area") and here also the mean. Percentiles use numpy's default ("linear") definition so that
they can be recomputed by anyone from the per-sample curves stored in the JSON output.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput

__all__ = ["ErrorStatistics", "error_statistics", "exceedance_counts"]


@dataclass(frozen=True)
class ErrorStatistics:
    """Pointwise statistics of K error curves ||z(t)|| (consensus) or ||e(t)|| (formation).

    Attributes
    ----------
    times : numpy.ndarray
        The common grid t_0 < ... < t_{n-1}, shape (n,).
    lower, upper : numpy.ndarray
        ``lower_q``-th and ``upper_q``-th percentile at each grid time (the 95 % band).
    minimum, maximum : numpy.ndarray
        Envelope of all samples (100 % of the data).
    mean, median : numpy.ndarray
    samples : int
        K, the number of curves.
    lower_q, upper_q : float
        The percentiles of the band (2.5 and 97.5 by default).
    """

    times: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    minimum: np.ndarray
    maximum: np.ndarray
    mean: np.ndarray
    median: np.ndarray
    samples: int
    lower_q: float = 2.5
    upper_q: float = 97.5

    def as_json(self) -> dict[str, Any]:
        """Plain-JSON view (lists of floats)."""
        return {
            "times": self.times.tolist(),
            "band_percentiles": [self.lower_q, self.upper_q],
            "band_lower": self.lower.tolist(),
            "band_upper": self.upper.tolist(),
            "min": self.minimum.tolist(),
            "max": self.maximum.tolist(),
            "mean": self.mean.tolist(),
            "median": self.median.tolist(),
            "samples": self.samples,
        }


def _check_curves(times: Any, curves: Any) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=float)
    c = np.asarray(curves, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidInput(f"error_statistics: times must be a 1-D grid of >= 2 points, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InvalidInput("error_statistics: times must be finite and strictly increasing")
    if c.ndim != 2 or c.shape[1] != t.size or c.shape[0] < 1:
        raise InvalidInput(
            f"error_statistics: curves must have shape (K >= 1, {t.size}) to match the grid, got {c.shape}"
        )
    if not np.all(np.isfinite(c)):
        bad = np.argwhere(~np.isfinite(c))[0]
        raise InvalidInput(f"error_statistics: curve {bad[0]} is not finite at grid index {bad[1]}")
    return t, c


def error_statistics(times: Any, curves: Any, *, band: tuple[float, float] = (2.5, 97.5)) -> ErrorStatistics:
    """Pointwise band, envelope and mean of error curves on a common grid.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing common time grid.
    curves : array_like, shape (K, n)
        ``curves[k, j]`` is sample k's error norm (||z(t_j)|| or ||e(t_j)||).
    band : (float, float)
        Percentiles of the band; the paper's "95 % confidence interval" is (2.5, 97.5).

    Returns
    -------
    ErrorStatistics

    Raises
    ------
    InvalidInput
        Bad shapes, non-finite values, a non-increasing grid or percentiles outside [0, 100].

    Examples
    --------
    >>> s = error_statistics([0.0, 1.0], [[1.0, 0.0], [3.0, 2.0]])
    >>> s.mean.tolist(), s.maximum.tolist()
    ([2.0, 1.0], [3.0, 2.0])
    """
    t, c = _check_curves(times, curves)
    lo_q, hi_q = (float(band[0]), float(band[1]))
    if not (0.0 <= lo_q < hi_q <= 100.0):
        raise InvalidInput(f"error_statistics: band percentiles must satisfy 0 <= lo < hi <= 100, got {band}")
    lo, med, hi = np.percentile(c, [lo_q, 50.0, hi_q], axis=0)
    return ErrorStatistics(
        times=t,
        lower=lo,
        upper=hi,
        minimum=c.min(axis=0),
        maximum=c.max(axis=0),
        mean=c.mean(axis=0),
        median=med,
        samples=int(c.shape[0]),
        lower_q=lo_q,
        upper_q=hi_q,
    )


def exceedance_counts(values: Any, bounds: Any) -> int:
    """Number of samples k with ``values[k] > bounds[k]`` (None/NaN bounds are not counted).

    A NaN bound means "not available for this sample" and never counts as exceeded; the caller
    reports how many bounds were available separately.
    """
    v = np.asarray(values, dtype=float)
    b = np.asarray([np.nan if x is None else x for x in np.ravel(bounds)], dtype=float)
    if v.shape != b.shape:
        raise InvalidInput(f"exceedance_counts: {v.size} values but {b.size} bounds")
    ok = np.isfinite(b) & np.isfinite(v)
    return int(np.count_nonzero(v[ok] > b[ok]))
