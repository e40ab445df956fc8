"""Determinism of the bound engines: results depend on the input and the seed only.

Two things besides the seed steer a float computation here: the number of BLAS threads
(OpenBLAS splits reductions differently, and the last bits then steer the non-convex local
searches, e.g. SLSQP in the formation witness search, onto other local optima) and wall-clock
budgets (none are left: every budget of :mod:`nnverify.bounds` is a count of nodes, iterations or
candidates). :func:`deterministic_blas` pins every loaded BLAS to one thread while an engine runs;
the engines' matrices are small (at most a few hundred rows), so nothing is lost.

threadpoolctl only limits libraries already loaded, so the libraries the engines load lazily
(SciPy's own OpenBLAS, through scipy.linalg / scipy.optimize) are imported first.
"""

from __future__ import annotations

import contextlib
import importlib
import functools
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["deterministic_blas", "single_threaded"]

F = TypeVar("F", bound=Callable[..., Any])

_DEPTH = [0]


@contextlib.contextmanager
def deterministic_blas() -> Iterator[None]:
    """Run the enclosed computation with every BLAS library limited to one thread (re-entrant)."""
    if _DEPTH[0]:
        _DEPTH[0] += 1
        try:
            yield
        finally:
            _DEPTH[0] -= 1
        return
    for name in ("scipy.linalg", "scipy.optimize"):  # load SciPy's own BLAS so that the limit covers it
        importlib.import_module(name)
    from threadpoolctl import threadpool_limits

    _DEPTH[0] += 1
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
    finally:
        _DEPTH[0] -= 1


def single_threaded(fn: F) -> F:
    """Decorator: run ``fn`` under :func:`deterministic_blas`."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with deterministic_blas():
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
