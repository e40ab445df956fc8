"""Action-set design: synthesise certified action sets and per-agent budgets.

* :func:`design_action_set` -- p actions minimising delta / margin (delta of (eq:defCv), the
  (A1) margin), certified exactly, with a proven lower bound (:func:`lower_bound_ratio`);
* :func:`design_budgets` -- per-agent scales of a system so that its certified worst-case error
  is at most a target;
* :func:`pareto_ratio`, :func:`pareto_budget`, :func:`plot_pareto`, :func:`improvement_section`
  -- trade-off curves and the "how to improve this design" text for reports.
"""

from nnverify.design._types import (
    BudgetDesign,
    DesignResult,
    LowerBound,
    ParetoCurve,
)
from nnverify.design.budget import design_budgets, scale_system
from nnverify.design.lower import lower_bound_ratio
from nnverify.design.pareto import (
    Improvement,
    improvement_facts,
    improvement_section,
    pareto_budget,
    pareto_ratio,
    plot_pareto,
    ratio_table,
)
from nnverify.design.single import certify_design, design_action_set

__all__ = [
    "BudgetDesign",
    "DesignResult",
    "Improvement",
    "LowerBound",
    "ParetoCurve",
    "certify_design",
    "design_action_set",
    "design_budgets",
    "improvement_facts",
    "improvement_section",
    "lower_bound_ratio",
    "pareto_budget",
    "pareto_ratio",
    "plot_pareto",
    "ratio_table",
    "scale_system",
]
