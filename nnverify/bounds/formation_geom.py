"""Float kernels of the formation closed loop (bounds-B): e, R(z), the request and Jacobians.

Notation of (eq:error_vec)/(eq:cl_z_nnc): z_k = x_i - x_j for edge k = (i, j),
e_k = ||z_k||^2 - d_k^2, D_z = diag(z_1, ..., z_M), the rigidity matrix
R(z) = D_z^T (B^T ⊗ I_m) (M x Nm) and y = R(z)^T e = (B ⊗ I_m) D_z e, so that agent i
requests -y_i. All functions take a flat or (N, m) float state and a :class:`FormationData`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnverify.tolerances import MIN_DAMPING, NEWTON_RTOL


@dataclass(frozen=True, eq=False)
class FormationData:
    """Float structure of a formation system (no validation; built by bounds_formation)."""

    n: int
    m: int
    tails: np.ndarray
    heads: np.ndarray
    B: np.ndarray  # (N, M) incidence
    d2: np.ndarray  # (M,) d_k^2

    @property
    def n_edges(self) -> int:
        return int(self.tails.shape[0])


def as_points(F: FormationData, x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=float).reshape(F.n, F.m)


def edge_vectors(F: FormationData, x: np.ndarray) -> np.ndarray:
    X = as_points(F, x)
    return X[F.tails] - X[F.heads]


def error(F: FormationData, x: np.ndarray) -> np.ndarray:
    """e of (eq:error_vec)."""
    z = edge_vectors(F, x)
    return np.einsum("km,km->k", z, z) - F.d2


def rigidity_matrix(F: FormationData, z: np.ndarray) -> np.ndarray:
    """R(z) = D_z^T (B^T ⊗ I_m): row k has z_k at agent i and -z_k at agent j."""
    M = F.n_edges
    R = np.zeros((M, F.n, F.m))
    ar = np.arange(M)
    R[ar, F.tails] = z
    R[ar, F.heads] = -z
    return R.reshape(M, F.n * F.m)


def stress_force(F: FormationData, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (z, e, y) with y = (B ⊗ I_m) D_z e of shape (N, m); the request is -y."""
    z = edge_vectors(F, x)
    e = np.einsum("km,km->k", z, z) - F.d2
    y = F.B @ (z * e[:, None])
    return z, e, y


def force_jacobian(F: FormationData, z: np.ndarray, e: np.ndarray) -> np.ndarray:
    """d y / d x (Nm x Nm): (B ⊗ I) blockdiag(e_k I + 2 z_k z_k^T) (B^T ⊗ I)."""
    m, n = F.m, F.n
    blocks = e[:, None, None] * np.eye(m)[None] + 2.0 * z[:, :, None] * z[:, None, :]
    J = np.einsum("ik,jk,kab->iajb", F.B, F.B, blocks, optimize=False)
    return J.reshape(n * m, n * m)


def gauss_newton_realisation(F: FormationData, x0: np.ndarray, *, iters: int = 60,
                             tol: float = NEWTON_RTOL, step=None) -> tuple[np.ndarray, float]:
    """Solve e(x) = 0 from x0 by damped minimum-norm Gauss-Newton steps; return (x, ||e(x)||).

    ``step(x, e)`` gives the step dx with 2 R(x) dx = -e (None: no step, stop); the default is a
    dense least-squares solve, the large-N bound passes a sparse one.
    """
    if step is None:
        def step(x: np.ndarray, e: np.ndarray) -> np.ndarray:
            return np.linalg.lstsq(2.0 * rigidity_matrix(F, edge_vectors(F, x)), -e, rcond=None)[0]
    x = np.asarray(x0, dtype=float).reshape(-1).copy()
    e = error(F, x)
    best = float(np.linalg.norm(e))
    for _ in range(iters):
        if best <= tol * (1.0 + float(np.max(F.d2))):
            break
        dx = step(x, e)
        if dx is None:
            break
        lam = 1.0
        while lam > MIN_DAMPING:
            xn = x + lam * dx
            en = error(F, xn)
            nn = float(np.linalg.norm(en))
            if nn < best:
                x, e, best = xn, en, nn
                break
            lam *= 0.5
        else:
            break
    return x, best
