"""Ordered parallel map over Monte Carlo tasks (private).

Results are returned in task order whatever the number of workers, and each task carries its
own seed, so a study's outcome does not depend on ``workers``. Uses the ``fork`` start method
where the platform has it (cheap start-up: the parent's imports are inherited), else ``spawn``.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import InvalidInput
from .mc_progress import Progress

__all__ = ["ordered_map"]


def _run_chunk(args: tuple[Callable[[Any], Any], list[tuple[int, Any]]]) -> list[tuple[int, Any]]:
    fn, items = args
    return [(k, fn(t)) for k, t in items]


def ordered_map(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    workers: int = 2,
    chunk: int | None = None,
    progress: Progress | None = None,
) -> list[Any]:
    """``[fn(t) for t in tasks]``, computed by ``workers`` processes, in task order.

    Raises
    ------
    InvalidInput
        ``workers`` is not a positive integer.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers must be a positive integer, got {workers!r}")
    n = len(tasks)
    if workers == 1 or n <= 1:
        out = []
        for t in tasks:
            out.append(fn(t))
            if progress is not None:
                progress.update(1)
        return out
    if chunk is None:
        chunk = max(1, min(16, n // (workers * 8) or 1))
    indexed = list(enumerate(tasks))
    chunks = [(fn, indexed[i : i + chunk]) for i in range(0, n, chunk)]
    method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
    ctx = mp.get_context(method)
    results: list[Any] = [None] * n
    with ctx.Pool(processes=min(workers, len(chunks))) as pool:
        for part in pool.imap_unordered(_run_chunk, chunks):
            for k, r in part:
                results[k] = r
            if progress is not None:
                progress.update(len(part))
    return results
