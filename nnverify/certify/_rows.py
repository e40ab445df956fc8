"""Rational rows stored as integers, for certificates and results (plain data, no checking).

A vertex enumeration returns its vertices as integer numerators e_k and divisors d_k > 0;
turning thousands of them into ``flint.fmpq`` tuples (and the checker turning them back into
integers) costs more than the exact checks themselves.  :class:`RationalRows` keeps the integers
and is a read-only sequence of fmpq tuples (row k = e_k / d_k, made on access);
:class:`FacetList` pairs such rows with tight sets, as the ``facets`` of a
:class:`~nnverify.certify._types.PolarCertificate`.  The checker reads the integers directly
(and checks d_k > 0 itself); any other sequence of (normal, tight) pairs is converted as before.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import flint
import numpy as np

__all__ = ["FacetList", "RationalRows"]


class _TupleLike(Sequence):
    """Compares, hashes and concatenates like the tuple of its items (lazy sequences below)."""

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __add__(self, other):
        return tuple(self) + tuple(other)

    def __radd__(self, other):
        return tuple(other) + tuple(self)


class RationalRows(_TupleLike):
    """Rows e_k / d_k: ``numerators`` an int64 array (F, m) or a list of F lists of Python ints,
    ``divisors`` an int64 array (F,) or a list of ints.  Item k is a tuple of fmpq."""

    __slots__ = ("_cache", "divisors", "m", "numerators")

    def __init__(self, numerators: Any, divisors: Any, m: int) -> None:
        self.numerators, self.divisors, self.m = numerators, divisors, m
        self._cache: dict[int, tuple] = {}

    def __len__(self) -> int:
        return len(self.divisors)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        n = len(self)
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError(k)
        v = self._cache.get(k)
        if v is None:
            e, d = self.numerators[k], int(self.divisors[k])
            v = self._cache[k] = tuple(flint.fmpq(int(x), d) for x in e)
        return v

    def __repr__(self) -> str:
        return f"RationalRows({len(self)} rows of dimension {self.m})"

    def __reduce__(self):
        return (RationalRows, (self.numerators, self.divisors, self.m))

    def int64(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(numerators (F, m), divisors (F,)) as int64 arrays when stored so, else None."""
        E, d = self.numerators, self.divisors
        if isinstance(E, np.ndarray) and isinstance(d, np.ndarray) and E.dtype == np.int64 and d.dtype == np.int64:
            return E, d
        return None

    def int_lists(self) -> tuple[list[list[int]], list[int]]:
        """(numerators, divisors) as Python ints."""
        E, d = self.numerators, self.divisors
        return (E.tolist() if isinstance(E, np.ndarray) else [list(map(int, r)) for r in E],
                d.tolist() if isinstance(d, np.ndarray) else list(map(int, d)))


class FacetList(_TupleLike):
    """The (normal, tight set) pairs of a certificate with the normals as :class:`RationalRows`."""

    __slots__ = ("normals", "tights")

    def __init__(self, normals: RationalRows, tights: Sequence[tuple]) -> None:
        self.normals, self.tights = normals, tuple(tights)

    def __len__(self) -> int:
        return len(self.tights)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        return (self.normals[k], self.tights[k])

    def __repr__(self) -> str:
        return f"FacetList({len(self)} facets)"

    def __reduce__(self):
        return (FacetList, (self.normals, self.tights))
