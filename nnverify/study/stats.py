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

__all__ = ["ErrorStatistics", "Exceedance", "clopper_pearson", "error_statistics", "exceedance", "exceedance_counts",
           "format_percent"]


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


def clopper_pearson(k: int, n: int, *, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided confidence interval of a binomial proportion k / n.

    The interval [beta_{a/2}(k, n - k + 1), beta_{1 - a/2}(k + 1, n - k)] (a = 1 - level), with
    the conventions lower = 0 for k = 0 and upper = 1 for k = n; it holds the true exceedance
    probability with probability >= ``level`` whatever that probability is.

    Parameters
    ----------
    k, n : int
        Exceedances and trials, 0 <= k <= n, n >= 1.
    level : float
        Confidence level in (0, 1).

    Raises
    ------
    InvalidInput
        k, n or level out of range.

    Examples
    --------
    >>> lo, hi = clopper_pearson(0, 10)
    >>> lo, round(hi, 4)
    (0.0, 0.3085)
    """
    from scipy.stats import beta

    if isinstance(k, bool) or isinstance(n, bool) or not (0 <= int(k) <= int(n)) or int(n) < 1:
        raise InvalidInput(f"clopper_pearson: need integers 0 <= k <= n and n >= 1, got k = {k!r}, n = {n!r}")
    if not (0.0 < level < 1.0):
        raise InvalidInput(f"clopper_pearson: level must be in (0, 1), got {level!r}")
    k, n = int(k), int(n)
    a = 1.0 - level
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2.0, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a / 2.0, k + 1, n - k))
    return lo, hi


@dataclass(frozen=True)
class Exceedance:
    """An exceedance count k of n comparable samples with its Clopper-Pearson interval.

    Attributes
    ----------
    exceeded : int
        k, samples with value > bound.
    compared : int
        n, samples for which both the value and the bound are available (finite).
    lower, upper : float or None
        The ``level`` confidence interval of the exceedance probability (None when n = 0).
    level : float
    """

    exceeded: int
    compared: int
    lower: float | None
    upper: float | None
    level: float = 0.95

    def text(self) -> str:
        """``"k / n (95 % CI lo–hi %)"``, or ``"– / 0"`` when nothing was compared."""
        if not self.compared:
            return "– / 0"
        return (f"{self.exceeded} / {self.compared} ({self.level * 100:g} % CI "
                f"{format_percent(self.lower)}–{format_percent(self.upper)} %)")

    def as_json(self) -> dict[str, Any]:
        return {"exceeded": self.exceeded, "compared": self.compared, "ci_lower": self.lower,
                "ci_upper": self.upper, "ci_level": self.level, "ci_method": "Clopper-Pearson"}


def format_percent(x: float | None) -> str:
    """A proportion in [0, 1] as a percentage for tables: 2 significant digits below 10 %."""
    if x is None:
        return "n/a"
    v = 100.0 * x
    return f"{v:.0f}" if v >= 10 or v == 0 else f"{v:.1f}"


def exceedance(values: Any, bounds: Any, *, level: float = 0.95) -> Exceedance:
    """:func:`exceedance_counts` with its denominator (samples where value and bound are finite)
    and the Clopper-Pearson interval of :func:`clopper_pearson`."""
    v = np.asarray(values, dtype=float)
    b = np.asarray([np.nan if x is None else x for x in np.ravel(bounds)], dtype=float)
    if v.shape != b.shape:
        raise InvalidInput(f"exceedance: {v.size} values but {b.size} bounds")
    n = int(np.count_nonzero(np.isfinite(b) & np.isfinite(v)))
    k = exceedance_counts(v, b)
    lo, hi = clopper_pearson(k, n, level=level) if n else (None, None)
    return Exceedance(exceeded=k, compared=n, lower=lo, upper=hi, level=level)
