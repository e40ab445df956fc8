"""Proven bounds for the sampled-data (zero-order-hold) nearest-neighbor loops.

The implemented controller holds u_k = Phi(eta(kh)) (any selection of the argmin sets phi_i) on
[kh, (k+1)h): x(t) = x(kh) + (t - kh) u_k. The derivation is in ``docs/sampled_data.md``; its
steps are decided by computation in :mod:`proofs.sampled`. Notation: Lambda >= lambda_max(L)
(proven by an exact positive-definiteness test of Lambda I - L), mu <= lambda_2,
rho_i >= delta_i^2 (delta_i of (eq:defCv)), a_i = min ||u||^2 and W_i = max ||u||^2 over the
nonzero actions of U_i.

Consensus, V = ||z||^2 / 2, y = (L ⊗ I) x:

* V(x + h u) - V(x) = h <y, u> + h^2/2 u^T (L ⊗ I) u  <=  -(h/2)(1 - h Lambda) ||u||^2
  (Lemma 2: <y_i, u_i> <= -||u_i||^2 / 2). For h Lambda < 1 every step with u != 0 lowers V by
  at least (h/2)(1 - h Lambda) min_i a_i, so after finitely many steps u = 0: the state is a
  point of the closed Psi and stays there, and limsup ||z(t)|| <= sup_Psi ||z||, the
  continuous-time certified bound (method ``finite-time-psi``);
* for every h (method ``ultimate``): <y_i, u_i> <= -(a_i / (2 delta_i)) (||y_i|| - delta_i) (a
  nonzero action beats 0 on the ray through -y_i beyond the cell), which gives
  limsup ||z||^2 <= C_h^2 max_i(4 rho_i / a_i^2) / mu + 2 h C_h, C_h = sum_i a_i / 2 + h Lambda sum_i W_i / 2.

Formation, J = ||e||^2 / 4, r = ||e(0)||, w = (B^T ⊗ I) u: J(tau) - J(0) is a quartic in tau whose
coefficients are bounded on {||e|| <= r}; when
beta(h) = 1/2 - h Lambda (Z^2 + r/2) - h^2 Z Lambda^{3/2} U - h^3 Lambda^2 U^2 / 4 > 0
(Z^2 = max_k d_k^2 + r, U^2 = sum_i W_i) the error stays in {||e|| <= r} during every step and J
drops by >= h beta(h) min_i a_i per step with u != 0, so again the loop stops in the closed Psi
within the sublevel set and the continuous-time certified worst case applies.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.numbers.exact import fmpq_from_float
from nnverify.numbers.psd import is_pd_by_factor, is_pd_rational
from nnverify.bounds._types import SampledDataBound
from nnverify.bounds.wc_witness import sqrt_up
from nnverify.bounds.worst_case import psi_problem, spectral_upper
from nnverify.loop.graphs import laplacian
from nnverify.tolerances import BALL_PADS, OUTWARD_ROUND_RTOL
from nnverify.numbers.sign import ball, exact_sign

__all__ = ["action_gain", "action_norm_bounds", "consensus_sampled_bound", "formation_sampled_bound", "lambda_max_upper",
           "ultimate_bound_sq"]

_PAD = flint.fmpq(1, 10**12)


def check_period(h: Any, *, where: str = "period") -> flint.fmpq:
    """h > 0 finite, as the exact rational value of its float."""
    if isinstance(h, bool) or not isinstance(h, (int, float, np.integer, np.floating)):
        raise InvalidInput(f"{where} must be a number > 0, got {h!r}")
    hf = float(h)
    if not (math.isfinite(hf) and hf > 0):
        raise InvalidInput(f"{where} must be a finite number > 0, got {h!r}")
    return fmpq_from_float(hf)


def lambda_max_upper(L: Any) -> flint.fmpq:
    """A rational Lambda >= lambda_max(L), proven by Lambda I - L positive definite (exact for N <= 40).

    Falls back to 2 max_i deg_i (Gershgorin), which is always >= lambda_max.
    """
    Li = [[int(v) for v in row] for row in np.asarray(L)]
    N = len(Li)
    gersh = flint.fmpq(2 * max(Li[i][i] for i in range(N)))
    lam = float(np.linalg.eigvalsh(np.asarray(Li, dtype=float))[-1])
    for pad in BALL_PADS:
        cand = flint.fmpq(math.ceil(lam * (1 + pad) * (1 << 40)) + 1, 1 << 40)
        if cand >= gersh:
            break
        M = [[(cand if i == j else flint.fmpq(0)) - Li[i][j] for j in range(N)] for i in range(N)]
        if is_pd_rational(M) if N <= 40 else is_pd_by_factor(M):
            return cand
    return gersh


#: Largest number of action combinations prod_i |U_i| enumerated for the action gain kappa.
MAX_COMBINATIONS = 40_000


def action_gain(L: Any, sets: list) -> flint.fmpq | None:
    """kappa = max u^T (L ⊗ I) u / ||u||^2 over u in U_1 x ... x U_N, u != 0, exactly (rational sets).

    kappa <= lambda_max(L) and it is what the step bound (2) needs: only the finitely many action
    combinations can be held. None for algebraic sets or more than :data:`MAX_COMBINATIONS` combinations.
    """
    if any(U.exact_points is not None and U.arithmetic != "rational" for U in sets):
        return None
    total = 1
    for U in sets:
        total *= U.size
    if total > MAX_COMBINATIONS:
        return None
    Li = [[int(v) for v in row] for row in np.asarray(L)]
    N = len(Li)
    pts = [U.exact_rational_points() for U in sets]
    edges = [(i, j) for i in range(N) for j in range(i + 1, N) if Li[i][j] != 0]
    w = [-Li[i][j] for i, j in edges]
    sq = [[sum((c * c for c in p), flint.fmpq(0)) for p in P] for P in pts]
    best = flint.fmpq(0)
    for combo in itertools.product(*[range(len(P)) for P in pts]):
        den = sum((sq[i][k] for i, k in enumerate(combo)), flint.fmpq(0))
        if den == 0:
            continue
        num = flint.fmpq(0)
        for (i, j), wk in zip(edges, w):
            a, b = pts[i][combo[i]], pts[j][combo[j]]
            num += wk * sum(((x - y) * (x - y) for x, y in zip(a, b)), flint.fmpq(0))
        if num > best * den:
            best = num / den
    return best


def _norm_sq_exact(U: Any) -> list[tuple[flint.fmpq, flint.fmpq]]:
    """[(lo, hi)] enclosing ||u||^2 for every nonzero action (exact for rational/float sets)."""
    if U.exact_points is None or U.arithmetic == "rational":
        pts = U.exact_rational_points()
        out = []
        for row in pts:
            q = sum((c * c for c in row), flint.fmpq(0))
            if q != 0:
                out.append((q, q))
        return out
    out = []
    for row in U.exact_points:
        q = sum((c * c for c in row), flint.fmpq(0))  # exact in the set's number field
        if exact_sign(q) == 0:
            continue
        b = ball(q, 128)  # rigorous; its ends rounded outward by _PAD to short rationals
        lo, hi = fmpq_from_float(float(b.mid())), fmpq_from_float(float(b.mid()))
        out.append((min(lo * (1 - _PAD), _fmpq_down(b)), max(hi * (1 + _PAD), _fmpq_up(b))))
    return out


def _fmpq_down(b: flint.arb) -> flint.fmpq:
    """A rational <= every point of the ball b."""
    lo = b.lower()
    q = fmpq_from_float(float(lo.mid()))
    while flint.arb(q) > lo:
        q -= abs(q) * _PAD + _PAD
    return q


def _fmpq_up(b: flint.arb) -> flint.fmpq:
    """A rational >= every point of the ball b."""
    hi = b.upper()
    q = fmpq_from_float(float(hi.mid()))
    while flint.arb(q) < hi:
        q += abs(q) * _PAD + _PAD
    return q


def action_norm_bounds(U: Any) -> tuple[flint.fmpq, flint.fmpq]:
    """(a, W): a <= min ||u||^2 and W >= max ||u||^2 over the nonzero actions of U (rational)."""
    pairs = _norm_sq_exact(U)
    if not pairs:
        raise InvalidInput(f"{U.label}: no nonzero action (A1 fails)")
    return min(p[0] for p in pairs), max(p[1] for p in pairs)


def ultimate_bound_sq(h: flint.fmpq, Lam: flint.fmpq, mu: flint.fmpq, rho: list, a: list, W: list) -> flint.fmpq:
    """C_h^2 max_i(4 rho_i / a_i^2) / mu + 2 h C_h with C_h = sum a_i / 2 + h Lambda sum W_i / 2 (exact)."""
    C = sum(a, flint.fmpq(0)) / 2 + h * Lam * sum(W, flint.fmpq(0)) / 2
    k = max(4 * r / (ai * ai) for r, ai in zip(rho, a))
    return C * C * k / mu + 2 * h * C


def consensus_sampled_bound(S: Any, period: Any, *, continuous_upper_sq: Any = None) -> SampledDataBound:
    """Proven bound on limsup ||z(t)|| of the zero-order-hold consensus loop with period h.

    Parameters
    ----------
    S : System
    period : float
        h > 0.
    continuous_upper_sq : fmpq, optional
        A certified bound on sup ||z||^2 over the closed Psi (default: the corrected bound
        sum_i rho_i / mu of Proposition 1's corrected form).

    Returns
    -------
    SampledDataBound
        ``method`` "finite-time-psi" when h kappa < 1 (then ``upper`` is the continuous bound),
        else "ultimate"; kappa = :func:`action_gain` when computable, else Lambda.
    """
    h = check_period(period)
    P = psi_problem(S)
    spec_sq, mu = spectral_upper(P)
    cont_sq = spec_sq if continuous_upper_sq is None else continuous_upper_sq
    Lam = lambda_max_upper(P.laplacian)
    kappa = action_gain(P.laplacian, [c.U for c in P.cells])
    gain = Lam if kappa is None or kappa > Lam else kappa
    a, W = zip(*(action_norm_bounds(c.U) for c in P.cells))
    rho = [c.delta_sq_upper for c in P.cells]
    ult_sq = ultimate_bound_sq(h, gain, mu, rho, list(a), list(W))
    details = {"lambda_max_upper": float(Lam), "action_gain": None if kappa is None else float(kappa),
               "h_gain": float(h * gain), "ultimate_upper": sqrt_up(ult_sq)}
    if h * gain < 1 and cont_sq <= ult_sq:
        decrease = (1 - h * gain) * h * min(a) / 2
        details["min_decrease_of_V_per_moving_step"] = float(decrease)
        return SampledDataBound(period=float(period), upper=sqrt_up(cont_sq), method="finite-time-psi",
                                continuous_upper=sqrt_up(cont_sq), details=details)
    return SampledDataBound(period=float(period), upper=sqrt_up(ult_sq), method="ultimate",
                            continuous_upper=sqrt_up(cont_sq), details=details)


def formation_beta(h: float, Lam: Any, r: float, zmax_sq: float, u_sq: Any) -> float:
    """A float *lower* bound of beta(h) = 1/2 - h Lam (Z^2 + r/2) - h^2 Z Lam^1.5 U - h^3 Lam^2 U^2 / 4 (ball arithmetic)."""
    with flint.ctx.workprec(128):
        H, L_, R = flint.arb(fmpq_from_float(h)), flint.arb(Lam), flint.arb(r)
        Z2, U2 = flint.arb(zmax_sq), flint.arb(u_sq)
        b = (flint.arb(1) / 2 - H * L_ * (Z2 + R / 2) - H * H * Z2.sqrt() * L_ * L_.sqrt() * U2.sqrt()
             - H ** 3 * L_ * L_ * U2 / 4)
        return float(b.lower())


def formation_sampled_bound(S: Any, period: Any, *, r_upper: float, d2_max_upper: float,
                            continuous_upper: float | None) -> SampledDataBound:
    """Proven bound on limsup ||e(t)|| of the zero-order-hold formation loop with period h.

    Parameters
    ----------
    S : System
        Formation system.
    period : float
        h > 0.
    r_upper : float
        r >= ||e(0)|| (rounded up).
    d2_max_upper : float
        >= max_k d_k^2.
    continuous_upper : float or None
        The continuous-time certified bound on ||e|| over the closed Psi within {||e|| <= r}.

    Returns
    -------
    SampledDataBound
        ``upper`` = ``continuous_upper`` when beta(h) > 0 is proven, else None with ``reason``.
    """
    h = check_period(period)
    Lam = lambda_max_upper(np.asarray(laplacian(S.graph)))
    norms = [action_norm_bounds(U) for U in S.action_sets]
    u_sq = sum((w for _, w in norms), flint.fmpq(0))
    zmax_sq = float(d2_max_upper) + float(r_upper)
    beta = formation_beta(float(period), Lam, float(r_upper), zmax_sq * (1 + OUTWARD_ROUND_RTOL), u_sq)
    details = {"lambda_max_upper": float(Lam), "beta_lower": beta}
    if continuous_upper is None:
        return SampledDataBound(period=float(period), upper=None, method="finite-time-psi", details=details,
                                reason="no continuous-time certified bound on the error over Psi")
    if beta > 0:
        details["min_decrease_of_J_per_moving_step"] = float(h) * beta * float(min(a for a, _ in norms))
        return SampledDataBound(period=float(period), upper=float(continuous_upper), method="finite-time-psi",
                                continuous_upper=float(continuous_upper), details=details)
    return SampledDataBound(period=float(period), upper=None, method="finite-time-psi",
                            continuous_upper=float(continuous_upper), details=details,
                            reason=(f"h = {float(period):g} too large: the per-step decrease of J is not proven "
                                    f"(beta(h) >= {beta:.3g} is not > 0); no bound is claimed"))
