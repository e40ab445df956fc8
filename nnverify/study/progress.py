"""Progress of the Monte Carlo studies: the tqdm helpers of :mod:`nnverify.progress` (private)."""

from nnverify.progress import phase, progress_bar

__all__ = ["phase", "progress_bar"]
