"""Independent exact checkers of the certificates (delta of (eq:defCv), (A1)).

They share no code with the constructions in :mod:`nnverify.geometry`: a certificate is proven
here from its own data, so a bug in a construction cannot confirm itself.
"""

from nnverify.certify.delta import (
    PolarCertificate,
    PolygonCertificate,
    verify_delta_certificate,
    verify_polar_certificate,
)

__all__ = [
    "PolarCertificate",
    "PolygonCertificate",
    "verify_delta_certificate",
    "verify_polar_certificate",
]
