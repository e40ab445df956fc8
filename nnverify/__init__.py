"""nnverify: verify and bound nearest-neighbor control of multi-agent systems.

Importing the package does nothing beyond defining names: no solver options are set, nothing
is printed, and the public names below are imported lazily (PEP 562) on first use, so that
``nnverify check small.json`` starts fast and cvxpy / scipy.spatial / matplotlib / sympy load
only when a computation needs them.

The public API (``__all__``) by topic:

* action sets and numbers: :class:`ActionSet`, :func:`action_set`, :func:`load_action_set`;
* the nearest-neighbor map phi of (phi_eq): :func:`phi`, :func:`select`, :func:`select_with_ties`;
* assumption (A1): :func:`check_a1`, :func:`verify_a1`;
* the Voronoi cell V_U(0) and delta of (eq:defCv): :func:`delta`, :func:`cell_vertices`,
  :func:`cell_halfspaces`, :func:`max_norm_polar`, :func:`verify_delta_certificate`;
* graphs and systems: :class:`Graph`, :class:`System`, :func:`load_system`, :func:`make_system`,
  :func:`lambda2`, :func:`lambda2_enclosure`;
* simulation: :func:`simulate`, :func:`simulate_sampled_batch`, :class:`SimulationResult`;
* bounds: :func:`consensus_bounds`, :func:`formation_bounds`, :func:`psi_worst_case`,
  :func:`verify_worst_case`, :class:`BoundReport`;
* the paper's claims, the study and reports: :func:`run_audit`, :func:`run_montecarlo`,
  :func:`write_report`;
* errors: :class:`NNVerifyError`, :class:`InvalidInput`, :class:`SolverFailure`,
  :class:`NotCertified`.

Hypothesis strategies live in :mod:`nnverify.strategies` (import it explicitly; it needs
Hypothesis).
"""

import importlib as _importlib

__version__ = "0.1.0"

from .errors import InvalidInput as InvalidInput
from .errors import NNVerifyError as NNVerifyError
from .errors import NotCertified as NotCertified
from .errors import SolverFailure as SolverFailure

# public name -> defining module (imported on first attribute access)
_LAZY = {
    "ActionSet": "actionset",
    "action_set": "actionset",
    "load_action_set": "actionset",
    "phi": "nearest",
    "select": "nearest",
    "select_with_ties": "nearest",
    "A1Result": "assumption",
    "check_a1": "assumption",
    "verify_a1": "assumption",
    "DeltaResult": "voronoi",
    "UnboundedCell": "voronoi",
    "cell_halfspaces": "voronoi",
    "cell_vertices": "voronoi",
    "delta": "voronoi",
    "max_norm_polar": "polar",
    "verify_delta_certificate": "certificates",
    "Graph": "graphs",
    "lambda2": "graphs",
    "lambda2_enclosure": "graphs",
    "System": "system",
    "load_system": "system",
    "make_system": "system",
    "SimulationResult": "simulation",
    "simulate": "simulation",
    "simulate_sampled_batch": "simulation",
    "BoundReport": "bounds_consensus",
    "consensus_bounds": "bounds_consensus",
    "formation_bounds": "bounds_formation",
    "psi_worst_case": "worst_case",
    "verify_worst_case": "worst_case",
    "run_audit": "audit",
    "run_montecarlo": "montecarlo",
    "write_report": "report",
}

__all__ = sorted(
    ["InvalidInput", "NNVerifyError", "NotCertified", "SolverFailure", "__version__", *_LAZY]
)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'nnverify' has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
