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
from typing import TYPE_CHECKING

from nnverify import _moved

__version__ = "0.1.0"

from nnverify.errors import InvalidInput as InvalidInput
from nnverify.errors import NNVerifyError as NNVerifyError
from nnverify.errors import NotCertified as NotCertified
from nnverify.errors import SolverFailure as SolverFailure
from nnverify.errors import Undecided as Undecided  # exit code 3: valid input, not decidable exactly

# public name -> defining module (imported on first attribute access)
_LAZY = {
    "ActionSet": "geometry",
    "action_set": "geometry",
    "load_action_set": "geometry",
    "phi": "geometry",
    "select": "geometry",
    "select_with_ties": "geometry",
    "A1Result": "geometry",
    "check_a1": "geometry",
    "verify_a1": "geometry",
    "DeltaResult": "geometry",
    "UnboundedCell": "geometry",
    "cell_halfspaces": "geometry",
    "cell_vertices": "geometry",
    "delta": "geometry",
    "max_norm_polar": "geometry",
    "verify_delta_certificate": "geometry",
    "Graph": "loop",
    "lambda2": "loop",
    "lambda2_enclosure": "loop",
    "System": "loop",
    "load_system": "loop",
    "make_system": "loop",
    "SimulationResult": "loop",
    "simulate": "loop",
    "simulate_sampled_batch": "loop",
    "BoundReport": "bounds",
    "consensus_bounds": "bounds",
    "formation_bounds": "bounds",
    "psi_worst_case": "bounds",
    "verify_worst_case": "bounds",
    # large-N consensus worst case (modal certificate)
    "LargeNResult": "bounds",
    "large_n_worst_case": "bounds",
    "verify_large_n": "bounds",
    # sampled-data (zero-order-hold) bounds
    "SampledDataBound": "bounds",
    "consensus_sampled_bound": "bounds",
    "formation_sampled_bound": "bounds",
    "run_audit": "audit",
    "run_montecarlo": "study",
    "write_report": "report",
    # action-set design (nnverify.design)
    "DesignResult": "design",
    "BudgetDesign": "design",
    "design_action_set": "design",
    "design_budgets": "design",
    "lower_bound_ratio": "design",
    "pareto_ratio": "design",
    "pareto_budget": "design",
    "improvement_section": "design",
}
# graphs from networkx (labels kept both ways)
_LAZY.update({"as_graph": "loop", "from_networkx": "loop", "to_networkx": "loop"})
# studies split over jobs, on a Dask cluster, and the sweep grid
_LAZY.update({"run_part": "study", "merge_parts": "study", "scheduler_executor": "study", "run_sweep": "study"})

if TYPE_CHECKING:  # the real API for type checkers and IDEs; at run time the names load lazily
    from nnverify.geometry import (
        ActionSet as ActionSet,
        action_set as action_set,
        load_action_set as load_action_set,
        phi as phi,
        select as select,
        select_with_ties as select_with_ties,
        A1Result as A1Result,
        check_a1 as check_a1,
        verify_a1 as verify_a1,
        DeltaResult as DeltaResult,
        UnboundedCell as UnboundedCell,
        cell_halfspaces as cell_halfspaces,
        cell_vertices as cell_vertices,
        delta as delta,
        max_norm_polar as max_norm_polar,
        verify_delta_certificate as verify_delta_certificate,
    )
    from nnverify.loop import (
        Graph as Graph,
        lambda2 as lambda2,
        lambda2_enclosure as lambda2_enclosure,
        System as System,
        load_system as load_system,
        make_system as make_system,
        SimulationResult as SimulationResult,
        simulate as simulate,
        simulate_sampled_batch as simulate_sampled_batch,
    )
    from nnverify.bounds import (
        BoundReport as BoundReport,
        consensus_bounds as consensus_bounds,
        formation_bounds as formation_bounds,
        psi_worst_case as psi_worst_case,
        verify_worst_case as verify_worst_case,
        LargeNResult as LargeNResult,
        large_n_worst_case as large_n_worst_case,
        verify_large_n as verify_large_n,
        SampledDataBound as SampledDataBound,
        consensus_sampled_bound as consensus_sampled_bound,
        formation_sampled_bound as formation_sampled_bound,
    )
    from nnverify.audit import (
        run_audit as run_audit,
    )
    from nnverify.study import (
        run_montecarlo as run_montecarlo,
    )
    from nnverify.study import (
        merge_parts as merge_parts,
        run_part as run_part,
        run_sweep as run_sweep,
        scheduler_executor as scheduler_executor,
    )
    from nnverify.report import (
        write_report as write_report,
    )
    from nnverify.loop import (
        as_graph as as_graph,
        from_networkx as from_networkx,
        to_networkx as to_networkx,
    )

    from nnverify.design import (
        DesignResult as DesignResult,
        BudgetDesign as BudgetDesign,
        design_action_set as design_action_set,
        design_budgets as design_budgets,
        lower_bound_ratio as lower_bound_ratio,
        pareto_ratio as pareto_ratio,
        pareto_budget as pareto_budget,
        improvement_section as improvement_section,
    )

del TYPE_CHECKING  # (spelt plainly above so that import-linter skips the block; not public)

# Old module paths (nnverify.voronoi, nnverify.system, ...) keep working with a DeprecationWarning.
_moved.install()

__all__ = sorted(
    ["InvalidInput", "NNVerifyError", "NotCertified", "SolverFailure", "Undecided", "__version__", *_LAZY]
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
