"""Bounds on the steady-state errors: the paper's, corrected ones, and certified worst cases over Psi.
"""

from nnverify.bounds.consensus import (
    BoundReport,
    compare_sqrt_with_sum,
    consensus_bounds,
    corrected_bound,
    paper_bound,
)
from nnverify.bounds.formation import (
    FormationBoundReport,
    formation_bounds,
)
from nnverify.bounds.worst_case import (
    WorstCaseResult,
    in_psi,
    psi_problem,
    psi_worst_case,
    spectral_upper,
    verify_worst_case,
)

# -- used by the proof obligations (proofs/): exact witnesses and the formation machinery --
from nnverify.bounds.wc_witness import (
    eta_exact,
    z_norm_sq_exact,
)
from nnverify.bounds.formation_geom import (
    FormationData,
    gauss_newton_realisation,
)
from nnverify.bounds.formation_witness import (
    lp_candidates,
    ray_candidates,
    starts_near,
)
from nnverify.bounds.formation_witness import optimise as optimise_witnesses
from nnverify.bounds.formation_cert import (
    RigidCertificate,
    TreeCertificate,
    verify_rigid,
    verify_tree,
)

__all__ = [
    "FormationData",
    "RigidCertificate",
    "TreeCertificate",
    "compare_sqrt_with_sum",
    "eta_exact",
    "gauss_newton_realisation",
    "lp_candidates",
    "optimise_witnesses",
    "ray_candidates",
    "starts_near",
    "verify_rigid",
    "verify_tree",
    "z_norm_sq_exact",
    "BoundReport",
    "FormationBoundReport",
    "WorstCaseResult",
    "consensus_bounds",
    "corrected_bound",
    "formation_bounds",
    "in_psi",
    "paper_bound",
    "psi_problem",
    "psi_worst_case",
    "spectral_upper",
    "verify_worst_case",
]
