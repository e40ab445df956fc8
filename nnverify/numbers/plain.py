"""Plain JSON values from numpy, flint and sympy numbers (used by every JSON output)."""

from __future__ import annotations

import math
from typing import Any

from nnverify.errors import NNVerifyError

__all__ = ["jsonable"]


def jsonable(obj: Any) -> Any:
    """Convert numpy arrays/scalars, fmpq, tuples and sympy numbers to plain JSON values."""
    import numpy as np

    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int,)):
        return obj
    if isinstance(obj, float):
        if math.isnan(obj):
            # a NaN is a computation that went wrong; never print it as a meaningful null

            raise NNVerifyError("internal error: a result is NaN; refusing to print it as null")
        if math.isinf(obj):
            return None  # documented: an unbounded quantity (e.g. a gap with lower = 0)
        return obj
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    try:
        import flint

        if isinstance(obj, flint.fmpq):
            return int(obj.p) / int(obj.q)
    except ImportError:  # pragma: no cover
        pass
    return str(obj)
