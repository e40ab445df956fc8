"""Plots of a simulation: trajectories coloured by the action taken, and the error against time.

:func:`draw_phase` and :func:`draw_error` draw on a given matplotlib ``Axes`` and never choose a
backend (this is what :meth:`SimulationResult.plot` uses). :func:`plot_trajectories` writes a file
for the command line: it renders on a private Agg canvas (``matplotlib.figure.Figure``, not
pyplot), checks the format before any work (:func:`check_plot_path`) and replaces the target
atomically, refusing to write through a symbolic link.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput

__all__ = ["PLOT_FORMATS", "check_plot_path", "draw_error", "draw_phase", "plot_trajectories"]

#: File suffixes ``--plot`` accepts (formats of matplotlib's Agg, PDF, SVG and PS writers).
PLOT_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


def check_plot_path(path: str | os.PathLike[str]) -> Path:
    """Validate a plot target before any work: known suffix, an existing folder, no symlink.

    Raises
    ------
    InvalidInput
        Unknown suffix, missing folder, the target is a symbolic link or a folder.
    """
    p = Path(path)
    suffix = p.suffix.lower().lstrip(".")
    if suffix not in PLOT_FORMATS:
        raise InvalidInput(f"--plot {path}: unknown image format {p.suffix or '(no suffix)'!r}; "
                           f"use one of {', '.join('.' + s for s in PLOT_FORMATS)}")
    if os.path.islink(p):
        raise InvalidInput(f"--plot {path}: is a symbolic link; refusing to write through it")
    if p.is_dir():
        raise InvalidInput(f"--plot {path}: is a folder")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InvalidInput(f"--plot {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise InvalidInput(f"--plot {path}: the folder {parent} is not writable")
    return p


def _segments(res: Any, n: int, m: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per agent: line segments (k, 2, 2) of its path and the action on each (-1 sliding)."""
    X, T, acts = res.states, res.times, res.actions
    K = min(acts.shape[0], X.shape[0] - 1) if acts.size else X.shape[0] - 1
    stride = max(1, K // 4000)
    out = []
    for i in range(n):
        P = X[:, i, :] if m == 2 else np.column_stack([T, X[:, i, 0]])
        idx = np.arange(0, K, stride)
        segs = np.stack([P[idx], P[np.minimum(idx + stride, X.shape[0] - 1)]], axis=1)
        a = acts[idx, i] if acts.size else np.zeros(len(idx), int)
        out.append((segs, a))
    return out


def draw_phase(res: Any, ax: Any, *, title: str | None = None) -> Any:
    """Draw x_i(t) (m = 2: in the plane; m = 1: against t), each piece coloured by the action.

    Sliding pieces (Krasovskii convex combination) are dashed grey; initial positions are
    circles, final ones crosses. Returns ``ax``.
    """
    import matplotlib as mpl
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    n, m = res.final_state.shape
    if m not in (1, 2):
        raise InvalidInput(f"plot: trajectories can be drawn for m = 1 or 2, the system has m = {m}")
    cmap = mpl.colormaps["tab10"]
    for i, (segs, a) in enumerate(_segments(res, n, m)):
        colors = [cmap(int(v) % 10) if v >= 0 else (0.5, 0.5, 0.5, 1.0) for v in a]
        styles = ["solid" if v >= 0 else "dashed" for v in a]
        ax.add_collection(LineCollection(segs, colors=colors, linestyles=styles, linewidths=1.6))
        P0 = segs[0, 0] if len(segs) else (res.states[0, i] if m == 2 else (res.times[0], res.states[0, i, 0]))
        P1 = segs[-1, 1] if len(segs) else P0
        ax.plot(*P0, "o", color="k", ms=4)
        ax.plot(*P1, "x", color="k", ms=6)
        ax.annotate(str(i), tuple(P0), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.autoscale()
    if m == 2:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x_i,1")
        ax.set_ylabel("x_i,2")
    else:
        ax.set_xlabel("t")
        ax.set_ylabel("x_i")
    acts = res.actions
    handles = [Line2D([], [], color=cmap(k % 10), label=f"action {k}")
               for k in sorted({int(v) for v in np.unique(acts) if v >= 0})] if acts.size else []
    handles.append(Line2D([], [], color=(0.5, 0.5, 0.5), ls="--", label="sliding"))
    ax.legend(handles=handles, fontsize=7, loc="best")
    status = f"reached Psi at t = {res.t_reached:.4g}" if res.reached_psi else f"status {res.status}"
    ax.set_title(title if title is not None else f"{res.problem} ({res.method}), {status}", fontsize=9)
    return ax


def draw_error(res: Any, ax: Any, *, points: int = 600, title: str | None = None) -> Any:
    """Draw the error norm (||z(t)|| consensus, ||e(t)|| formation) against t; returns ``ax``."""
    t_last = float(res.times[-1]) if len(res.times) else 0.0
    ts = np.unique(np.concatenate([res.times, np.linspace(0.0, t_last, points)]))
    ax.plot(ts, res.error_curve(ts), color="C0", lw=1.4)
    if res.reached_psi and res.t_reached is not None:
        ax.axvline(res.t_reached, color="0.5", ls=":", lw=1, label="reached Psi")
        ax.legend(fontsize=7, loc="best")
    ax.set_xlabel("t")
    ax.set_ylabel("||z(t)||" if res.problem == "consensus" else "||e(t)||")
    ax.set_title(title if title is not None else f"{res.problem} error ({res.method})", fontsize=9)
    return ax


def plot_trajectories(res: Any, S: Any, path: str | os.PathLike[str]) -> None:
    """Write the trajectory plot of ``res`` to ``path`` (format from the suffix).

    Renders on a private Agg canvas (the process's pyplot backend is left alone), writes a
    temporary file beside the target and renames it, so an interrupted run leaves either the
    old file or the new one.

    Raises
    ------
    InvalidInput
        Bad target (:func:`check_plot_path`), m not in {1, 2}, or the file cannot be written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    p = check_plot_path(path)
    if S.dimension not in (1, 2):
        raise InvalidInput(f"--plot: trajectories can be drawn for m = 1 or 2, the system has m = {S.dimension}")
    fig = Figure(figsize=(6.4, 5.6), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    status = f"reached Psi at t = {res.t_reached:.4g}" if res.reached_psi else f"status {res.status}"
    draw_phase(res, ax, title=f"{S.label}: {res.problem} ({res.method}), {status}")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=p.suffix, dir=p.parent if str(p.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format=p.suffix.lower().lstrip("."))
        os.replace(tmp, p)
    except OSError as exc:
        raise InvalidInput(f"--plot {path}: cannot write the image ({exc.strerror or exc})") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
