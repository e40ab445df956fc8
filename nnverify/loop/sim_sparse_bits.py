"""Per-agent action sets as integer bit codes (private; the sparse engine's row reductions).

A boolean (N, p) mask of per-agent action sets is reduced along its short axis (card, first
element, equality, inclusion) at every event.  numpy reduces a short trailing axis slowly (an
inner loop of length p per row); one small integer product turns each row into a code
sum_a 2^a [a in A_i] instead, and the reductions become table look-ups and 1-D integer
operations on N entries.
"""

from __future__ import annotations

import numpy as np

MAX_BITS = 16  # action sets of up to 16 actions per agent (2^16-entry tables)


class RowCodes:
    """Bit codes of the rows of (N, p) boolean masks, with popcount and lowest-bit tables."""

    def __init__(self, p: int) -> None:
        if p > MAX_BITS:
            raise ValueError(f"RowCodes: at most {MAX_BITS} actions per agent, got {p}")
        self.p = p
        dt = np.uint8 if p <= 8 else np.uint16
        self.dtype = dt
        self.weights = (1 << np.arange(p)).astype(dt)
        codes = np.arange(1 << p)
        pop = np.zeros(1 << p, dtype=np.int64)
        for a in range(p):
            pop += (codes >> a) & 1
        self.pop = pop
        low = np.zeros(1 << p, dtype=np.int64)  # index of the lowest set bit (0 for the empty set)
        for a in reversed(range(p)):
            low[(codes >> a) & 1 == 1] = a
        self.low = low
        self.full = (1 << p) - 1

    def code(self, M: np.ndarray) -> np.ndarray:
        """sum_a 2^a M[i, a] for every row i (int64)."""
        return (np.ascontiguousarray(M).view(np.uint8) @ self.weights).astype(np.int64)

    def mask(self, codes: np.ndarray) -> np.ndarray:
        """The boolean (N, p) mask of the codes."""
        return ((codes[:, None] >> np.arange(self.p)) & 1).astype(bool)
