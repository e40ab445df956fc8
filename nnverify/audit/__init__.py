"""The audit: runs the proof obligations of :mod:`proofs` (one per claim of the paper).
"""

from nnverify.audit.run import (
    EVIDENCE_KINDS,
    AuditResult,
    run_audit,
)
from nnverify.audit.validity import (
    ValidityMap,
    ValidityRow,
    validity_map,
)

__all__ = [
    "EVIDENCE_KINDS",
    "AuditResult",
    "ValidityMap",
    "ValidityRow",
    "run_audit",
    "validity_map",
]
