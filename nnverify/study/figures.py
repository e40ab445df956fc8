"""Figures of the Monte Carlo study and of bound reports (matplotlib, Agg backend, lazy import).

One function per figure of the paper's section IV, plus the new views the reports add:

* :func:`plot_trajectory` -- agents' paths in the plane (Figure 1: consensus of seven agents;
  Figure 3: formation of four agents), with the graph drawn at the final state;
* :func:`plot_error_statistics` -- ‖z(t)‖ or ‖e(t)‖ over time: the 2.5-97.5 percentile band
  (the paper's blue area), the min/max envelope (red area) and the mean (Figures 2 and 4), with
  the bounds drawn as horizontal lines;
* :func:`plot_bounds_per_sample` -- per sample, the simulated final error next to the paper's
  bound, the corrected bound and the certified worst-case enclosure [lower, upper] over Psi;
* :func:`plot_voronoi_cells` -- the Voronoi cells V_{U_i}(0) of a few action sets with their
  delta_i of (eq:bndVoronoi).

Every function writes a PNG when ``path`` is given and returns the matplotlib Figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput
from nnverify.geometry.voronoi import cell_vertices, delta

__all__ = [
    "plot_bounds_per_sample",
    "plot_error_statistics",
    "plot_trajectory",
    "plot_voronoi_cells",
]

_BOUND_STYLES = {
    "paper": dict(color="black", ls="--"),
    "corrected": dict(color="tab:green", ls="-."),
    "worst-case upper": dict(color="tab:purple", ls=":"),
    "worst-case lower": dict(color="tab:orange", ls=":"),
}


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path: str | Path | None, dpi: int):  # noqa: ANN001, ANN202
    if path is not None:
        p = Path(path)
        if not p.parent.is_dir():
            raise InvalidInput(f"figure: folder {p.parent} does not exist")
        fig.savefig(p, dpi=dpi, bbox_inches="tight")
    return fig


def plot_trajectory(
    times: Any,
    states: Any,
    *,
    edges: Sequence[tuple[int, int]] = (),
    shape: Any = None,
    title: str | None = None,
    path: str | Path | None = None,
    dpi: int = 130,
):
    """Agents' trajectories x_i(t) in the plane (paper Figures 1 and 3).

    Parameters
    ----------
    times : array_like, shape (n,)
        Event times (or any increasing times) at which ``states`` are known.
    states : array_like, shape (n, N, 2)
        Positions at those times; between events the event-driven solution is affine, so the
        straight segments drawn are the exact paths.
    edges : sequence of (i, j)
        Communication graph, drawn at the initial (light) and final (dark) state.
    shape : array_like (N, 2), optional
        Desired formation, drawn after the rigid motion (rotation + translation) that fits it
        best to the final state (formation problems).
    title : str, optional
    path : path-like, optional
        PNG output.

    Raises
    ------
    InvalidInput
        Shapes that do not agree, non-planar states, non-finite values.
    """
    t = np.asarray(times, dtype=float)
    X = np.asarray(states, dtype=float)
    if X.ndim != 3 or X.shape[2] != 2 or X.shape[0] != t.size or t.size < 1:
        raise InvalidInput(f"plot_trajectory: states must have shape (len(times), N, 2), got {X.shape} for {t.size} times")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(t))):
        raise InvalidInput("plot_trajectory: times and states must be finite")
    n = X.shape[1]
    for k, (i, j) in enumerate(edges):
        if not (0 <= i < n and 0 <= j < n):
            raise InvalidInput(f"plot_trajectory: edges[{k}] = ({i}, {j}) is out of range for N = {n}")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 5.0))
    colors = plt.get_cmap("tab10")
    for i, j in edges:
        ax.plot(*X[0, [i, j]].T, color="0.8", lw=0.8, zorder=1)
        ax.plot(*X[-1, [i, j]].T, color="0.35", lw=1.0, zorder=1)
    if shape is not None:
        C = np.asarray(shape, dtype=float)
        if C.shape != (n, 2):
            raise InvalidInput(f"plot_trajectory: shape must be ({n}, 2), got {C.shape}")
        # the formation is defined up to rigid motions: place the shape by the best rotation
        # (Kabsch / orthogonal Procrustes) and translation onto the final state
        P, Q = C - C.mean(axis=0), X[-1] - X[-1].mean(axis=0)
        W, _, Vt = np.linalg.svd(P.T @ Q)
        D = np.diag([1.0, np.sign(np.linalg.det(W @ Vt))])
        C = P @ (W @ D @ Vt) + X[-1].mean(axis=0)
        ax.scatter(*C.T, s=60, facecolors="none", edgecolors="tab:red", lw=1.0, zorder=2,
                   label="desired shape (best rigid fit to the end state)")
    for a in range(n):
        col = colors(a % 10)
        ax.plot(X[:, a, 0], X[:, a, 1], color=col, lw=1.3, zorder=3)
        ax.scatter(*X[0, a], color=col, marker="o", s=28, zorder=4)
        ax.scatter(*X[-1, a], color=col, marker="s", s=28, edgecolors="black", lw=0.6, zorder=5)
    ax.scatter([], [], color="0.4", marker="o", s=28, label="x_i(0)")
    ax.scatter([], [], color="0.4", marker="s", s=28, label=f"x_i(t_end), t_end = {t[-1]:.3g}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("first coordinate")
    ax.set_ylabel("second coordinate")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8, ncol=2, frameon=False)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)
    return _finish(fig, path, dpi)


def _bound_style(name: str, k: int) -> dict[str, Any]:
    """Line style of a bound named "paper (...)", "paper, N = 5 (...)", "corrected (...)", ...;
    the k-th line of one family gets the k-th dash pattern, so per-N lines stay distinguishable."""
    family = name.split(" (")[0].split(",")[0]
    style: dict[str, Any] = dict(_BOUND_STYLES.get(family, {"color": "0.3", "ls": "--"}))
    if k:
        style["ls"] = [(0, (4, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (2, 3)), (0, (8, 3)),
                       (0, (3, 1, 1, 1, 1, 1))][(k - 1) % 6]
        style["color"] = {"black": "0.35", "tab:green": "darkgreen"}.get(style["color"], style["color"])
    return style


def _draw_statistics(ax: Any, stats: Any, t0: int, t1: int, bounds: Mapping[str, float | None]) -> None:
    t = stats.times[t0:t1]
    ax.fill_between(t, stats.minimum[t0:t1], stats.maximum[t0:t1], color="tab:red", alpha=0.25, lw=0,
                    label="min-max (100 % of samples)")
    ax.fill_between(t, stats.lower[t0:t1], stats.upper[t0:t1], color="tab:blue", alpha=0.45, lw=0,
                    label=f"{stats.lower_q:g}-{stats.upper_q:g} percentile band")
    ax.plot(t, stats.mean[t0:t1], color="navy", lw=1.2, label="mean")
    seen: dict[str, int] = {}
    for name, value in bounds.items():
        if value is None or not np.isfinite(value):
            continue
        fam = name.split(" (")[0].split(",")[0]
        k = seen[fam] = seen.get(fam, -1) + 1
        ax.axhline(float(value), lw=1.1, label=name, **_bound_style(name, k))
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)


def _final_strip(ax: Any, fin: np.ndarray) -> None:
    """Every run's final error as a jittered strip (fixed jitter: layout only)."""
    rng = np.random.default_rng(0)
    ax.scatter(rng.uniform(-0.3, 0.3, fin.size), fin, s=4 if fin.size > 100 else 10, color="tab:red", alpha=0.6, lw=0)
    ax.set_xlim(-0.5, 0.5)
    ax.set_xticks([0], ["final"], fontsize=7.5)
    ax.grid(alpha=0.3, axis="y")


def plot_error_statistics(
    stats: Any,
    *,
    ylabel: str = "‖z(t)‖",
    bounds: Mapping[str, float | None] | None = None,
    title: str | None = None,
    logy: bool = False,
    xscale: str = "linear",
    zoom: float | None = None,
    final_values: Any = None,
    path: str | Path | None = None,
    dpi: int = 130,
):
    """Band, envelope and mean of the error norm over time (paper Figures 2 and 4).

    Parameters
    ----------
    stats : ErrorStatistics
        From :func:`nnverify.study.montecarlo.error_statistics`.
    ylabel : str
        "‖z(t)‖" for consensus, "‖e(t)‖" for formation.
    bounds : mapping name -> value, optional
        Horizontal lines; None values are skipped (a bound not available is not drawn). Names
        "family (...)" or "family, N = k (...)" (family: paper, corrected, worst-case lower/upper)
        pick the style; several lines of one family (e.g. one per N) get distinct dash patterns.
    title : str, optional
    logy : bool
        Logarithmic error axis.
    xscale : {"linear", "symlog"}
        Time axis of the main panel. "symlog" (linear up to t = 1) only suits a grid much finer
        than 1; for a uniform grid use "linear" and ``zoom``.
    zoom : float, optional
        Also draw the transient [0, zoom] in a left panel (linear axis, the same grid).
    final_values : array_like, optional
        Every run's final error, drawn as a strip right of the main panel (runs that settle after
        the grid end keep moving there, so the envelope at the grid end is not their final value).
    path : path-like, optional
    """
    if xscale not in ("linear", "symlog"):
        raise InvalidInput(f"plot_error_statistics: xscale must be 'linear' or 'symlog', got {xscale!r}")
    for attr in ("times", "lower", "upper", "minimum", "maximum", "mean"):
        if not hasattr(stats, attr):
            raise InvalidInput(f"plot_error_statistics: stats has no attribute {attr!r} (pass an ErrorStatistics)")
    t = np.asarray(stats.times, dtype=float)
    if zoom is not None and not (np.isfinite(zoom) and t[0] < zoom):
        raise InvalidInput(f"plot_error_statistics: zoom must be a time after the grid start {t[0]:g}, got {zoom!r}")
    fin = None
    if final_values is not None:
        fin = np.asarray(final_values, dtype=float).ravel()
        fin = fin[np.isfinite(fin)]
    plt = _plt()
    ratios = ([1.0] if zoom is not None else []) + [2.2] + ([0.28] if fin is not None and fin.size else [])
    fig, axes = plt.subplots(1, len(ratios), figsize=(6.4 + (2.4 if zoom is not None else 0.0), 3.8),
                             sharey=True, gridspec_kw=dict(width_ratios=ratios, wspace=0.06))
    axes = list(np.atleast_1d(axes))
    ax = axes[1] if zoom is not None else axes[0]
    _draw_statistics(ax, stats, 0, t.size, bounds or {})
    ax.set_xlabel("t")
    if zoom is not None:
        az = axes[0]
        j = int(np.searchsorted(t, zoom, side="right"))
        _draw_statistics(az, stats, 0, max(j, 2), bounds or {})
        az.set_xlabel(f"t (transient, to {t[max(j, 2) - 1]:.3g})")
        az.set_ylabel(ylabel)
    else:
        ax.set_ylabel(ylabel)
    if logy:
        ax.set_yscale("log")
    else:
        ax.set_ylim(bottom=0)
    if xscale == "symlog":
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlabel("t (linear to 1, logarithmic beyond)")
    ax.legend(fontsize=7, loc="upper right")
    if fin is not None and fin.size:
        _final_strip(axes[-1], fin)
    fig.suptitle(title or f"{stats.samples} samples", fontsize=10)
    return _finish(fig, path, dpi)


def plot_bounds_per_sample(
    final_error: Any,
    *,
    paper: Any = None,
    corrected: Any = None,
    worst_lower: Any = None,
    worst_upper: Any = None,
    ylabel: str = "error norm",
    title: str | None = None,
    path: str | Path | None = None,
    dpi: int = 130,
):
    """Per sample: simulated final error vs the paper's, the corrected and the worst-case bounds.

    Samples are sorted by their final error; the left panel reads as "what the simulations
    reached" (dots) against "what the invariant set Psi allows" (the certified enclosure
    [lower, upper] of the worst case, triangles) and the claimed bounds. The right panel shows
    the ratios final error / bound for the three upper bounds (> 1 means exceeded).

    Parameters
    ----------
    final_error : array_like, shape (K,)
    paper, corrected, worst_lower, worst_upper : array_like (K,), optional
        NaN (or None) where a bound is not available for a sample.
    """
    f = np.asarray(final_error, dtype=float)
    if f.ndim != 1 or f.size == 0:
        raise InvalidInput(f"plot_bounds_per_sample: final_error must be a non-empty 1-D array, got shape {f.shape}")

    def arr(v: Any, name: str) -> np.ndarray | None:
        if v is None:
            return None
        a = np.asarray([np.nan if x is None else x for x in np.ravel(v)], dtype=float)
        if a.shape != f.shape:
            raise InvalidInput(f"plot_bounds_per_sample: {name} has {a.size} entries, final_error {f.size}")
        return a

    series = {
        "paper": arr(paper, "paper"),
        "corrected": arr(corrected, "corrected"),
        "worst-case lower": arr(worst_lower, "worst_lower"),
        "worst-case upper": arr(worst_upper, "worst_upper"),
    }
    labels_of = {name: name for name in series}
    c, u = series["corrected"], series["worst-case upper"]
    if c is not None and u is not None and np.array_equal(np.isfinite(c), np.isfinite(u)) \
            and np.any(np.isfinite(c)) and np.array_equal(c[np.isfinite(c)], u[np.isfinite(u)]):
        # the best proven bound of a sample is its certified worst-case upper end (consensus):
        # one series, named twice, instead of markers hidden under each other
        series["corrected"] = None
        labels_of["worst-case upper"] = "worst-case upper (= corrected)"
    order = np.argsort(f, kind="stable")
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10.5, 3.9), gridspec_kw=dict(width_ratios=[1.6, 1]))
    k = np.arange(f.size)
    msize = 10 if f.size <= 100 else 3
    markers = {"paper": "_", "corrected": "x", "worst-case upper": "v", "worst-case lower": "^"}
    tops = [f.max()]
    for name in ("paper", "corrected", "worst-case upper", "worst-case lower"):
        a = series[name]
        if a is None or not np.any(np.isfinite(a)):
            continue
        ax.scatter(k, a[order], s=msize, marker=markers[name], color=_BOUND_STYLES[name]["color"], lw=0.6,
                   label=labels_of[name], zorder=2)
        if name != "worst-case lower":
            tops.append(np.nanmax(a))
    ax.scatter(k, f[order], s=msize, color="tab:blue", label="simulated final error", zorder=3)
    ax.set_yscale("log")
    pos = f[f > 0]
    if pos.size:
        ax.set_ylim(0.5 * pos.min(), 2.0 * max(tops))
    ax.set_xlabel("sample (sorted by simulated final error)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7.5, markerscale=2)
    ratios, labels = [], []
    for name in ("paper", "corrected", "worst-case upper"):
        a = series[name]
        if a is None:
            continue
        ok = np.isfinite(a) & (a > 0)
        if np.any(ok):
            ratios.append(f[ok] / a[ok])
            labels.append(f"final / {labels_of[name]}\n({int(ok.sum())} samples)".replace(" (= ", "\n(= "))
    if ratios:
        ax2.boxplot(ratios, whis=(0, 100))
        ax2.set_xticks(range(1, len(labels) + 1), labels, fontsize=7.5)
        ax2.axhline(1.0, color="tab:red", lw=1.0)
        ax2.set_yscale("log")
        ax2.set_ylabel("ratio (> 1: bound exceeded)")
        ax2.grid(alpha=0.3, which="both")
    else:
        ax2.set_axis_off()
    fig.suptitle(title or f"{f.size} samples: reached vs allowed", fontsize=10)
    fig.tight_layout()
    return _finish(fig, path, dpi)


def plot_voronoi_cells(
    action_sets: Sequence[Any],
    *,
    labels: Sequence[str] | None = None,
    title: str | None = None,
    path: str | Path | None = None,
    dpi: int = 130,
):
    """Voronoi cells V_{U_i}(0) of planar action sets with the circle of radius delta_i.

    Parameters
    ----------
    action_sets : sequence of ActionSet
        Planar sets satisfying (A1) (at most 8 are drawn, one panel each).
    labels : sequence of str, optional
        Panel titles.

    Raises
    ------
    InvalidInput
        A set that is not planar, or fails (A1) (its cell is unbounded; raised by
        :func:`nnverify.geometry.voronoi.delta`).
    """

    sets = list(action_sets)[:8]
    if not sets:
        raise InvalidInput("plot_voronoi_cells: no action sets given")
    for k, U in enumerate(sets):
        if getattr(U, "dimension", None) != 2:
            raise InvalidInput(f"plot_voronoi_cells: action set {k} is not planar (m = {getattr(U, 'dimension', '?')})")
    plt = _plt()
    cols = min(len(sets), 4)
    rows = (len(sets) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(2.7 * cols, 2.8 * rows), squeeze=False)
    for k, U in enumerate(sets):
        ax = axes[k // cols][k % cols]
        V = np.asarray(cell_vertices(U), dtype=float)
        d = delta(U)
        poly = np.vstack([V, V[:1]])
        ax.fill(poly[:, 0], poly[:, 1], color="tab:blue", alpha=0.2)
        ax.plot(poly[:, 0], poly[:, 1], color="tab:blue", lw=1.0)
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(d.value * np.cos(th), d.value * np.sin(th), color="tab:red", lw=0.9, ls="--")
        P = U.points
        ax.scatter(P[:, 0], P[:, 1], color="black", s=14, zorder=3)
        ax.scatter(*np.asarray(d.argmax, dtype=float), color="tab:red", s=18, zorder=4)
        ax.set_aspect("equal")
        ax.set_title((labels[k] if labels and k < len(labels) else f"U_{k + 1}") + f"\nδ = {d.value:.4g}",
                     fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for k in range(len(sets), rows * cols):
        axes[k // cols][k % cols].set_axis_off()
    fig.suptitle(title or "Voronoi cells V_U(0) (blue) and the ball of radius δ (red)", fontsize=9)
    fig.tight_layout()
    return _finish(fig, path, dpi)
