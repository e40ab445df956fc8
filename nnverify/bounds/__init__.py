"""Bounds on the steady-state errors: the paper's, corrected ones, and certified worst cases over Psi.
"""

from nnverify.bounds._types import SampledDataBound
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
from nnverify.bounds.formation_cert import (
    RigidCertificate,
    TreeCertificate,
    verify_rigid,
    verify_tree,
)
from nnverify.bounds.formation_geom import (
    FormationData,
    gauss_newton_realisation,
)
from nnverify.bounds.formation_gram import (
    GramCertificate,
    gram_certificate,
    verify_gram,
)
from nnverify.bounds.formation_stress import (
    collinear_stress_roots,
    stress_points,
)
from nnverify.bounds.formation_witness import (
    lp_candidates,
    ray_candidates,
    starts_near,
)
from nnverify.bounds.formation_witness import optimise as optimise_witnesses
from nnverify.bounds.large_n import (
    LargeNResult,
    large_n_worst_case,
    verify_large_n,
)
from nnverify.bounds.sampled import (
    action_gain,
    consensus_sampled_bound,
    formation_beta,
    formation_sampled_bound,
    lambda_max_upper,
    ultimate_bound_sq,
)
from nnverify.bounds.wc_cells import cell_data

# -- used by the proof obligations (proofs/): exact witnesses and the formation machinery --
from nnverify.bounds.wc_witness import (
    eta_exact,
    z_norm_sq_exact,
)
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
    "FormationData",
    "GramCertificate",
    "LargeNResult",
    "RigidCertificate",
    "SampledDataBound",
    "TreeCertificate",
    "WorstCaseResult",
    "action_gain",
    "cell_data",
    "collinear_stress_roots",
    "compare_sqrt_with_sum",
    "consensus_bounds",
    "consensus_sampled_bound",
    "corrected_bound",
    "eta_exact",
    "formation_beta",
    "formation_bounds",
    "formation_sampled_bound",
    "gauss_newton_realisation",
    "gram_certificate",
    "in_psi",
    "lambda_max_upper",
    "large_n_worst_case",
    "lp_candidates",
    "optimise_witnesses",
    "paper_bound",
    "psi_problem",
    "psi_worst_case",
    "ray_candidates",
    "spectral_upper",
    "starts_near",
    "stress_points",
    "ultimate_bound_sq",
    "verify_gram",
    "verify_large_n",
    "verify_rigid",
    "verify_tree",
    "verify_worst_case",
    "z_norm_sq_exact",
]
