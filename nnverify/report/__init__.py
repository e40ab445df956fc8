"""Markdown and PDF reports that hold proven bounds against simulated trajectories.
"""

from nnverify.report.write import (
    DEFAULT_OUT,
    ReportResult,
    write_report,
)

__all__ = [
    "DEFAULT_OUT",
    "ReportResult",
    "write_report",
]
