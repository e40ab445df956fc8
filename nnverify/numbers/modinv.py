"""Inverses in Q[x]/(f) by a multi-modular method, each result verified exactly.

The extended Euclidean algorithm over Q (``fmpq_poly.xgcd``) suffers from intermediate
coefficient growth: for a field of degree 120 it takes ~25 ms although the inverse has
coefficients of only ~80 bits.  Here the inverse of ``a = A / d`` (A an integer polynomial) is
computed modulo word-size primes p (``nmod_poly.xgcd``, microseconds), combined by the Chinese
remainder theorem, and its rational coefficients are recovered by rational reconstruction.
The candidate ``s`` is accepted only when ``a * s == 1 (mod f)`` holds exactly in Q[x], so a wrong
reconstruction (too few primes) is never returned: more primes are added, and beyond
``_MAX_PRIMES`` (and for fields of small degree) the exact Euclidean algorithm decides.  The result is the unique inverse, so it
is identical to the one of ``xgcd``.
"""

from __future__ import annotations

import math

import flint

__all__ = ["poly_inverse"]

_MAX_PRIMES = 24  # ~1490 bits: inverses of height up to ~700 bits; beyond, xgcd is as fast
_MIN_DEGREE = 16  # below, the Euclidean algorithm over Q is faster
_PRIMES: list[int] = []


def _prime(i: int) -> int:
    """The i-th prime below 2^62 (descending; computed once)."""
    while len(_PRIMES) <= i:
        n = (_PRIMES[-1] if _PRIMES else (1 << 62) + 1) - 2
        while not flint.fmpz(n).is_prime():
            n -= 2
        _PRIMES.append(n)
    return _PRIMES[i]


def _ratrec(a: int, N: int, B: int) -> tuple[int, int] | None:
    """(u, v) with u = a v (mod N), |u| <= B, 0 < v <= B, or None (half-extended Euclid)."""
    r0, r1 = N, a % N
    s0, s1 = 0, 1
    while r1 > B:
        q = r0 // r1
        r0, r1 = r1, r0 - q * r1
        s0, s1 = s1, s0 - q * s1
    if s1 == 0 or abs(s1) > B:
        return None
    return (r1, s1) if s1 > 0 else (-r1, -s1)


def _candidate(res: list[int], N: int) -> flint.fmpq_poly | None:
    """The polynomial with rational coefficients congruent to ``res`` mod N (common denominator)."""
    B = math.isqrt(N // 2)
    half = N // 2
    D = 1
    for r in res:
        x = (r * D) % N
        if x > half:
            x -= N
        if abs(x) <= B:
            continue
        got = _ratrec(x, N, B)
        if got is None:
            return None
        D *= got[1]
    nums = []
    for r in res:
        x = (r * D) % N
        nums.append(x - N if x > half else x)
    return flint.fmpq_poly(nums) / D


def poly_inverse(b: flint.fmpq_poly, modulus: flint.fmpq_poly) -> flint.fmpq_poly:
    """s with b s = 1 mod ``modulus`` (irreducible over Q, b non-zero of smaller degree)."""
    if modulus.degree() < _MIN_DEGREE:
        g, s, _ = b.xgcd(modulus)
        return s / g[0]
    A = b.numer()
    d = int(b.denom())
    Fz = modulus.numer()
    n = modulus.degree()
    lead = int(Fz[n])
    Fp_cache: dict[int, flint.nmod_poly] = {}
    R = flint.fmpz_poly([])  # CRT residues of the coefficients of A^-1, modulo N
    N = flint.fmpz(1)
    used = 0
    check_at = 3
    i = 0
    while used < _MAX_PRIMES:
        p = _prime(i)
        i += 1
        if lead % p == 0 or d % p == 0:
            continue
        Fp = Fp_cache.get(p)
        if Fp is None:
            Fp = Fp_cache[p] = flint.nmod_poly(Fz, p)
        g, s, _ = flint.nmod_poly(A, p).xgcd(Fp)
        if g.degree() != 0:
            continue  # A and f share a factor mod p: an unlucky prime
        s = s * pow(int(g[0]), -1, p)
        if used:
            s = (s - flint.nmod_poly(R, p)) * pow(int(N % p), -1, p)
        R = R + flint.fmpz_poly([int(c) for c in s.coeffs()]) * N
        N *= p
        used += 1
        if used >= check_at:
            check_at = 2 * used
            cand = _candidate([int(c) for c in R.coeffs()], int(N))
            if cand is not None:
                cand = cand * d  # the inverse of A / d is d A^-1
                if ((b * cand) % modulus) == 1:
                    return cand
    g, s, _ = b.xgcd(modulus)
    return s / g[0]
