"""Ordered parallel map over Monte Carlo tasks (private).

Results are returned in task order whatever the number of workers, and each task carries its
own seed, so a study's outcome does not depend on ``workers``. Uses the ``fork`` start method
where the platform has it (cheap start-up: the parent's imports are inherited), else ``spawn``.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

from nnverify.errors import InvalidInput
from nnverify.study.progress import Progress

__all__ = ["SideJob", "ordered_map"]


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
    weights: Sequence[int] | None = None,
) -> list[Any]:
    """``[fn(t) for t in tasks]``, computed by ``workers`` processes, in task order.

    ``weights[k]`` is how many progress units task k is worth (default 1 each).

    Raises
    ------
    InvalidInput
        ``workers`` is not a positive integer.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers must be a positive integer, got {workers!r}")
    n = len(tasks)
    w = [1] * n if weights is None else [int(x) for x in weights]
    if len(w) != n:
        raise InvalidInput(f"ordered_map: {len(w)} weights for {n} tasks")
    if workers == 1 or n <= 1:
        out = []
        for k, t in enumerate(tasks):
            out.append(fn(t))
            if progress is not None:
                progress.update(w[k])
        return out
    if chunk is None:
        chunk = 1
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
                progress.update(sum(w[k] for k, _ in part))
    return results


class SideJob:
    """Run ``fn()`` in a separate process while the caller works (e.g. the audit during the
    Monte Carlo pool); :meth:`result` waits and returns its value or re-raises its error.

    With ``enabled=False`` (or no ``fork`` start method) ``fn`` runs in-process at :meth:`result`.
    """

    def __init__(self, fn: Callable[[], Any], *, enabled: bool = True) -> None:
        self._fn = fn
        self._proc = None
        self._conn = None
        if enabled and "fork" in mp.get_all_start_methods():
            ctx = mp.get_context("fork")
            parent, child = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_side_main, args=(fn, child), daemon=True)
            self._proc.start()
            child.close()
            self._conn = parent

    def cancel(self) -> None:
        """Stop the side process (used when the caller fails before asking for the result)."""
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
        self._proc = None

    def result(self) -> Any:
        if self._proc is None:
            return self._fn()
        try:
            ok, value = self._conn.recv()
        except EOFError:
            ok, value = False, RuntimeError("side job ended without a result")
        self._proc.join()
        if not ok:
            raise value
        return value


def _side_main(fn: Callable[[], Any], conn: Any) -> None:
    try:
        conn.send((True, fn()))
    except BaseException as exc:  # noqa: BLE001 - shipped back and re-raised in the parent
        try:
            conn.send((False, exc))
        except Exception:  # unpicklable error
            conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()
