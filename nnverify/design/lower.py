r"""A proven lower bound on delta / margin for p actions of one norm in R^m.

Let every nonzero action have the same norm R, u_j = R w_j with unit directions w_j, and let

.. math:: \alpha = \max_{\|c\| = 1} \min_j \angle(c, w_j)

be the covering radius of the directions (the largest angular hole).  Then, exactly,

.. math:: \text{margin} = R\cos\alpha, \qquad \delta = \frac{R}{2\cos\alpha}, \qquad
          \frac{\delta}{\text{margin}} = \frac{1}{2\cos^2\alpha}.

*Proof.* A ball of radius r around 0 lies in conv U iff the support function
h(c) = max_j <c, u_j> (0 included) is >= r for every unit c, so the margin is
min_c h(c) = min_c R cos(min_j angle(c, w_j)) = R cos(alpha).  The cell
V_U(0) = {x : <w_j, x> <= R/2} is (R/2) times the polar of conv W, whose largest norm is
1 / (inradius of conv W around 0) = 1 / cos(alpha); so delta = R / (2 cos alpha).  []

Minimising delta / margin is therefore the optimal covering of the sphere S^{m-1} by p caps,
and any lower bound alpha_lb <= alpha gives delta / margin >= 1 / (2 cos^2 alpha_lb).  Proven
lower bounds used here (the largest applies):

* **arc length** (m = 2): p arcs of half-angle alpha cover the circle, so 2 p alpha >= 2 pi,
  alpha >= pi / p; the regular p-gon attains it (ratio 1 / (2 cos^2(pi/p))).
* **cap area** (m >= 3): the caps of angular radius alpha around the w_j cover the sphere, so
  p * sigma(alpha) >= 1 with sigma the normalised cap area,
  sigma(alpha) = int_0^alpha sin^{m-2} / int_0^pi sin^{m-2}.  For m = 3,
  sigma = (1 - cos alpha) / 2, so cos alpha <= 1 - 2/p exactly; for m >= 4 the root of
  p sigma(alpha) = 1 is bracketed by a certified bisection in arb ball arithmetic (sigma through the
  regularised incomplete beta function, sigma = I_{sin^2 alpha}((m-1)/2, 1/2) / 2): the lower end lo
  of the bracket has sigma(lo) < 1/p proven, and cos alpha <= the upper end of the ball of cos(lo).
* **simplex** (p = m + 1): write 0 = sum lambda_i w_i (lambda_i > 0, sum 1; (A1) holds).  The
  distance d_i from 0 to the facet of the simplex opposite w_i is lambda_i h_i with h_i <= 1 + d_i
  the height of w_i over that facet, so d_i <= lambda_i / (1 - lambda_i); the smallest lambda_i is
  <= 1/(m+1), hence cos alpha = min_i d_i <= 1/m and delta / margin >= m^2 / 2.  The regular
  simplex attains it.

* **kept actions** (m = 2, k kept directions of norm R): the kept directions cut the circle
  into arcs g_1..g_k; whatever the other p - k directions, if k_i of them fall in arc i, some
  sub-arc of arc i is >= g_i / (k_i + 1), so 2 alpha >= G = min over allocations (sum k_i = p - k)
  of max_i g_i / (k_i + 1).  The minimum is the (n+1)-th largest element G of the multiset
  M = {g_i / j : i, j >= 1} (n = p - k): an allocation (k_i) "uses" the n elements g_i / j,
  j <= k_i, and its maximum g_i / (k_i + 1) is the largest element of M it does not use, which is
  >= the (n+1)-th largest of M; giving each next direction to the arc with the largest current
  sub-arc uses exactly the n largest, so it attains G.  The arcs are float angles, so the bound
  is rounded down by a relative 1e-12.

The tests check each bound against the regular polygons, the simplex and the cross-polytope.
With unequal norms the ratio is not bounded below once p >= 2m + 2 (a tiny simplex inside a
large one has delta / margin -> 0), which is why the designs keep one norm.
"""

from __future__ import annotations

import math
from typing import Any

import flint

from nnverify.design._types import LowerBound
from nnverify.errors import InvalidInput
from nnverify.tolerances import CAP_ROOT_RTOL, OUTWARD_ROUND_RTOL

__all__ = ["lower_bound_kept_2d", "lower_bound_ratio"]

_SAFETY = CAP_ROOT_RTOL  # relative rounding down of float evaluations of the bound (kept actions, 2-D)


def _check(m: int, p: int) -> None:
    if not isinstance(m, int) or isinstance(m, bool) or m < 1:
        raise InvalidInput(f"dimension must be an integer >= 1, got {m!r}")
    if not isinstance(p, int) or isinstance(p, bool) or p < m + 1:
        raise InvalidInput(f"cardinality must be an integer >= m + 1 = {m + 1} ((A1) needs it), got {p!r}")


def _cap_area_cos(m: int, p: int) -> float:
    """Upper bound on cos(alpha) from p * sigma_m(alpha) >= 1 (m >= 4), proven in ball arithmetic.

    sigma_m(x) = I_{sin^2 x}((m-1)/2, 1/2) / 2 (regularized incomplete beta, arb) is increasing
    on [0, pi/2]. The bisection keeps lo with sigma(lo) < 1/p *certified* (the ball lies below
    1/p); a midpoint whose ball is not below 1/p becomes hi. Then every alpha with
    p sigma(alpha) >= 1 has alpha > lo, so cos(alpha) < cos(lo), and the returned float is an
    upper end of the ball of cos(lo): a bound, not an evaluation.
    """
    with flint.ctx.workprec(200):
        a, b = flint.arb(m - 1) / 2, flint.arb(1) / 2
        target = flint.arb(1) / p
        lo, hi = flint.arb(0), flint.arb.pi() / 2  # sigma(pi/2) = 1/2 >= 1/p

        def below(x) -> bool:
            return bool((flint.arb.sin(x) ** 2).beta_lower(a, b, regularized=1) / 2 < target)

        for _ in range(60):
            mid = (lo + hi) / 2
            mid = flint.arb(mid.mid())  # an exact point, so lo stays exact
            if below(mid):
                lo = mid
            else:
                hi = mid
        c_hi = flint.arb.cos(lo).upper()
    return min(1.0, _float_up(c_hi))


def _float_up(x) -> float:
    """The smallest float >= the exact point x (an arb with zero radius)."""
    f = float(x)
    while flint.arb(f) < x:
        f = math.nextafter(f, math.inf)
    return f


def lower_bound_ratio(m: int, p: int) -> LowerBound:
    """A proven lower bound on delta / margin over all sets of p actions of one norm in R^m.

    Parameters
    ----------
    m : int
        Dimension (>= 1).
    p : int
        Number of nonzero actions (>= m + 1, else (A1) cannot hold).

    Returns
    -------
    LowerBound
        ``value`` <= delta / margin for every such set (delta of (eq:defCv), margin of (A1));
        the proof of each case is in the module docstring.

    Examples
    --------
    >>> lower_bound_ratio(2, 4).exact
    1
    >>> lower_bound_ratio(3, 4).exact
    9/2
    """
    import sympy as sp

    _check(m, p)
    if m == 1:  # U = {0, a, -b}: delta = min(a, b)/2, margin = min(a, b): ratio 1/2 for any p
        return LowerBound(0.5, sp.Rational(1, 2), 1.0, "arc-length")
    if m == 2:
        exact = sp.simplify(1 / (2 * sp.cos(sp.pi / p) ** 2))
        c = math.cos(math.pi / p) * (1.0 + OUTWARD_ROUND_RTOL)
        return LowerBound(_down(exact), exact, c, "arc-length")
    cands = []
    if m == 3:
        cos_a = sp.Rational(p - 2, p)
        cands.append((1 / (2 * cos_a**2), float(cos_a), "cap-area"))
    else:
        c = _cap_area_cos(m, p)
        cands.append((None, c, "cap-area"))
    if p == m + 1:
        cands.append((sp.Rational(m * m, 2), 1.0 / m, "simplex"))
    exact, c, method = min(cands, key=lambda t: t[1])
    value = _down(exact) if exact is not None else (1.0 / (2.0 * c * c)) * (1.0 - OUTWARD_ROUND_RTOL)
    return LowerBound(value, exact, c, method)


def _down(expr) -> float:
    """A float at most ``expr`` (exact)."""
    v = float(expr.evalf(30))
    return math.nextafter(v, -math.inf) if v > 0 else v


def lower_bound_kept_2d(kept: Any, p: int) -> LowerBound | None:
    """The proven bound for p directions in the plane that include the kept ones (see above).

    Parameters
    ----------
    kept : array_like (k, 2)
        Kept actions (all of the design's norm R; the caller checks that exactly).
    p : int
        Total number of nonzero actions, kept ones included.

    Returns
    -------
    LowerBound or None
        None when fewer than one direction is kept (use :func:`lower_bound_ratio`).
    """
    import numpy as np

    K = np.asarray(kept, dtype=float).reshape(-1, 2)
    if K.shape[0] == 0:
        return None
    a = np.sort(np.mod(np.arctan2(K[:, 1], K[:, 0]), 2 * math.pi))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * math.pi]]))
    counts = np.zeros(len(gaps), dtype=int)
    for _ in range(p - len(gaps)):
        counts[int(np.argmax(gaps / (counts + 1)))] += 1
    G = float(np.max(gaps / (counts + 1)))
    if G >= math.pi:
        return None
    c = math.cos(G / 2)
    value = (1.0 / (2.0 * c * c)) * (1.0 - _SAFETY)
    return LowerBound(value, None, c, "kept-arcs")
