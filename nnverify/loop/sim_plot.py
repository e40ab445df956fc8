"""Trajectory plot of a simulation: agents in the plane, coloured by the action taken (private)."""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.errors import InvalidInput


def plot_trajectories(res: Any, S: Any, path: str) -> None:
    """Write a PNG of x_i(t) in the plane; each piece is coloured by agent i's action.

    Pieces on which the agent slides (Krasovskii convex combination) are drawn dashed in grey;
    the initial positions are circles, the final ones crosses.  Needs m = 2 (m = 1: t on the
    horizontal axis).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    m = S.dimension
    if m not in (1, 2):
        raise InvalidInput(f"--plot: trajectories can be drawn for m = 1 or 2, the system has m = {m}")
    X = res.states
    T = res.times
    fig, ax = plt.subplots(figsize=(6.4, 5.6), dpi=120)
    cmap = plt.get_cmap("tab10")
    acts = res.actions
    K = min(acts.shape[0], X.shape[0] - 1) if acts.size else X.shape[0] - 1
    stride = max(1, K // 4000)
    for i in range(S.n_agents):
        if m == 2:
            P = X[:, i, :]
        else:
            P = np.column_stack([T, X[:, i, 0]])
        idx = np.arange(0, K, stride)
        segs = np.stack([P[idx], P[np.minimum(idx + stride, X.shape[0] - 1)]], axis=1)
        a = acts[idx * (acts.shape[0] // max(K, 1)) if acts.shape[0] != K else idx, i] if acts.size else np.zeros(len(idx), int)
        colors = [cmap(int(v) % 10) if v >= 0 else (0.5, 0.5, 0.5, 1.0) for v in a]
        styles = ["solid" if v >= 0 else "dashed" for v in a]
        ax.add_collection(LineCollection(segs, colors=colors, linestyles=styles, linewidths=1.6))
        ax.plot(*P[0], "o", color="k", ms=4)
        ax.plot(*P[-1], "x", color="k", ms=6)
        ax.annotate(str(i), P[0], textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.autoscale()
    if m == 2:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x_i,1")
        ax.set_ylabel("x_i,2")
    else:
        ax.set_xlabel("t")
        ax.set_ylabel("x_i")
    handles = [plt.Line2D([], [], color=cmap(k % 10), label=f"action {k}")
               for k in sorted({int(v) for v in np.unique(acts) if v >= 0})] if acts.size else []
    handles.append(plt.Line2D([], [], color=(0.5, 0.5, 0.5), ls="--", label="sliding"))
    ax.legend(handles=handles, fontsize=7, loc="best")
    status = f"reached Psi at t = {res.t_reached:.4g}" if res.reached_psi else f"status {res.status}"
    ax.set_title(f"{S.label}: {res.problem} ({res.method}), {status}", fontsize=9)
    try:
        fig.savefig(path)
    except OSError as exc:
        raise InvalidInput(f"--plot {path}: cannot write the PNG ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
