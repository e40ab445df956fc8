"""The former ``*_exact`` twins of the loop's functions, kept as deprecated wrappers.

One convention for the whole package: a function with a float and an exact version takes a
keyword-only ``exact: bool = False``. ``edge_vectors_exact(S, x)`` and its siblings still work,
with a DeprecationWarning naming the call to use instead. This module imports nothing of
:mod:`nnverify.loop`, so every module of the sub-package (its types included) can use it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["exact_twin"]


def exact_twin(module: str, name: str, new: Callable[..., Any]) -> Callable[..., Any]:
    """A deprecated ``module.name`` that warns and returns ``new(*args, exact=True, **kwargs)``."""

    def twin(*args: Any, **kwargs: Any) -> Any:
        warnings.warn(f"{module}.{name} is deprecated; use {new.__name__}(..., exact=True)",
                      DeprecationWarning, stacklevel=2)
        return new(*args, exact=True, **kwargs)

    twin.__name__ = twin.__qualname__ = name
    twin.__module__ = module
    twin.__doc__ = f"Deprecated: :func:`{new.__name__}` with ``exact=True``."
    return twin
