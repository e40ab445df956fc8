"""Assumption (A1): 0 in int conv(U), decided exactly, with certificates and the margin.

(A1) asks for a subset V of U = {0, u_1, ..., u_p} with 0 in int conv(V).  Equivalently (a
supporting hyperplane through 0 exists otherwise) there is **no** c != 0 with
<c, u_j> <= 0 for all j.  nnverify decides it as follows.

1. Floats propose: the separation LP of :mod:`nnverify.geometry.assumption_lp` (HiGHS through
   scipy, or cvxpy with Clarabel; only an OPTIMAL status counts) and, when (A1) looks true,
   2m support LPs whose vertex solutions span a small subset, reduced greedily.
2. Exact arithmetic decides (``flint.fmpq`` for rational input, sympy for algebraic input):
   when (A1) holds, an inclusion-minimal spanning subset V with exact weights lambda_v > 0,
   sum lambda_v v = 0, rank V = m (so 0 in int conv V), and for each v in V a direction c_v != 0
   with <c_v, w> <= 0 on V minus v (so no smaller subset works); when (A1) fails, an exact
   direction c != 0 with <c, u_j> <= 0 for every j (a null vector when rank U < m).
   If the floats' proposal does not verify, an exact phase-I simplex over the whole set is the
   arbiter, so a point 1e-12 off the boundary is judged correctly.

The margin is the radius of the largest ball centred at 0 inside conv(U),

.. math:: r(U) = 1 / \\max\\{\\|x\\| : \\langle u_j, x\\rangle \\le 1 \\ \\forall j\\},

computed by :func:`nnverify.geometry.polar.max_norm_polar` (exactly for exact input).
"""

from __future__ import annotations

import time
from typing import Any, Literal


from nnverify.geometry.actionset import ActionSet, action_set
from nnverify.errors import CertificateRejected, InvalidInput
from nnverify import tolerances
import nnverify.geometry.assumption_run as run
from nnverify.certify.a1 import check
from nnverify.geometry._types import A1Certificate, A1Result

__all__ = ["A1Certificate", "A1Result", "check_a1", "verify_a1"]

Solver = Literal["auto", "highs", "cvxpy"]






def _resolve_solver(solver: Any) -> str:
    if solver == "auto":
        return "highs"  # faster than cvxpy+Clarabel at every size measured (benchmarks/bench_a1.py)
    if solver not in ("highs", "cvxpy"):
        raise InvalidInput(f"solver must be 'auto', 'highs' or 'cvxpy', got {solver!r}")
    return solver


def check_a1(U: ActionSet | Any, *, solver: Solver = "auto", exact: bool | None = None,
             margin: bool = True, atol: float | None = None) -> A1Result:
    """Decide (A1) for U: is 0 in the interior of conv(U)?

    Parameters
    ----------
    U
        The action set U_i (an :class:`~nnverify.geometry.actionset.ActionSet` or an array-like).
    solver
        LP solver for the float proposals: "highs" (scipy), "cvxpy" (Clarabel) or "auto".
    exact
        None (default): exact iff U is exact (rational or algebraic).  True: also decide a float
        set exactly (floats read as their binary values).  False: float verdict only, with the
        tolerance ``a1_margin_atol`` on the margin.
    margin
        Compute the margin (the largest ball around 0 in conv(U)).
    atol
        Float path only: a margin at most ``atol`` times the largest action norm counts as
        "0 on the boundary" (A1 fails); default ``a1_margin_atol``.

    Returns
    -------
    A1Result

    Raises
    ------
    InvalidInput
        Bad ``U``, ``solver`` or ``exact``.
    SolverFailure
        An LP solver returned a status other than OPTIMAL.
    NotCertified
        An exact decision could not be made (e.g. an undecidable transcendental sign).

    Examples
    --------
    >>> r = check_a1(action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]))
    >>> r.holds, r.margin_exact, r.spanning_subset
    (True, sqrt(2)/2, (1, 2, 3, 4))
    >>> r = check_a1(action_set([[0, 0], [1, 0], [0, 1]]))
    >>> r.holds, r.separating_direction.tolist()
    (False, [-0.7071067811865475, -0.7071067811865475])
    """

    U = U if isinstance(U, ActionSet) else action_set(U)
    name = _resolve_solver(solver)
    if exact is not None and not isinstance(exact, bool):
        raise InvalidInput(f"exact must be True, False or None, got {exact!r}")
    if not isinstance(margin, bool):
        raise InvalidInput(f"margin must be True or False, got {margin!r}")
    use_exact = U.is_exact if exact is None else exact
    t0 = time.perf_counter()
    if use_exact:
        return run.run_exact(U, solver=name, want_margin=margin, t0=t0)
    tol = tolerances.resolve(atol, "a1_margin_atol")
    return run.run_float(U, solver=name, want_margin=margin, atol=tol, t0=t0)


def verify_a1(U: ActionSet | Any, result: A1Result, *, raise_on_failure: bool = False) -> bool:
    """Independent exact re-check of an :class:`A1Result` and its certificate.

    Checks, in exact arithmetic and with code separate from the search: when (A1) holds,
    lambda_v > 0, sum lambda_v v = 0, rank V = m (so 0 in int conv V), each c_v != 0 with
    <c_v, w> <= 0 on V minus v (inclusion-minimality), the input indices, and margin > 0;
    when it fails, c != 0 with <c, u> <= 0 for all u in U, the float unit vector matches c,
    and margin = 0.

    Returns
    -------
    bool
        True when everything re-verifies; False otherwise (or :class:`NotCertified` raised with
        the reason when ``raise_on_failure``).
    """

    U = U if isinstance(U, ActionSet) else action_set(U)
    if not isinstance(result, A1Result):
        raise InvalidInput(f"verify_a1: expected an A1Result, got {type(result).__name__}")
    reason = check(U, result)
    if reason is None:
        return True
    if raise_on_failure:
        raise CertificateRejected(f"{U.label}: (A1) certificate rejected: {reason}")
    return False
