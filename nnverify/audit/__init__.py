"""The audit: runs the proof obligations of :mod:`proofs` (one per claim of the paper).
"""

from nnverify.audit.run import (
    EVIDENCE_KINDS,
    AuditResult,
    run_audit,
)

__all__ = [
    "EVIDENCE_KINDS",
    "AuditResult",
    "run_audit",
]
