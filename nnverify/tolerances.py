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
from typing import Final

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
    """Return ``value`` if given (validated positive and finite), else the default ``name``.

    Raises
    ------
    InvalidInput
        If ``name`` is unknown, or ``value`` is not a number, is <= 0, NaN or infinite (a
        tolerance of 0 would turn a float filter into an exact test it cannot perform; exact
        decisions are asked for with ``exact=True`` instead).
    """
    if value is None:
        return get(name)
    get(name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"tolerance {name} must be a number, got {value!r}") from None
    if not (v > 0.0) or v == float("inf"):
        raise InvalidInput(f"tolerance {name} must be finite and > 0, got {value!r}")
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


# --- Fixed numerical constants -----------------------------------------------------------------
# Not user settings (set_default does not reach them): each steers a float heuristic -- a filter
# in front of an exact test, a search step, a guard against division by zero -- whose output is
# re-checked exactly or only chooses what to try first, so its value changes speed or which
# candidate wins, never a verdict that is reported as certified. Named here, with why each has
# its value, so that there is one place to read them. The independent checkers (certify/) use
# only the filter bounds below, never a tunable default.

# guards
#: floor for a norm or divisor that may be 0 (keeps a division finite; far below any datum)
TINY: Final = 1e-300
#: absolute term of the float error bound of a sign filter: products of tiny entries underflow
#: (subnormals lose relative accuracy), so a relative bound alone is not safe near 0
UNDERFLOW_SLACK: Final = 1e-280

# sign filters in front of exact tests (a float value outside its error bound has the exact sign)
#: relative error bound of a float difference of two rounded products (~5 ulp, with margin)
PRODUCT_FILTER_RTOL: Final = 1e-15
#: relative error bound of a float 3x3 orientation determinant with one column of offsets
ORIENTATION_FILTER_RTOL: Final = 1e-14
#: relative outward rounding of a float enclosure that must contain the exact value
ROUND_OUT_RTOL: Final = 1e-12
#: float facet-norm estimates of the exact polar within this (relative) of the maximum are all
#: re-evaluated exactly
FACET_NEAR_MAX_RTOL: Final = 1e-12
#: a certificate's float copy of an exact number must agree with it to this (relative)
REPORTED_FLOAT_RTOL: Final = 1e-9
#: two floats this close (relative) count as equal in a search heuristic or a float copy check
FLOAT_EQ_RTOL: Final = 1e-12
#: the float nearest-neighbor pre-filter keeps every action within this (relative) of the best
NEAREST_PREFILTER_RTOL: Final = 1e-6
#: ... and is skipped (all actions compared exactly) when coordinates exceed this magnitude
NEAREST_PREFILTER_MAX_ABS: Final = 1e100

# active-set guesses (an exact step verifies the guess)
#: (A1) separation LP: an optimal value at most this (relative to the data scale) means "0 is
#: not separated" (the exact certificate of :mod:`nnverify.certify.a1` decides)
SEPARATION_THRESHOLD: Final = 1e-9
#: an LP multiplier or slack within this (relative) of its scale marks its constraint active
ACTIVE_RTOL: Final = 1e-9
#: a constraint this close (relative to its row norm) to tight is guessed tight
TIGHT_GUESS_RTOL: Final = 1e-7
#: a float eigenvalue at most this times the largest counts as zero (rank guess)
EIG_RTOL: Final = 1e-12
#: an edge-angle gap of at least pi minus this leaves V_U(0) unbounded in the plane (or nearly)
ANGLE_GAP_ATOL: Final = 1e-12

# searches for witnesses and certificates (search only; the result is checked exactly)
#: relative shrink that puts a float point strictly inside a radius before an exact check
INSIDE_SHRINK: Final = 1e-9
#: relative depth inside Psi at which float witness candidates are generated (rounding room)
WITNESS_MARGIN: Final = 1e-3
#: factors that pull a witness candidate towards the anchor until the exact check accepts it
WITNESS_PULL_IN: Final = (1.0, 1 - 1e-4, 1 - 1e-3, 1 - 1e-2, 0.97, 0.9)
#: relative random jitter that moves start points off degenerate positions
JITTER: Final = 1e-9
#: relative shrinks tried in turn for a rational lower eigenvalue bound (exact PD test each)
EIG_BACKOFF: Final = (1e-9, 1e-6, 1e-3, 1e-1)
#: relative gaps tried in turn below the float lambda_2 for the certified enclosure
LAMBDA2_BACKOFF: Final = (1e-12, 1e-9, 1e-6, 1e-3, 0.1, 0.5)
#: factors tried in turn on the float mu of the weighted bound until M(mu) > 0 exactly
MU_BACKOFF: Final = (1 - 1e-9, 1 - 1e-6, 1 - 1e-3, 0.5, 0.1)
#: a float upper bound counts as below the paper's float bound only with this relative margin
BOUND_MARGIN_RTOL: Final = 1e-12
#: Gauss-Newton realisation of the distances d accepted as a start (residual / max d_k^2)
REALISATION_RTOL: Final = 1e-8
#: ... the multi-start realisation of a user's formation stops below this residual
REALISATION_STOP_RTOL: Final = 1e-9
#: stopping residual (relative) of the Gauss-Newton and least-squares solves of e(x) = 0
NEWTON_RTOL: Final = 1e-14
#: ... and of the chord iteration that projects a witness onto e(x) = e* (squared below)
CHORD_RTOL: Final = 1e-13
#: smallest damping factor of a line search before it gives up
MIN_DAMPING: Final = 1e-6
#: relative objective tolerance passed to scipy's local optimisers
SOLVER_FTOL: Final = 1e-12
#: a local ascent step counts as an improvement only beyond this relative change
IMPROVE_RTOL: Final = 1e-9
#: a branch-and-bound node whose largest variance is below this (relative) is not split further
BRANCH_VAR_RTOL: Final = 1e-14
#: SDP multipliers below this (relative to the largest) are dropped before exact rounding
DROP_RTOL: Final = 1e-12
#: relative padding that keeps a rounded SDP certificate positive definite
SDP_PAD_RTOL: Final = 1e-12
#: relative padding that keeps the rounded weighted-bound matrix positive definite
WEIGHTED_PAD_RTOL: Final = 1e-10
#: gap and feasibility tolerances asked of Clarabel for the Psi relaxation (the rounded certificate
#: is padded by its float residual and re-verified exactly, so this costs ~1e-6 relative of the bound)
SDP_SOLVER_RTOL: Final = 1e-6
#: static regularisation of the second (rescue) Clarabel attempt after a status AlmostSolved
SDP_RESCUE_REG: Final = 1e-7
#: a hinted worst-case state whose float ||z||^2 is below (1 - this) times the certified witness's
#: cannot replace it (rounding moves its exact value far less) and is not certified exactly
HINT_SKIP_RTOL: Final = 1e-6
#: all d_k equal (c_2 = 0) when sum(d_k^2 - min d^2) is at most this times sum(d_k^2)
EQUAL_DISTANCES_RTOL: Final = 1e-9

# eigen-solvers
#: relative accuracy asked of scipy's eigsh for lambda_2 (the enclosure is certified after)
EIGSH_RTOL: Final = 1e-10
#: shift-invert shift below 0 (relative to ||L||_1 / N), keeps the factorisation regular
EIGSH_SHIFT: Final = 1e-3
#: eigsh's first eigenvector must be 1/sqrt(N) to this (relative), else SolverFailure
KERNEL_VECTOR_RTOL: Final = 1e-6
#: ... and its eigenvalue 0 to this (relative to ||L||_1), else SolverFailure
KERNEL_VALUE_RTOL: Final = 1e-8

# the float paths of the simulator (exact=True decides every one of these exactly instead)
#: a mean action this small counts as 0 (the consensus drift vanishes)
SIM_ZERO_ATOL: Final = 1e-15
#: left-over rows of a linear system hold when their residual is below this (relative)
SIM_RESIDUAL_RTOL: Final = 1e-9
#: a pivot below this (relative) makes a row dependent in the float elimination
RANK_RTOL: Final = 1e-10
#: pivot threshold of the float solves of sliding modes
PIVOT_RTOL: Final = 1e-12
#: ... and of the KKT system of the formation sliding mode (better scaled)
KKT_PIVOT_RTOL: Final = 1e-13
#: bisection stops at two ulp of the bracket (relative): the resolution of a double
BISECTION_RTOL: Final = 4e-16
#: t_end / h within this of an integer counts as that integer (1.0 / 0.1 is 10 steps, not 11)
STEP_COUNT_RTOL: Final = 1e-9
#: relative local error target of the sliding-arc integrator (Dormand-Prince 5)
SLIDE_RTOL: Final = 1e-10
#: absolute floor of the integrator's error scale
SLIDE_ATOL: Final = 1e-12
#: a gap function counts as positive (armed, or left) beyond this, relative to the state scale
SLIDE_ARM_RTOL: Final = 1e-9
#: a gap that left at first order with rate r and is unarmed and <= 0 after time s although
#: r s > this * (arming level) came back within the step: the step is halved
SLIDE_LEAVE_FACTOR: Final = 4.0
#: projection back onto the sliding surface stops at this relative constraint residual
PROJECT_RTOL: Final = 1e-14
#: smallest step (relative to 1 + t), and root-finder value (relative to the scale), that count
STEP_FLOOR_RTOL: Final = 1e-14
#: absolute floor of the event-time tolerance (at t = 0)
EVENT_TIME_FLOOR: Final = 1e-15
#: accuracy of one step's Hermite interpolant relative to h: its root is located no finer ...
HERMITE_RTOL: Final = 1e-7
#: ... so the root is bracketed by this (relative to h) with true steps
HERMITE_BRACKET_RTOL: Final = 1e-6

# outward rounding and guards (make a float safe to turn into a proven rational bound)
#: relative pad that rounds a float enclosure end outward before it becomes a rational bound
#: (float results carry a few ulps of error; 1e-15 covers them)
OUTWARD_ROUND_RTOL: Final = 1e-15
#: added to a float error bound or divisor so that it is never 0 (far below any real scale)
UNDERFLOW_GUARD: Final = 1e-300
#: the float argmax of exactly known vertices keeps every candidate within this (relative) of the
#: largest float norm; correctly rounded coordinates err by ~1e-16, and the exact comparison and
#: the certificate checker decide among the candidates
ARGMAX_PREFILTER_RTOL: Final = 1e-9
#: widening radii tried (in turn) when a ball enclosure of the sampled-data constants is too tight
BALL_PADS: Final = (1e-9, 1e-6, 1e-3)

# the validity map (a float screen; each verdict it prints rests on a certified enclosure)
#: a ratio counts as above 1 beyond this
VALIDITY_RATIO_RTOL: Final = 1e-9

# action-set design (nnverify.design): the search only proposes; every returned set is re-verified
#: relative rounding up of the numerically evaluated cap-area root of the lower bound (m >= 4)
CAP_ROOT_RTOL: Final = 1e-12
#: two design directions closer than this (relative) are the same direction
DESIGN_DISTINCT_RTOL: Final = 1e-12
#: the projected-gradient search has converged at a temperature when its step is below this (x R)
DESIGN_STEP_RTOL: Final = 1e-6
#: a candidate design replaces the current one only when its ratio is lower by this (relative)
DESIGN_IMPROVE_RTOL: Final = 1e-12
#: a known exact design wins over a float one unless that is this much better (relative)
DESIGN_PREFER_EXACT_RTOL: Final = 1e-9
#: two float actions within this are one action (or each other's negatives) when symmetrising
DESIGN_SYMMETRY_ATOL: Final = 1e-9
#: a budget scale is shrunk by this (relative) below the target after the convex start
DESIGN_SCALE_BACKOFF: Final = 1e-6

# validated formation replay (loop/taylor, loop/sim_validate): these choose step lengths and
# where to look; every reported enclosure is certified by ball arithmetic whatever their values
#: relative outward widening of a float time interval turned into a ball (covers its rounding)
BALL_WIDEN_RTOL: Final = 1e-15
#: target absolute width of one Taylor step's remainder term (state scale ~1)
TAYLOR_REM_ATOL: Final = 1e-15
#: the same targets of the repeated replays of a refused run, tightest last (128-bit balls)
TAYLOR_RETRY_REM_ATOLS: Final = (1e-20, 1e-25, 1e-30)
#: smallest step length the remainder control may ask for, and the floor of any retry
TAYLOR_MIN_STEP: Final = 1e-6
TAYLOR_GIVE_UP_STEP: Final = 1e-9
#: a-priori box: absolute inflation added to each radius, relative to the coordinate
TAYLOR_BOX_INFLATE: Final = 1e-12
#: interval Newton on an event time stops at this relative bracket width (a few ulp)
EVENT_BRACKET_RTOL: Final = 4e-16
#: smallest first step length taken from the float run's arc duration
FIRST_STEP_FLOOR: Final = 1e-9

# formation worst case over the whole sublevel set (bounds/formation.py)
#: r counts as a tight corrected bound when an exactly verified equilibrium has ||e|| >= r / this
FORMATION_TIGHT_GAP: Final = 1.10
#: relative size (times max_k d_k) of the random kicks that move a self-stressed critical point of J
#: (a saddle, where the optimiser's gradient vanishes) before it is polished into a larger equilibrium
STRESS_KICK: Final = 2e-3
#: ... polished only when the best designed critical point reaches this fraction of the target ||e||
#: (below it a local polish did not bridge the gap on the paper's study: 1 of 37 samples)
STRESS_POLISH_FROM: Final = 0.8

# --- large-N consensus bound (nnverify.bounds.large_n) ----------------------------------------------
#: Relative margin of the modal weights tau, d_k over their float values (raised x10 per retry
#: when the exact inertia test fails); it loosens the certified bound by about this much.
LARGE_N_MARGIN_RTOL: Final = 1e-6
#: The direction branch and bound stops when its largest leaf bound is within this relative
#: distance of its best LP value (squared norms); the bound is certified whatever it is.
LARGE_N_BNB_RTOL: Final = 2e-3
#: Two float eigenvalues of L within this relative distance are one cluster (all of it goes into the
#: modal part); only the choice of K depends on it, the certificate is exact either way.
LARGE_N_CLUSTER_RTOL: Final = 1e-6

# --- verified float positive definiteness (nnverify.certify.spd) --------------------------------------
#: Entries larger than this are refused ("not proven"): no product or sum of the residual bound can
#: overflow. A guard of the proof's error model, not a tolerance of the verdict.
SPD_OVERFLOW_GUARD: Final = 1e300
#: Floor of the a-priori margin tau - c (and of the diagonal scale that sizes it), so tau > c even for
#: a zero matrix; it only chooses the shift tau, the residual bound decides.
SPD_MARGIN_FLOOR: Final = 1e-290
