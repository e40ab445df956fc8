"""Bounds on the steady-state errors: the paper's, corrected ones, and certified worst cases over Psi.
"""

from nnverify.bounds.consensus import (
    BoundReport,
    consensus_bounds,
    corrected_bound,
    paper_bound,
)
from nnverify.bounds.formation import (
    FormationBoundReport,
    formation_bounds,
)
from nnverify.bounds._types import SampledDataBound
from nnverify.bounds.sampled import consensus_sampled_bound, formation_sampled_bound
from nnverify.bounds.worst_case import (
    WorstCaseResult,
    in_psi,
    psi_problem,
    psi_worst_case,
    spectral_upper,
    verify_worst_case,
)

__all__ = [
    "BoundReport",
    "FormationBoundReport",
    "SampledDataBound",
    "WorstCaseResult",
    "consensus_bounds",
    "consensus_sampled_bound",
    "corrected_bound",
    "formation_bounds",
    "formation_sampled_bound",
    "in_psi",
    "paper_bound",
    "psi_problem",
    "psi_worst_case",
    "spectral_upper",
    "verify_worst_case",
]
