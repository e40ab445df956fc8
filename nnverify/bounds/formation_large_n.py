"""The minimally rigid formation bound for many agents (the large-N face of formation_cert).

The construction and the checker are :func:`nnverify.bounds.formation_cert.rigid_certificate`
and :func:`~nnverify.bounds.formation_cert.verify_rigid` (proof: ``proofs/prop2_corrected.py``):
a rational near-realisation p~ of the distances, s^2 <= lambda_min of the Gram matrix
R(p~) R(p~)^T, Lam >= lambda_max(L), eps = ||e(p~)||, and the ball-arithmetic chain giving
sigma_min(R) >= s_lo on the certified neighbourhood, hence ||e|| <= sqrt(sum_i delta_i^2) / s_lo.
For many agents (``large=True``) the realisation is a sparse Gauss-Newton, the eigenvalue guesses
come from shift-invert Lanczos, and the two matrix inequalities R R^T - s^2 I > 0 and
Lam I - L > 0 are proven by the verified float Cholesky of :mod:`nnverify.certify.spd` (a
rigorous residual bound decided over Q) instead of an exact elimination on rationals whose size
grows with N: at N = 1000 on the triangular-lattice patch the whole certificate takes seconds.

The bound is as good as sigma_min(R): on a triangle strip it falls like N^-2 (s ~ 4e-5 at
N = 1000), on the lattice patch of :func:`nnverify.loop.lattice.lattice_patch_graph` only like
N^-1.2 (s ~ 2.4e-3 at N = 1000).
"""

from __future__ import annotations

from typing import Any

import flint
import numpy as np

from nnverify.bounds.formation_cert import (
    SPARSE_RIGID_MIN_AGENTS,
    RigidCertificate,
    rigid_certificate,
    verify_rigid,
)
from nnverify.bounds.formation_geom import FormationData

__all__ = ["SPARSE_RIGID_MIN_AGENTS", "rigid_certificate_sparse", "verify_rigid_sparse"]


def rigid_certificate_sparse(F: FormationData, start: np.ndarray, r_sq: Any, delta_sq_sum: flint.fmpq, *,
                             d2_exact: list[Any], x0_exact: list[Any] | None
                             ) -> tuple[RigidCertificate | None, str | None]:
    """:func:`~nnverify.bounds.formation_cert.rigid_certificate` with the large-N steps at any size."""
    return rigid_certificate(F, start, r_sq, delta_sq_sum, d2_exact=d2_exact, x0_exact=x0_exact, large=True)


def verify_rigid_sparse(F: FormationData, cert: RigidCertificate, *, d2_exact: list[Any],
                        x0_exact: list[Any] | None) -> float:
    """:func:`~nnverify.bounds.formation_cert.verify_rigid` with the verified float PD test.

    Raises
    ------
    NotCertified
        If any condition fails.
    """
    return verify_rigid(F, cert, d2_exact=d2_exact, x0_exact=x0_exact, large=True)
