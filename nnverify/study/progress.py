"""A minimal progress bar on stderr (no tqdm dependency).

On a terminal the bar redraws in place (``\\r``); on a pipe or file it prints a line at every
10 % so logs stay short. ``enabled=False`` silences it (used for ``--json`` runs in tests).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Progress of ``total`` units of work, written to ``stream`` (stderr by default).

    Parameters
    ----------
    total : int
        Number of units (samples).
    label : str
        Shown before the bar.
    enabled : bool
        When False nothing is written.
    stream : file-like or None
        Defaults to ``sys.stderr`` (looked up at construction time).
    width : int
        Bar width in characters on a terminal.
    """

    def __init__(
        self, total: int, label: str = "", *, enabled: bool = True, stream: TextIO | None = None, width: int = 30
    ) -> None:
        self.total = max(int(total), 0)
        self.label = label
        self.enabled = bool(enabled) and self.total > 0
        self.stream = sys.stderr if stream is None else stream
        self.width = int(width)
        self.done = 0
        self._t0 = time.perf_counter()
        self._last_decile = -1
        self._last_draw = 0.0
        isatty = getattr(self.stream, "isatty", None)
        self._tty = bool(isatty()) if callable(isatty) else False

    def update(self, n: int = 1) -> None:
        """Record ``n`` more finished units and redraw if due."""
        self.done = min(self.total, self.done + int(n))
        if not self.enabled:
            return
        now = time.perf_counter()
        if self._tty:
            if now - self._last_draw >= 0.1 or self.done == self.total:
                self._last_draw = now
                self._draw(now, end="")
        else:
            decile = (10 * self.done) // self.total
            if decile != self._last_decile:
                self._last_decile = decile
                self._draw(now, end="\n")

    def _draw(self, now: float, *, end: str) -> None:
        frac = self.done / self.total
        elapsed = now - self._t0
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        head = f"{self.label} " if self.label else ""
        if self._tty:
            filled = int(round(frac * self.width))
            bar = "#" * filled + "-" * (self.width - filled)
            text = f"\r{head}[{bar}] {self.done}/{self.total} {elapsed:5.1f}s eta {eta:5.1f}s"
        else:
            text = f"{head}{self.done}/{self.total} ({100 * frac:.0f}%) {elapsed:.1f}s"
        self.stream.write(text + end)
        self.stream.flush()

    def close(self) -> None:
        """Finish the bar (a newline on a terminal)."""
        if self.enabled and self._tty:
            self._draw(time.perf_counter(), end="\n")
        self.enabled = False

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
