"""Certified enclosure of lambda_2(L) (helper of nnverify.loop.graphs.lambda2_enclosure).

Upper bound (exact): Courant-Fischer, lambda_2 = min over v ⊥ 1, v != 0, of v^T L v / v^T v; the
float Fiedler vector, rounded to rationals and projected onto 1^⊥ exactly, gives an exact
rational Rayleigh quotient >= lambda_2.

Lower bound (ball arithmetic): with J = 1 1^T and c = 2^k >= lambda_N / N, A = L + c J has the
eigenvalue c N (on 1) and the eigenvalues lambda_2 <= ... <= lambda_N of L on 1^⊥, so for
mu < min(lambda_2, c N), A - mu I is positive definite iff mu < lambda_2. By Sylvester's law of inertia A - mu I is positive definite iff
W = V^T A V - mu V^T V is, for any nonsingular V; V is the float eigenvector matrix, W is computed
in arb ball arithmetic (python-flint) and certified positive definite by Gershgorin (positive
diagonal, strictly dominant). A positive definite W also proves V nonsingular.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import flint
import numpy as np

from nnverify.tolerances import LAMBDA2_BACKOFF
from nnverify.errors import InvalidInput
from nnverify.numbers.exact import fmpq_from_float

from nnverify.loop._types import Graph, as_graph
from nnverify.loop._types import laplacian


@dataclass(frozen=True)
class Lambda2Enclosure:
    """lower <= lambda_2(L) <= upper, both exact rationals; ``value`` is the float estimate.

    Attributes
    ----------
    lower, upper : flint.fmpq
    value : float
    method : str
        How ``lower`` was certified ("sylvester-gershgorin (arb)", or "trivial" for 0).
    """

    lower: flint.fmpq
    upper: flint.fmpq
    value: float
    method: str

    def contains(self, x: float) -> bool:
        """True when lower <= x <= upper (x a float, compared exactly)."""
        q = fmpq_from_float(float(x))
        return self.lower <= q <= self.upper


def _rayleigh_upper(G: "Graph", v: np.ndarray) -> flint.fmpq | None:
    q = [fmpq_from_float(float(c)) for c in v]
    mean = sum(q, flint.fmpq(0)) / len(q)
    q = [c - mean for c in q]
    den = sum((c * c for c in q), flint.fmpq(0))
    if den == 0:
        return None
    num = sum(((q[i] - q[j]) ** 2 for i, j in G.edges), flint.fmpq(0))
    return num / den


def _gershgorin_pd(W: "flint.arb_mat", n: int) -> bool:
    """True when every Gershgorin disc of the symmetric ball matrix W lies in (0, inf)."""
    e = W.entries()
    mags = [abs(x) for x in e]
    zero = flint.arb(0)
    for i in range(n):
        row = mags[i * n:(i + 1) * n]
        r = sum(row[:i], zero) + sum(row[i + 1:], zero)
        if not (e[i * n + i] - r > 0):
            return False
    return True


def lambda2_enclosure(G: "Graph", *, max_agents: int = 1000) -> Lambda2Enclosure:
    """Certified rational bounds lower <= lambda_2(L) <= upper (see the module docstring).

    Parameters
    ----------
    G : Graph
    max_agents : int, keyword-only
        The certificate costs O(N^3) ball-arithmetic operations (about 1 s at N = 400);
        larger graphs raise ``InvalidInput`` unless this is raised.

    Raises
    ------
    InvalidInput
        N > max_agents.
    """

    G = as_graph(G, "lambda2_enclosure: G")  # an nnverify Graph, or a networkx graph converted
    n = G.n_agents
    if n > max_agents:
        raise InvalidInput(f"lambda2_enclosure: N = {n} > max_agents = {max_agents} (the certificate is O(N^3))")
    if not G.is_connected:
        return Lambda2Enclosure(flint.fmpq(0), flint.fmpq(0), 0.0, "disconnected: lambda_2 = 0 exactly")
    L = laplacian(G)
    w, V = np.linalg.eigh(L)
    lam = float(w[1])
    upper = _rayleigh_upper(G, V[:, 1])
    if upper is None:  # pragma: no cover - the Fiedler vector is never constant
        upper = flint.fmpq(n)
    # A = L + c 1 1^T with c = 2^k >= lambda_N / N: exact floats, eigenvalue c N >= lambda_N on 1
    c = 2.0 ** math.ceil(math.log2(max(float(w[-1]), 1.0) / n))
    Vb = flint.arb_mat(V.tolist())  # the floats' exact values
    Vt = Vb.transpose()
    W0 = Vt * flint.arb_mat((L + c).tolist()) * Vb
    Gram = Vt * Vb
    for gap in LAMBDA2_BACKOFF:
        mu = fmpq_from_float(lam * (1.0 - gap))
        if not (0 < mu < fmpq_from_float(c * n)):
            break
        mu_b = flint.arb(int(mu.p)) / flint.arb(int(mu.q))
        if _gershgorin_pd(W0 - Gram * mu_b, n):
            return Lambda2Enclosure(mu, upper, lam, "sylvester-gershgorin (arb)")
    return Lambda2Enclosure(flint.fmpq(0), upper, lam, "trivial (L is positive semidefinite)")
