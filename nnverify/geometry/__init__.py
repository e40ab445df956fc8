"""Action sets U_i, the nearest-neighbor map phi of (phi_eq), assumption (A1), the Voronoi cell
V_U(0) and delta of (eq:defCv).
"""

from nnverify.geometry.actionset import (
    ActionSet,
    action_set,
    load_action_set,
    parse_action_set,
)
from nnverify.geometry.nearest import (
    phi,
    select,
    select_with_ties,
)
from nnverify.geometry.polar import (
    PolarMaxResult,
    max_norm_polar,
)
from nnverify.geometry.voronoi import (
    CellHRep,
    DeltaResult,
    UnboundedCell,
    cell_halfspaces,
    cell_vertices,
    delta,
    verify_delta_certificate,
)
from nnverify.geometry.assumption import (
    A1Certificate,
    A1Result,
    check_a1,
    verify_a1,
)

__all__ = [
    "A1Certificate",
    "A1Result",
    "ActionSet",
    "CellHRep",
    "DeltaResult",
    "PolarMaxResult",
    "UnboundedCell",
    "action_set",
    "cell_halfspaces",
    "cell_vertices",
    "check_a1",
    "delta",
    "load_action_set",
    "max_norm_polar",
    "parse_action_set",
    "phi",
    "select",
    "select_with_ties",
    "verify_a1",
    "verify_delta_certificate",
]
