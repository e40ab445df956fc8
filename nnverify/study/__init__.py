"""Monte Carlo studies of section IV and their figures.
"""

from nnverify.study.montecarlo import (
    DEFAULT_SAMPLES,
    ErrorStatistics,
    MonteCarloResult,
    StudyDesign,
    StudySample,
    draw_sample,
    error_statistics,
    run_montecarlo,
    run_part,
    run_studies,
    sample_system,
    user_source,
)
from nnverify.study.cluster import scheduler_executor
from nnverify.study.parts import merge_parts
from nnverify.study.sweep import SweepCell, SweepResult, run_sweep
from nnverify.study.sweep_report import write_sweep
from nnverify.study.design import (
    triangle_actions,
)
from nnverify.study.stats import (
    Exceedance,
    clopper_pearson,
    exceedance,
)
from nnverify.study.figures import (
    plot_bounds_per_sample,
    plot_error_statistics,
    plot_trajectory,
    plot_voronoi_cells,
)

__all__ = [
    "DEFAULT_SAMPLES",
    "ErrorStatistics",
    "Exceedance",
    "MonteCarloResult",
    "StudyDesign",
    "StudySample",
    "SweepCell",
    "SweepResult",
    "clopper_pearson",
    "draw_sample",
    "error_statistics",
    "exceedance",
    "merge_parts",
    "plot_bounds_per_sample",
    "plot_error_statistics",
    "plot_trajectory",
    "plot_voronoi_cells",
    "run_montecarlo",
    "run_part",
    "run_studies",
    "run_sweep",
    "sample_system",
    "scheduler_executor",
    "triangle_actions",
    "user_source",
    "write_sweep",
]
