"""Per-agent next-event times of the event-queue engine (private).

A two-level tournament: the keys of all agents in blocks of ``BLOCK``, and the minimum of every
block.  Setting the keys of some agents recomputes the minima of their blocks only; the agents
whose key is at most a bound are found from the block minima and the keys of the blocks below the
bound.  (A binary heap would do the same in O(log N) per key, but one numpy call per event on the
block minima costs less than a Python heap operation per changed agent.)
"""

from __future__ import annotations

import numpy as np

BLOCK = 64


class EventKeys:
    def __init__(self, n: int) -> None:
        self.n = n
        nb = max(1, -(-n // BLOCK))
        self.keys = np.full(nb * BLOCK, np.inf)
        self.block = np.full(nb, np.inf)

    def set(self, R: np.ndarray, keys: np.ndarray) -> None:
        """keys[R] = keys and the minima of the blocks of R."""
        if R.size == 0:
            return
        self.keys[R] = keys
        b = np.unique(R // BLOCK)
        self.block[b] = self.keys.reshape(-1, BLOCK)[b].min(axis=1)

    def reset(self) -> None:
        self.keys[:] = np.inf
        self.block[:] = np.inf

    def smallest(self) -> float:
        return float(self.block.min())

    def below(self, lim: float) -> np.ndarray:
        """The agents whose key is <= lim (ascending)."""
        b = np.nonzero(self.block <= lim)[0]
        if b.size == 0:
            return np.zeros(0, dtype=int)
        r, c = np.nonzero(self.keys.reshape(-1, BLOCK)[b] <= lim)
        return b[r] * BLOCK + c
