"""Named numerical tolerances, in one place.

Functions that work in floating point take keyword-only arguments such as ``atol=None``;
``None`` means "read the current default from here at call time", so changing a default with
:func:`set_default` (or the :func:`override` context manager) takes effect everywhere.
Exact code paths take no tolerance at all.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, fields, replace

from nnverify.errors import InvalidInput

__all__ = ["Tolerances", "current", "get", "override", "resolve", "set_default"]


@dataclass(frozen=True)
class Tolerances:
    """Default tolerances of the floating-point paths.

    Attributes
    ----------
    tie_atol : float
        Two candidate actions are tied in the float nearest-neighbor map phi_i of (phi_eq)
        when their squared distances to the query differ by at most
        ``tie_atol * (1 + |query|^2 + |u|^2)`` (a scale-aware absolute tolerance).
    geometry_atol : float
        Slack for float geometry (a point satisfies a half-space constraint of V_U(0) if it
        violates it by at most this, relative to the constraint's scale).
    lp_feasibility : float
        Primal/dual feasibility accepted from LP/SDP solvers before exact re-verification.
    a1_margin_atol : float
        A float (A1) margin at most this is reported as "on the boundary" (A1 fails) on the
        float path; exact inputs are decided exactly instead.
    enum_prefilter_rtol : float
        The exact vertex enumeration of the Psi worst case skips a basis without solving it
        exactly only when its float solution violates a constraint by more than this (relative).
    enum_prefilter_max_cond : float
        ... and only when the basis matrix's condition number is below this (else it is solved
        exactly regardless).
    event_time_atol : float
        Relative tolerance for coinciding event times in the float parts of the event-driven
        simulator.
    """

    tie_atol: float = 1e-12
    geometry_atol: float = 1e-9
    lp_feasibility: float = 1e-9
    a1_margin_atol: float = 1e-10
    event_time_atol: float = 1e-12
    enum_prefilter_rtol: float = 1e-6
    enum_prefilter_max_cond: float = 1e8


_current = Tolerances()


def current() -> Tolerances:
    """Return the tolerances in force now."""
    return _current


def get(name: str) -> float:
    """Return the current default of the tolerance called ``name``."""
    if name not in {f.name for f in fields(Tolerances)}:
        raise InvalidInput(f"unknown tolerance {name!r}; known: {[f.name for f in fields(Tolerances)]}")
    return getattr(_current, name)


def resolve(value: float | None, name: str) -> float:
    """Return ``value`` if given (validated positive and finite), else the default ``name``."""
    if value is None:
        return get(name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"tolerance {name} must be a number, got {value!r}") from None
    if not (v >= 0.0) or v == float("inf"):
        raise InvalidInput(f"tolerance {name} must be finite and >= 0, got {value!r}")
    return v


def set_default(**kwargs: float) -> None:
    """Change defaults, e.g. ``set_default(tie_atol=1e-10)``."""
    global _current
    for k, v in kwargs.items():
        get(k)
        resolve(v, k)
    _current = replace(_current, **{k: float(v) for k, v in kwargs.items()})


@contextlib.contextmanager
def override(**kwargs: float) -> Iterator[Tolerances]:
    """Temporarily change defaults inside a ``with`` block."""
    global _current
    saved = _current
    set_default(**kwargs)
    try:
        yield _current
    finally:
        _current = saved
