"""The command line: a thin layer over the Python API (``nnverify COMMAND ...``).
"""

from nnverify.cli.main import (
    main,
)

__all__ = [
    "main",
]
