"""A corrected formation bound over the WHOLE sublevel set (every component), for triangulated graphs.

For x in Psi, ||R(x)^T e(x)||^2 = sum_i ||y_i||^2 < sum_i delta_i^2 (V_{U_i}(0) lies in the ball of
radius delta_i, (eq:defCv)), and ||R^T e|| >= sigma_M(R) ||e|| with sigma_M(R)^2 = lambda_min(G),
G = R R^T, G_kl = (B^T B)_kl <z_k, z_l>. When every two edges k = (i, a), l = (i, b) sharing an
agent close a triangle of the graph (edge m = (a, b) exists: the triangle, K_4, ...), G depends on
the squared lengths l = d^2 + e only and linearly:

    G_kk = 2 l_k,   G_kl = (l_k + l_l - l_m) / 2,   so   G = G(d^2) + L(e).

With s0^2 <= lambda_min(G(d^2)) and kappa^2 >= lambda_max(H), H_kl = <L(E_k), L(E_l)>_F (both
certified exactly), lambda_min(G(x)) >= s0^2 - ||L(e)||_F >= s0^2 - kappa ||e(x)|| at EVERY x,
whichever flip or realisation it belongs to (no neighbourhood of one realisation is assumed).
Hence on Psi ∩ {||e|| <= beta} with s0^2 > kappa beta:

    ||e|| <= sqrt(sum_i delta_i^2 / (s0^2 - kappa beta)),

iterated from beta = r (each iterate is a bound). Every step is evaluated in ``flint.arb``;
:func:`verify_gram` re-derives the chain from the certificate alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

import nnverify.bounds.formation_exact as X
from nnverify.bounds.formation_cert import certified_lower_eig, certified_upper_eig
from nnverify.bounds.formation_geom import FormationData

__all__ = ["GramCertificate", "gram_certificate", "triangle_closure", "verify_gram"]

PREC = 256
_ITERATIONS = 40


@dataclass(frozen=True)
class GramCertificate:
    """Data of the whole-sublevel-set Gram bound; re-checked by :func:`verify_gram`."""

    s0_sq: flint.fmpq  # <= lambda_min(G(d^2))
    kappa_sq: flint.fmpq  # >= lambda_max(H)
    r_sq: Any  # r^2 (exact)
    delta_sq_sum: flint.fmpq  # >= sum_i delta_i^2
    bound: float  # the first step sqrt(dsum / (s0^2 - kappa r)), rounded up
    refined: float  # after the beta iteration, rounded up


def triangle_closure(F: FormationData) -> tuple[dict[tuple[int, int], int] | None, str | None]:
    """For every pair of edges k < l sharing an agent, the edge m closing the triangle; or (None, reason)."""
    index = {}
    for k, (a, b) in enumerate(zip(F.tails.tolist(), F.heads.tolist())):
        index[(min(a, b), max(a, b))] = k
    ends = [(a, b) for a, b in zip(F.tails.tolist(), F.heads.tolist())]
    closing: dict[tuple[int, int], int] = {}
    for k in range(F.n_edges):
        for l in range(k + 1, F.n_edges):
            shared = set(ends[k]) & set(ends[l])
            if not shared:
                continue
            i = shared.pop()
            a = ends[k][0] if ends[k][1] == i else ends[k][1]
            b = ends[l][0] if ends[l][1] == i else ends[l][1]
            m = index.get((min(a, b), max(a, b)))
            if m is None:
                return None, (f"edges {ends[k]} and {ends[l]} share agent {i} but ({a}, {b}) is not an edge: "
                              "R R^T is not a function of the edge lengths (the Gram bound needs every two "
                              "adjacent edges to close a triangle)")
            closing[(k, l)] = m
    return closing, None


def _pencil(F: FormationData, closing: dict[tuple[int, int], int]) -> list[list[list[flint.fmpq]]]:
    """L(E_j) for j = 0..M-1: the matrices with G(l) = sum_j l_j L(E_j), exactly."""
    M = F.n_edges
    out = [[[flint.fmpq(0)] * M for _ in range(M)] for _ in range(M)]
    half = flint.fmpq(1, 2)
    for k in range(M):
        out[k][k][k] = flint.fmpq(2)
    for (k, l), m in closing.items():
        for j, c in ((k, half), (l, half), (m, -half)):
            out[j][k][l] += c
            out[j][l][k] += c
    return out


def _combine(pencil: list[list[list[flint.fmpq]]], coeffs: list[flint.fmpq]) -> list[list[flint.fmpq]]:
    M = len(coeffs)
    return [[sum((coeffs[j] * pencil[j][a][b] for j in range(M)), flint.fmpq(0)) for b in range(M)]
            for a in range(M)]


def _frobenius_gram(pencil: list[list[list[flint.fmpq]]]) -> list[list[flint.fmpq]]:
    M = len(pencil)
    return [[sum((pencil[j][a][b] * pencil[k][a][b] for a in range(M) for b in range(M)), flint.fmpq(0))
             for k in range(M)] for j in range(M)]


def _chain(s0_sq: flint.fmpq, kappa_sq: flint.fmpq, r_sq: Any, dsum: flint.fmpq) -> tuple[Any, Any] | None:
    """(first bound, refined bound) as arb balls, or None when s0^2 <= kappa r."""
    kappa = flint.arb(kappa_sq).sqrt()
    beta = X.arb_of(r_sq).sqrt()
    s0 = flint.arb(s0_sq)
    d = flint.arb(dsum)
    if not (s0 - kappa * beta > 0):
        return None
    first = (d / (s0 - kappa * beta)).sqrt()
    best = flint.arb(first.upper())
    if best.upper() > beta.upper():
        best = flint.arb(beta.upper())
    for _ in range(_ITERATIONS):
        den = s0 - kappa * best
        if not (den > 0):
            break
        nb = (d / den).sqrt()
        if not (nb.upper() < best.upper()):
            break
        best = flint.arb(nb.upper())
    return first, best


def gram_certificate(F: FormationData, r_sq: Any, delta_sq_sum: flint.fmpq, *,
                     d2_exact: list[Any]) -> tuple[GramCertificate | None, str | None]:
    """The Gram bound over all of Psi ∩ {||e|| <= r}, or (None, reason)."""
    closing, reason = triangle_closure(F)
    if closing is None:
        return None, reason
    if not X.all_rational(d2_exact):
        return None, "the Gram bound needs rational d_k^2"
    pencil = _pencil(F, closing)
    G0 = _combine(pencil, list(d2_exact))
    G0f = np.array([[float(v) for v in row] for row in G0])
    ev0 = float(np.linalg.eigvalsh(G0f)[0])
    if ev0 <= 0:
        return None, "R R^T at the desired lengths is singular: the desired shape is not infinitesimally rigid"
    s0_sq = certified_lower_eig(G0, ev0)
    if s0_sq is None:
        return None, "could not certify lambda_min(R R^T) at the desired lengths exactly"
    H = _frobenius_gram(pencil)
    kappa_sq = certified_upper_eig(H, float(np.linalg.eigvalsh(np.array([[float(v) for v in row] for row in H]))[-1]))
    with flint.ctx.workprec(PREC):
        out = _chain(s0_sq, kappa_sq, r_sq, delta_sq_sum)
        if out is None:
            return None, ("the initial error r is too large for the Gram bound (needs lambda_min(R R^T)(d^2) > "
                          "kappa r, i.e. no singular framework in the sublevel set of J as this bound sees it)")
        first, best = out
        cert = GramCertificate(s0_sq=s0_sq, kappa_sq=kappa_sq, r_sq=r_sq, delta_sq_sum=delta_sq_sum,
                               bound=X.float_up(first), refined=X.float_up(best))
    verify_gram(F, cert, d2_exact=d2_exact)
    return cert, None


def verify_gram(F: FormationData, cert: GramCertificate, *, d2_exact: list[Any]) -> float:
    """Independent re-check of a :class:`GramCertificate`; returns the refined bound.

    Raises
    ------
    NotCertified
        If any condition fails.
    """
    closing, _ = triangle_closure(F)
    X.require(closing is not None, "Gram certificate: an adjacent edge pair does not close a triangle")
    pencil = _pencil(F, closing)
    G0 = _combine(pencil, list(d2_exact))
    n = len(G0)
    X.require(cert.s0_sq > 0 and X.positive_definite(
        [[G0[a][b] - (cert.s0_sq if a == b else 0) for b in range(n)] for a in range(n)]),
        "Gram certificate: G(d^2) - s0^2 I is not positive definite")
    H = _frobenius_gram(pencil)
    X.require(X.positive_definite([[(cert.kappa_sq if a == b else 0) - H[a][b] for b in range(n)] for a in range(n)]),
              "Gram certificate: kappa^2 I - H is not positive definite")
    with flint.ctx.workprec(PREC):
        out = _chain(cert.s0_sq, cert.kappa_sq, cert.r_sq, cert.delta_sq_sum)
        X.require(out is not None, "Gram certificate: s0^2 > kappa r fails")
        first, best = out
        X.require(bool(first <= cert.bound) and bool(best <= cert.refined),
                  "Gram certificate: the stated bounds are not upper bounds")
    return cert.refined
