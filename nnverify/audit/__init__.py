"""The audit: runs the proof obligations of :mod:`proofs` (one per claim of the paper).
"""

from nnverify.audit.run import (
    AuditResult,
    run_audit,
)

__all__ = [
    "AuditResult",
    "run_audit",
]
