"""Ordered parallel map over tasks on a :class:`concurrent.futures.Executor` (private).

Results come back in task order whatever the executor or the number of workers, and each task
carries its own seed, so a study's outcome does not depend on either. Without an executor,
``workers == 1`` runs in-process (no side process is started) and ``workers > 1`` starts a
:class:`~concurrent.futures.ProcessPoolExecutor` (``fork`` start method where the platform has
it: the parent's imports are inherited) that is shut down before returning.

Workers die with their parent: on Linux each worker asks the kernel for SIGTERM when the parent
dies (``PR_SET_PDEATHSIG``, covers a SIGKILL of the parent), and an exception or interrupt in the
parent terminates the pool's processes before it propagates, and so does a SIGTERM of the
command line (:mod:`nnverify.lifecycle`).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from nnverify.errors import InvalidInput
from nnverify.lifecycle import cleanup_on_terminate, forget_cleanups

__all__ = ["check_workers", "die_with_parent", "ordered_map", "process_pool", "uses_processes"]


def check_workers(workers: object, where: str = "workers") -> int:
    """``workers`` as a positive int, else :class:`InvalidInput`."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"{where} must be a positive integer, got {workers!r}")
    return workers


def check_executor(executor: object) -> None:
    """Raise :class:`InvalidInput` unless ``executor`` is None or a concurrent.futures.Executor."""
    if executor is not None and not isinstance(executor, cf.Executor):
        raise InvalidInput(f"executor must be a concurrent.futures.Executor, got {type(executor).__name__}")


def die_with_parent(parent: int | None = None) -> None:
    """Worker initializer: ask for SIGTERM when the parent process dies (Linux; no-op elsewhere).

    ``parent`` is the pid that started the pool: if it died before this call (so the kernel
    will never send the signal), the worker ends at once.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            pass
    if parent is not None and os.getppid() != parent:
        os._exit(1)  # the parent died between fork and prctl
    # a worker must not run the parent's stop-signal handler and clean-ups (they are the parent's)
    forget_cleanups()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which stops the pool


def _context() -> Any:
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def _kill(executor: cf.Executor) -> None:
    """Stop an executor now: cancel pending work and terminate its worker processes."""
    procs = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


def _terminate_now(executor: cf.Executor) -> None:
    """From a signal handler: SIGTERM every worker, taking no lock (the interrupted code may hold one)."""
    for pid in list((getattr(executor, "_processes", None) or {}).keys()):
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass


@contextmanager
def process_pool(workers: int) -> Iterator[cf.ProcessPoolExecutor]:
    """A ProcessPoolExecutor whose workers die with the parent and are killed on any exception."""
    ex = cf.ProcessPoolExecutor(max_workers=check_workers(workers), mp_context=_context(),
                                initializer=die_with_parent, initargs=(os.getpid(),))
    try:
        with cleanup_on_terminate(lambda: _terminate_now(ex)):
            yield ex
    except BaseException:
        _kill(ex)
        raise
    ex.shutdown(wait=True)


def uses_processes(executor: cf.Executor | None) -> bool:
    """True when work submitted to ``executor`` runs in other processes (so it is pickled)."""
    return executor is None or isinstance(executor, cf.ProcessPoolExecutor)


def _drain(fn: Callable[[Any], Any], tasks: Sequence[Any], ex: cf.Executor, progress: Any,
           w: list[int]) -> list[Any]:
    futures = {ex.submit(fn, t): k for k, t in enumerate(tasks)}
    results: list[Any] = [None] * len(tasks)
    try:
        for fut in cf.as_completed(futures):
            k = futures[fut]
            results[k] = fut.result()
            if progress is not None:
                progress.update(w[k])
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return results


def ordered_map(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    workers: int = 2,
    executor: cf.Executor | None = None,
    progress: Any = None,
    weights: Sequence[int] | None = None,
) -> list[Any]:
    """``[fn(t) for t in tasks]`` in task order, on ``executor`` or ``workers`` processes.

    Parameters
    ----------
    fn, tasks
        A picklable function (module level) and its arguments.
    workers : int
        Used when ``executor`` is None: 1 runs in-process, more starts a process pool.
    executor : concurrent.futures.Executor, optional
        Any executor (process, thread, a Dask client's executor); the caller owns it.
    progress : object with ``update(n)``, optional
        E.g. a tqdm bar; ``weights[k]`` units per task k (default 1 each).

    Raises
    ------
    InvalidInput
        ``workers`` is not a positive integer, ``executor`` is not an Executor, or the weights
        do not match the tasks.
    """
    check_workers(workers)
    check_executor(executor)
    n = len(tasks)
    w = [1] * n if weights is None else [int(x) for x in weights]
    if len(w) != n:
        raise InvalidInput(f"ordered_map: {len(w)} weights for {n} tasks")
    if executor is not None:
        return _drain(fn, tasks, executor, progress, w)
    if workers == 1 or n <= 1:
        out = []
        for k, t in enumerate(tasks):
            out.append(fn(t))
            if progress is not None:
                progress.update(w[k])
        return out
    with process_pool(min(workers, n)) as ex:
        return _drain(fn, tasks, ex, progress, w)
