"""Progress on stderr through tqdm (bottom floor: imports only tqdm, and only when a bar is made,
so the CLI starts fast).

:func:`progress_bar` is a counted bar (Monte Carlo samples); :func:`phase` shows one long step
whose progress cannot be counted (the worst case of ``bound``, the audit, the PDF) as a line with
its elapsed time, refreshed from a daemon thread. Both are silent when ``enabled`` is False
(``--quiet``, ``--no-progress``, ``--json`` runs in tests) and, by tqdm's own rule, when stderr is
not a terminal -- logs of CI runs stay clean.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from tqdm import tqdm

__all__ = ["phase", "progress_bar"]


def progress_bar(total: int, label: str = "", *, enabled: bool = True, stream: TextIO | None = None,
                 unit: str = "sample") -> tqdm:
    """A tqdm bar of ``total`` units on ``stream`` (stderr), or a disabled one.

    ``enabled=True`` still leaves the bar off when the stream is not a terminal (tqdm's
    ``disable=None``); use it as a context manager.
    """
    from tqdm import tqdm

    return tqdm(total=max(int(total), 0), desc=label or None, unit=unit, file=stream or sys.stderr,
                disable=None if enabled else True, dynamic_ncols=True, leave=False)


@contextmanager
def phase(label: str, *, enabled: bool = True, stream: TextIO | None = None,
          refresh: float = 0.5) -> Iterator[Any]:
    """Show ``label`` with a running clock while the body runs (one unit, done at the end)."""
    if not enabled:  # nothing to show: no bar (and no tqdm import)
        yield _Off()
        return
    from tqdm import tqdm

    bar = tqdm(total=1, desc=label, file=stream or sys.stderr, disable=None if enabled else True,
               bar_format="{desc}: {elapsed}{postfix}", leave=False)
    stop = threading.Event()
    ticker = None
    if not bar.disable:
        def tick() -> None:
            while not stop.wait(refresh):
                bar.refresh()

        ticker = threading.Thread(target=tick, name=f"progress {label}", daemon=True)
        ticker.start()
    try:
        yield bar
        bar.update(1)
    finally:
        stop.set()
        if ticker is not None:
            ticker.join()
        bar.close()


class _Off:
    """The bar of a disabled :func:`phase`: accepts tqdm's calls and shows nothing."""

    disable = True

    def update(self, n: float = 1) -> None:
        pass

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def set_description(self, desc: str | None = None, refresh: bool = True) -> None:
        pass
