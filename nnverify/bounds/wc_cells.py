"""Per-agent cell data for the Psi worst case: V_U(0) as H-polytope, float and exact, and delta.

The irredundant facets come from :mod:`nnverify.geometry.voronoi`, and so does delta (its exact
path: PPL's vertex enumeration for rational cells, exact field arithmetic for algebraic ones, or a
ball-arithmetic enclosure, see below). Exact numbers are
``flint.fmpq`` for rational (and float, by their binary value) sets and sympy expressions for
algebraic sets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

from nnverify.bounds.cells_ball import a1_holds_ball, delta_sq_ball
from nnverify.errors import CertificateRejected, InvalidInput
from nnverify.geometry.actionset import ActionSet
from nnverify.geometry.voronoi import cell_halfspaces, delta
from nnverify.numbers.exact import fmpq_from_float, to_exact, to_float
from nnverify.numbers.sign import ball, exact_sign
from nnverify.tolerances import ROUND_OUT_RTOL, TINY


@dataclass(frozen=True, eq=False)
class CellData:
    """The cell V_i = V_{U_i}(0) = {eta : A eta <= b} of one agent.

    Attributes
    ----------
    A, b : ndarray
        Float rows u_j and right-hand sides ||u_j||^2 / 2.
    A_exact, b_exact : list
        The same exactly (fmpq, or sympy for algebraic sets).
    arithmetic : {"rational", "algebraic"}
    delta : float
        delta_i of (eq:bndVoronoi)/(eq:defCv): max ||eta|| over V_i.
    delta_sq_exact : fmpq, sympy expression or None
        delta_i^2 exactly (its closed form is :attr:`delta_exact`); None for algebraic sets whose
        cell was enclosed in ball arithmetic (:mod:`nnverify.bounds.cells_ball`), see
        ``delta_sq_lower``.
    delta_sq_upper : flint.fmpq
        A rational rho_i >= delta_i^2 (equal to delta_i^2 when that is rational), proven exactly.
    U : ActionSet
    delta_sq_lower : flint.fmpq or None
        A proven rational <= delta_i^2 (equal to delta_sq_exact when that is known and rational).
    """

    A: np.ndarray
    b: np.ndarray
    A_exact: list
    b_exact: list
    arithmetic: str
    delta: float
    delta_sq_exact: Any
    delta_sq_upper: Any
    U: Any
    delta_sq_lower: Any = None

    @property
    def delta_exact(self):
        """delta_i as a sympy closed form, sqrt(delta_i^2) (None when only enclosed)."""
        return None if self.delta_sq_exact is None else _sqrt_exact(self.delta_sq_exact)


def _exact_rows(U) -> tuple[list[list[Any]], str]:
    if U.exact_points is None:
        return [[fmpq_from_float(float(c)) for c in row] for row in U.points], "rational"
    if U.arithmetic == "rational":
        return [list(row) for row in U.exact_points], "rational"
    return U.field_points(), "algebraic"  # one number field per set (FieldElem), no sympy


def _facet_indices(U) -> list[int]:
    h = cell_halfspaces(U, exact=False)
    return [int(k) for k in h.action_indices]


def _delta_voronoi(U):
    """(delta float, delta^2 exact) from the exact path of :func:`nnverify.geometry.voronoi.delta`."""
    res = delta(U, exact=True, certify=False)
    return float(res.value), res.value_sq_exact


def cell_data(U, *, where: str) -> CellData:
    """Build :class:`CellData` for the action set ``U`` of one agent.

    Raises
    ------
    InvalidInput
        If U does not satisfy (A1) (unbounded cell) or is not an ActionSet.
    """
    if not isinstance(U, ActionSet):
        raise InvalidInput(f"{where}: expected an ActionSet, got {type(U).__name__}")
    return U.memo("wc_cells.cell_data", lambda: _cell_data(U, where=where))


def _cell_data(U, *, where: str) -> CellData:
    if U.size < U.dimension + 2:
        raise InvalidInput(f"{where}: {U.size} actions cannot satisfy (A1) in dimension {U.dimension} (unbounded cell)")
    rows, arith = _exact_rows(U)
    idx = [k for k in _facet_indices(U) if k != 0]
    A = np.array([U.points[k] for k in idx], dtype=float)
    b = 0.5 * np.einsum("ij,ij->i", A, A)
    A_ex = [rows[k] for k in idx]
    if arith == "rational":
        b_ex = [sum((c * c for c in r), flint.fmpq(0)) / 2 for r in A_ex]
    else:
        b_ex = [sum(c * c for c in r) / 2 for r in A_ex]
    if arith == "algebraic":
        ball = _ball_cell(U, rows)
        if ball is not None:
            lo, hi = ball
            return CellData(A=A, b=b, A_exact=A_ex, b_exact=b_ex, arithmetic=arith,
                            delta=float(np.sqrt(to_float(hi))), delta_sq_exact=None, delta_sq_upper=hi, U=U,
                            delta_sq_lower=lo)
    dval, d2 = _delta_voronoi(U)
    rho = _delta_sq_upper(d2)
    return CellData(A=A, b=b, A_exact=A_ex, b_exact=b_ex, arithmetic=arith, delta=dval,
                    delta_sq_exact=d2, delta_sq_upper=rho, U=U,
                    delta_sq_lower=d2 if isinstance(d2, flint.fmpq) else None)


def _ball_cell(U, rows) -> tuple[Any, Any] | None:
    """(lo, hi) with lo <= delta^2 <= hi proven in ball arithmetic over ALL nonzero actions, or None."""
    nz = [k for k in range(U.size) if k != 0]
    if not a1_holds_ball(rows, U.points):
        return None
    A_all = [rows[k] for k in nz]
    b_all = [sum(c * c for c in r) / 2 for r in A_all]
    res = delta_sq_ball(A_all, b_all)
    if res is None:
        return None
    lo, hi, _ = res
    return lo, hi


def _sqrt_exact(d2):
    import sympy as sp

    if isinstance(d2, flint.fmpq):
        return sp.sqrt(sp.Rational(int(d2.p), int(d2.q)))
    return sp.sqrt(d2)


def _dyadic_up(q: flint.fmpq, bits: int = 64) -> flint.fmpq:
    """Smallest k/2^e >= q with about ``bits`` significant bits (q itself if already short).

    Keeps every downstream certificate number short: exact delta^2 of float cells have
    determinant denominators whose least common multiple over many agents explodes.
    """
    if q <= 0:
        return q
    den = int(q.q)
    if den & (den - 1) == 0 and den.bit_length() <= bits + 64 and int(q.p).bit_length() <= bits + 64:
        return q
    e = bits - (int(q.p).bit_length() - den.bit_length())
    scale = flint.fmpz(1) << max(e, 0) if e >= 0 else None
    if scale is None:
        return flint.fmpq(-((-int(q.p)) // den))
    num = -((-int(q.p) * int(scale)) // den)  # ceil(q * 2^e)
    out = flint.fmpq(num, int(scale))
    if out < q:  # cannot happen (ceiling); kept as an exact guard
        raise InvalidInput("internal: dyadic rounding of delta^2 went down")
    return out


def _delta_sq_upper(d2):
    """A short rational rho >= delta^2 (equal to it when delta^2 is a short dyadic), exact test."""
    if isinstance(d2, flint.fmpq):
        return _dyadic_up(d2)
    d2 = to_exact(d2)  # the number-field element (or TransReal) of delta^2: no sympy arithmetic
    if isinstance(d2, flint.fmpq):
        return _dyadic_up(d2)
    rho = fmpq_from_float(float(ball(d2, 128).mid()) * (1 + ROUND_OUT_RTOL) + TINY)
    if exact_sign(rho - d2) <= 0:
        raise CertificateRejected("internal: could not bound delta^2 above by a rational exactly")
    return rho
