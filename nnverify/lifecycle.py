"""Clean-up actions that must run if the process is told to stop (bottom floor, private).

A SIGTERM or a Ctrl-C can arrive anywhere -- also inside a ``__del__`` or an at-fork hook (the
logging module's), where an exception raised by a signal handler is printed and swallowed. So the
command line does not turn SIGTERM or SIGINT into an exception: its handler calls :func:`run_cleanups` (terminate worker processes, remove a
report's staging folder and lock) and ends the process with ``os._exit``. Code that owns such a
resource registers an action with :func:`cleanup_on_terminate` for as long as it holds it.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["cleanup_on_terminate", "forget_cleanups", "run_cleanups"]

_ACTIONS: dict[int, Callable[[], object]] = {}
_COUNTER = itertools.count()


@contextmanager
def cleanup_on_terminate(action: Callable[[], object]) -> Iterator[None]:
    """Register ``action`` while the body runs (it does not run on a normal exit)."""
    key = next(_COUNTER)
    _ACTIONS[key] = action
    try:
        yield
    finally:
        _ACTIONS.pop(key, None)


def run_cleanups() -> None:
    """Run every registered action, newest first; an action that fails does not stop the others."""
    for key in sorted(_ACTIONS, reverse=True):
        action = _ACTIONS.pop(key, None)
        if action is None:
            continue
        try:
            action()
        except BaseException:  # noqa: BLE001, S110 - best effort while stopping
            pass


def forget_cleanups() -> None:
    """Drop every registered action (a forked worker must never run its parent's clean-ups)."""
    _ACTIONS.clear()
