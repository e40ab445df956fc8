"""The force balance of the formation request: a sharper bound than sum_i delta_i^2 (exact).

The request of (eq:cl_z_nnc) is -y with y = (B ⊗ I_m) D_z e, and 1^T B = 0, so sum_i y_i = 0 for
every state (internal forces balance). In Psi each -y_i lies in V_i = V_{U_i}(0), hence

    ||y||^2 = sum_i ||y_i||^2 <= Y^2 := max { sum_i ||eta_i||^2 : eta_i in cl V_i, sum_i eta_i = 0 },

and Y^2 <= sum_i delta_i^2 (drop the balance). The maximum of a convex function over the bounded
polytope P = prod_i cl V_i ∩ {sum eta_i = 0} is attained at a vertex; a vertex has N m linearly
independent active constraints, the m balance equations among them, so :func:`balanced_force_sq`
enumerates every choice of N m - m facet rows, solves exactly (``flint.fmpq_mat``), keeps the
feasible solutions and returns the exact maximum. The enumeration is bounded by a count.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import flint

__all__ = ["balanced_force_sq", "verify_balanced_point"]

MAX_SUBSETS = 200


def _rows(cells: list[Any], m: int) -> tuple[list[list[flint.fmpq]], list[flint.fmpq]] | None:
    n = len(cells)
    rows, rhs = [], []
    for i, c in enumerate(cells):
        if c.arithmetic != "rational":
            return None
        for a, b in zip(c.A_exact, c.b_exact):
            row = [flint.fmpq(0)] * (n * m)
            row[i * m:(i + 1) * m] = [flint.fmpq(v) for v in a]
            rows.append(row)
            rhs.append(flint.fmpq(b))
    return rows, rhs


def balanced_force_sq(cells: list[Any], m: int, *, max_subsets: int = MAX_SUBSETS) -> flint.fmpq | None:
    """Y^2 = max sum_i ||eta_i||^2 over prod_i cl V_i ∩ {sum_i eta_i = 0}, exactly; or None.

    None when a cell is not rational or the vertex enumeration would exceed ``max_subsets``
    active sets (the caller then keeps sum_i delta_i^2).

    Examples
    --------
    Two agents with the same symmetric cell: the balance eta_2 = -eta_1 costs nothing.

    >>> from nnverify.geometry.actionset import action_set
    >>> from nnverify.bounds.wc_cells import cell_data
    >>> U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    >>> c = cell_data(U, where="doc")
    >>> balanced_force_sq([c, c], 2) == 2 * c.delta_sq_upper
    True
    """
    n = len(cells)
    data = _rows(cells, m)
    if data is None:
        return None
    rows, rhs = data
    k = n * m - m
    if math.comb(len(rows), k) > max_subsets:
        return None
    balance = [[flint.fmpq(1) if col % m == a else flint.fmpq(0) for col in range(n * m)] for a in range(m)]
    best = flint.fmpq(0)
    for act in itertools.combinations(range(len(rows)), k):
        A = flint.fmpq_mat([rows[j] for j in act] + balance)
        if A.rank() < n * m:
            continue
        sol = A.solve(flint.fmpq_mat([[rhs[j]] for j in act] + [[flint.fmpq(0)]] * m))
        eta = [sol[t, 0] for t in range(n * m)]
        if not verify_balanced_point(rows, rhs, eta, m):
            continue
        best = max(best, sum((v * v for v in eta), flint.fmpq(0)))
    return best


def verify_balanced_point(rows: list[list[flint.fmpq]], rhs: list[flint.fmpq], eta: list[flint.fmpq], m: int) -> bool:
    """Exactly: eta lies in prod_i cl V_i (every row) and sum_i eta_i = 0."""
    if any(sum((a * v for a, v in zip(row, eta)), flint.fmpq(0)) > b for row, b in zip(rows, rhs)):
        return False
    n = len(eta) // m
    return all(sum((eta[i * m + a] for i in range(n)), flint.fmpq(0)) == 0 for a in range(m))
