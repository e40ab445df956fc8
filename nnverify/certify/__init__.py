"""Independent exact checkers of the certificates (delta of (eq:defCv), (A1), A - c I > 0).

They share no code with the constructions in :mod:`nnverify.geometry`: a certificate is proven
here from its own data, so a bug in a construction cannot confirm itself.
"""

from nnverify.certify.delta import (
    PolarCertificate,
    PolygonCertificate,
    verify_delta_certificate,
    verify_polar_certificate,
)
from nnverify.certify.spd import verified_pd

__all__ = [
    "PolarCertificate",
    "PolygonCertificate",
    "verify_delta_certificate",
    "verify_polar_certificate",
    "verified_pd",
]
