"""Exact checks of the large-N (modal) certificate for max ||z||^2 over the consensus set Psi.

The certificate (built by :mod:`nnverify.bounds.large_n`) proves, for every state x in the closed
Psi = {x : w_i = -(L⊗I)x_i in V_i for all i},

.. math:: \\|z\\|^2 \\le \\sum_k d_k \\|y_k\\|^2 + \\tau \\sum_i \\rho_i, \\qquad
          y_k = \\textstyle\\sum_i \\phi_{k,i}\\, w_i \\in \\mathbb R^m,

from three exactly checked facts:

1. **Matrix inequality.** M = tau L^2 - L + Psi D Psi^T >= 0 with Psi = L Phi^T (Phi: K rational
   rows, D = diag(d_k) > 0). Then x_c^T L x_c <= sum_k d_k (phi_k . L x_c)^2 + tau ||L x_c||^2
   for each coordinate c, and ||z||^2 = sum_c x_c^T L x_c with w_c = -L x_c. Since M 1 = 0, M >= 0
   follows from M_hat > 0 (one agent grounded), decided by Sylvester's law of inertia on the arrow
   matrix [[B_hat, Psi_hat], [Psi_hat^T, -D^{-1}]] (B = tau L^2 - L banded): it has exactly K
   negative pivots and no zero pivot iff M_hat > 0. The LDL^T is exact over Q and banded (no fill
   outside the band and the K arrow columns), so its cost is O(N (bw + K)^2) rational operations.
2. **Modal part.** The directions q on the surface of the cube [-1, 1]^(mK) are tiled by the
   leaves of a midpoint-split tree (covering by construction). For a leaf with centre q0 and
   vertices q_e, p = S q (S = diag(s), rational) and <p, y>_D = sum_k d_k p_k . y_k: every y whose
   direction lies in the leaf's cone satisfies
   ||y||_D^2 <= h(p0)^2 max_e ||p_e||_D^2 / <p0, p_e>_D^2 (the angle to p0 is at most the largest
   angle to a vertex: the D-cone of half-angle theta < 90 degrees is convex). The support value
   h(p0) = max_{w in P} <p0, y(w)>_D is bounded by weak LP duality:
   h(p0) <= sum_i max_j eta_ij . (g_i - c) for any rational c, g_i = sum_k d_k phi_{k,i} p0_k,
   eta_ij the vertices of V_i.
3. **Ball part.** ||w_i||^2 <= rho_i (rho_i >= delta_i^2 proven with the cells).

Everything here is exact rational arithmetic (``flint.fmpq``); floats never enter a decision.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import flint

from nnverify.errors import NotCertified

__all__ = ["ModalCertificate", "arrow_pd", "bareiss_negatives", "leaf_bound_sq", "modal_matrix_pd", "sparse_pd",
           "verify_modal"]

_Q0 = flint.fmpq(0)


@dataclass(frozen=True)
class ModalCertificate:
    """Data of the modal certificate (all exact).

    Attributes
    ----------
    tau : fmpq
        Weight of the ball part (tau >= 1/lambda_{K+2} in exact terms, proven by the inertia test).
    d : tuple of fmpq
        Modal weights d_k > 0 (K of them; K = 0 is the corrected bound sum_i rho_i tau).
    phi : tuple of tuples of fmpq
        Phi, K rows of N rational entries (approximate eigenvectors of L).
    order : tuple of int
        Agent order of the banded LDL^T (the last agent is grounded).
    scale : tuple of fmpq
        S = diag(s) of length m K mapping cube directions q to p = S q.
    tree : tuple
        Per cube face (axis, sign), a preorder token list: ("split", axis) or ("leaf", c) with c
        the m rational multipliers of the sum constraint.
    """

    tau: Any
    d: tuple
    phi: tuple
    order: tuple
    scale: tuple
    tree: tuple


# --- 1. the matrix inequality ----------------------------------------------------------------------


def _zero(x: Any) -> bool:
    """x is exactly zero (an arb ball counts only when it is the exact point 0)."""
    return x.is_zero() if isinstance(x, flint.arb) else x == 0


def _sign(x: Any) -> int:
    """Proven sign of x: 1, -1, or 0 (zero, or a ball containing 0: undecided)."""
    if x > 0:
        return 1
    if x < 0:
        return -1
    return 0


def arrow_pd(band: list[list[Any]], arrow: list[list[Any]], corner_diag: list[Any]) -> bool:
    """Rigorous test that B + Psi D Psi^T > 0 via the inertia of the arrow matrix.

    Parameters
    ----------
    band : list of lists of fmpq or arb
        Row i holds B[i, i], B[i, i+1], ..., B[i, i+bw] (the upper band of a symmetric B).
    arrow : list of lists (same number type)
        Row i holds Psi[i, 0..K-1].
    corner_diag : list of fmpq
        d_k > 0 (the corner of the arrow matrix is -diag(1/d_k)).

    Returns
    -------
    bool
        True iff the LDL^T of [[B, Psi], [Psi^T, -D^{-1}]] (no pivoting) has every pivot's sign
        proven, none zero, and exactly K negative pivots: then, by Sylvester's law of inertia,
        B + Psi D Psi^T is positive definite. Over fmpq this is exact; over arb every operation
        encloses the exact one, so a proven sign pattern is the exact pattern. False means "not
        proven". The input lists are consumed (overwritten).
    """
    n = len(band)
    K = len(corner_diag)
    if any(not (dk > 0) for dk in corner_diag):
        return False
    one = flint.arb(1) if n and isinstance(band[0][0], flint.arb) else flint.fmpq(1)
    corner = [[(-one / corner_diag[a]) if a == b else one * 0 for b in range(K)] for a in range(K)]
    neg = 0
    for k in range(n):
        rk, ak = band[k], arrow[k]
        p = rk[0]
        sg = _sign(p)
        if sg == 0:
            return False
        if sg < 0:
            neg += 1
            if neg > K:
                return False
        for a in range(1, len(rk)):
            e = rk[a]
            if _zero(e):
                continue
            f = e / p
            ri = band[k + a]
            for b in range(a, len(rk)):
                if not _zero(rk[b]):
                    ri[b - a] -= f * rk[b]
            ai = arrow[k + a]
            for q in range(K):
                if not _zero(ak[q]):
                    ai[q] -= f * ak[q]
        for q in range(K):
            if _zero(ak[q]):
                continue
            fq = ak[q] / p
            for r in range(K):
                corner[q][r] -= fq * ak[r]
    for k in range(K):
        p = corner[k][k]
        sg = _sign(p)
        if sg == 0:
            return False
        if sg < 0:
            neg += 1
        for i in range(k + 1, K):
            f = corner[i][k] / p
            for j in range(k + 1, K):
                corner[i][j] -= f * corner[k][j]
    return neg == K


def bareiss_negatives(band: list[list[int]], arrow: list[list[int]], corner: list[list[int]]) -> int | None:
    """Number of negative eigenvalues of the symmetric integer arrow matrix [[B, Psi], [Psi^T, C]].

    Fraction-free (Bareiss) elimination in the band order: after step k an entry is the leading
    (k+1) x (k+1) minor bordered by its row and column (Sylvester's identity), so every division
    is exact and the numbers grow only linearly in bits. Rows not yet reached by the band are kept
    unscaled and multiplied by the current leading minor when they enter (an uncoupled row's
    bordered minor is that minor times the entry). The leading principal minors D_1, D_2, ... are
    the diagonal pivots; by Jacobi's rule the number of sign changes in 1, D_1, ..., D_n is the
    number of negative eigenvalues when no D_k is zero.

    Parameters
    ----------
    band : list of lists of int
        Row i: B[i, i], ..., B[i, i + bw] (upper band).
    arrow : list of lists of int
        Row i: Psi[i, 0..K-1].
    corner : list of lists of int
        C (K x K, symmetric).

    Returns
    -------
    int or None
        The count, or None when a leading minor vanishes (inertia not decided this way).
        The inputs are consumed.
    """
    n, K = len(band), len(corner)
    bw = max((len(r) for r in band), default=1) - 1
    prev = flint.fmpz(1)
    neg, sign_prev = 0, 1
    a = [[flint.fmpz(v) for v in r] for r in band]
    ar = [[flint.fmpz(v) for v in r] for r in arrow]
    c = [[flint.fmpz(v) for v in r] for r in corner]
    for k in range(n):
        if k > 0 and k + bw < n:
            i = k + bw  # row i enters the window: its bordered minors are D_k times its entries
            a[i] = [v * prev for v in a[i]]
            ar[i] = [v * prev for v in ar[i]]
        p = a[k][0]
        if p == 0:
            return None
        sg = 1 if p > 0 else -1
        if sg != sign_prev:
            neg += 1
        sign_prev = sg
        rk, ak = a[k], ar[k]
        for t in range(1, min(bw, n - 1 - k) + 1):
            i = k + t
            ri = a[i]
            e = rk[t]
            for j in range(len(ri)):
                kj = rk[t + j] if t + j < len(rk) else 0
                ri[j] = (p * ri[j] - e * kj) // prev
            ai = ar[i]
            for q in range(K):
                ai[q] = (p * ai[q] - e * ak[q]) // prev
        for q in range(K):
            for r in range(K):
                c[q][r] = (p * c[q][r] - ak[q] * ak[r]) // prev
        prev = p
    for k in range(K):
        p = c[k][k]
        if p == 0:
            return None
        sg = 1 if p > 0 else -1
        if sg != sign_prev:
            neg += 1
        sign_prev = sg
        for i in range(k + 1, K):
            for j in range(k + 1, K):
                c[i][j] = (p * c[i][j] - c[i][k] * c[k][j]) // prev
        prev = p
    return neg


def _neighbours(n_agents: int, edges) -> list[dict[int, int]]:
    """Rows of the integer Laplacian L = B B^T as dicts (rebuilt here from the edges)."""
    rows: list[dict[int, int]] = [{} for _ in range(n_agents)]
    for i, j in edges:
        if i == j:
            continue
        rows[i][j] = rows[i].get(j, 0) - 1
        rows[j][i] = rows[j].get(i, 0) - 1
        rows[i][i] = rows[i].get(i, 0) + 1
        rows[j][j] = rows[j].get(j, 0) + 1
    return rows


def modal_matrix_pd(n_agents: int, edges, cert: ModalCertificate) -> bool:
    """Exact test of M = tau L^2 - L + (L Phi^T) D (L Phi^T)^T >= 0 (fact 1 of the module docstring)."""
    N = n_agents
    order = list(cert.order)
    if sorted(order) != list(range(N)):
        raise NotCertified("modal certificate: the agent order is not a permutation")
    K = len(cert.d)
    if len(cert.phi) != K or any(len(r) != N for r in cert.phi):
        raise NotCertified("modal certificate: Phi must have K rows of N entries")
    L = _neighbours(N, edges)
    pos = {a: t for t, a in enumerate(order)}
    n = N - 1
    L2: list[dict[int, int]] = []
    for a in order[:n]:
        acc: dict[int, int] = {}
        for j, lij in L[a].items():
            for k, ljk in L[j].items():
                acc[k] = acc.get(k, 0) + lij * ljk
        L2.append(acc)
    bw = 0
    for t, a in enumerate(order[:n]):
        for k in L2[t]:
            if pos[k] < n:
                bw = max(bw, abs(pos[k] - t))
    tau = cert.tau
    band = []
    for t, a in enumerate(order[:n]):
        row: list[Any] = [_Q0] * min(bw + 1, n - t)
        for k, v in L2[t].items():
            s = pos[k] - t
            if 0 <= s < len(row):
                row[s] += tau * v
        for k, v in L[a].items():
            s = pos[k] - t
            if 0 <= s < len(row):
                row[s] -= v
        band.append(row)
    arrow = []
    for a in order[:n]:
        arrow.append([sum((v * cert.phi[q][k] for k, v in L[a].items()), _Q0) for q in range(K)])
    return bareiss_negatives(*_integer_arrow(band, arrow, list(cert.d))) == K


def _lcm_den(values) -> flint.fmpz:
    den = flint.fmpz(1)
    for v in values:
        q = flint.fmpq(v).q
        if den % q != 0:
            den = den * q // flint.fmpz.gcd(den, q)
    return den


def _integer_arrow(band: list, arrow: list, d: list) -> tuple[list, list, list]:
    """Integer arrow matrix with the inertia of [[B, Psi], [Psi^T, -D^{-1}]].

    One positive scale s (the band's common denominator) for the whole matrix and the congruence
    diag(1, ..., 1, c_q) with c_q = num(d_q) den(psi_q): column q becomes s c_q psi_q and the corner
    -s c_q^2 / d_q = -s num(d_q) den(d_q) den(psi_q)^2, all integers; the band keeps its own
    (small) denominator, which is what the bit growth of the elimination depends on.
    """
    K = len(d)
    s = _lcm_den(itertools.chain.from_iterable(band))
    band_i = [[int((v * s).p) for v in row] for row in band]
    arrow_i = [[0] * K for _ in arrow]
    corner = [[0] * K for _ in range(K)]
    for q in range(K):
        dq = flint.fmpq(d[q])
        dpsi = _lcm_den(row[q] for row in arrow)
        cq = dq.p * dpsi
        for i, row in enumerate(arrow):
            v = flint.fmpq(row[q]) * s * cq
            arrow_i[i][q] = int(v.p)
        corner[q][q] = -int(s * dq.p * dq.q * dpsi * dpsi)
    return band_i, arrow_i, corner


def sparse_pd(n: int, rows: list[dict[int, Any]]) -> bool:
    """Exact test that a sparse symmetric rational matrix is positive definite.

    ``rows[i]`` maps column j to the (rational) entry (i, j); both triangles must be given. The
    matrix is reordered by reverse Cuthill-McKee (congruence by a permutation), scaled by the
    common denominator and tested by :func:`bareiss_negatives` (zero negative eigenvalues and no
    vanishing leading minor). False means "not proven" (singular leading minor or not PD).
    """
    import numpy as np
    import scipy.sparse as sps
    import scipy.sparse.csgraph as csg

    if n == 0:
        return True
    r = [i for i in range(n) for _ in rows[i]]
    c = [j for i in range(n) for j in rows[i]]
    pat = sps.csr_matrix((np.ones(len(r)), (r, c)), shape=(n, n))
    order = [int(t) for t in csg.reverse_cuthill_mckee(pat, symmetric_mode=True)]
    pos = {a: t for t, a in enumerate(order)}
    bw = max((abs(pos[j] - pos[i]) for i in range(n) for j in rows[i]), default=0)
    band = []
    for t, a in enumerate(order):
        row: list[Any] = [_Q0] * min(bw + 1, n - t)
        for j, v in rows[a].items():
            off = pos[j] - t
            if 0 <= off < len(row):
                row[off] = flint.fmpq(v)
        band.append(row)
    s = _lcm_den(itertools.chain.from_iterable(band))
    band_i = [[int((v * s).p) for v in row] for row in band]
    return bareiss_negatives(band_i, [[] for _ in range(n)], []) == 0


# --- 2. the modal part -----------------------------------------------------------------------------


def _dot_d(p: list, q: list, d: tuple, m: int) -> Any:
    return sum((d[k] * sum((p[k * m + c] * q[k * m + c] for c in range(m)), _Q0) for k in range(len(d))), _Q0)


def leaf_bound_sq(box_lo: list, box_hi: list, c: list, cert: ModalCertificate, vertices: list,
                  cell_of: list, m: int) -> Any:
    """Exact upper bound on ||y||_D^2 over the directions of one leaf (fact 2); None if its
    cone is not within 90 degrees of its centre (the leaf proves nothing).

    ``vertices[t]`` lists the exact vertices of the t-th distinct cell and ``cell_of[i]`` is agent
    i's cell index.
    """
    d, s = cert.d, cert.scale
    dim = len(box_lo)
    q0 = [(box_lo[a] + box_hi[a]) / 2 for a in range(dim)]
    p0 = [s[a] * q0[a] for a in range(dim)]
    worst = None
    free = [a for a in range(dim) if box_lo[a] != box_hi[a]]
    for mask in range(1 << len(free)):
        pe = list(box_lo)
        for b, a in enumerate(free):
            if mask >> b & 1:
                pe[a] = box_hi[a]
        pe = [s[a] * pe[a] for a in range(dim)]
        ip = _dot_d(p0, pe, d, m)
        if not (ip > 0):
            return None
        r = _dot_d(pe, pe, d, m) / (ip * ip)
        worst = r if worst is None or r > worst else worst
    K = len(d)
    # alpha[t][j][k] = d_k (eta_tj . p0_k), beta[t][j] = eta_tj . c
    alpha, beta = [], []
    for verts in vertices:
        alpha.append([[d[k] * sum((eta[c_] * p0[k * m + c_] for c_ in range(m)), _Q0) for k in range(K)]
                      for eta in verts])
        beta.append([sum((eta[c_] * c[c_] for c_ in range(m)), _Q0) for eta in verts])
    h = _Q0
    for i, t in enumerate(cell_of):
        vals = [sum((cert.phi[k][i] * al[k] for k in range(K)), _Q0) - be for al, be in zip(alpha[t], beta[t])]
        h += max(vals)
    if h < 0:
        raise NotCertified("modal certificate: negative support bound (impossible for 0 in P)")
    return None if worst is None else h * h * worst


def _leaves(tree_face: tuple, lo: list, hi: list):
    """Walk a preorder split list, yielding (lo, hi, c) of every leaf (covering by construction)."""
    stack = [(list(lo), list(hi))]
    for tok in tree_face:
        if not stack:
            raise NotCertified("modal certificate: split tree has surplus tokens")
        blo, bhi = stack.pop()
        if tok[0] == "split":
            a = int(tok[1])
            if not (0 <= a < len(blo)) or blo[a] == bhi[a]:
                raise NotCertified("modal certificate: split along a fixed axis")
            mid = (blo[a] + bhi[a]) / 2
            left_hi, right_lo = list(bhi), list(blo)
            left_hi[a], right_lo[a] = mid, mid
            stack.append((right_lo, list(bhi)))
            stack.append((list(blo), left_hi))
        elif tok[0] == "leaf":
            yield blo, bhi, list(tok[1])
        else:
            raise NotCertified(f"modal certificate: unknown tree token {tok[0]!r}")
    if stack:
        raise NotCertified("modal certificate: split tree ends with uncovered boxes")


def modal_part_sq(cert: ModalCertificate, vertices: list, cell_of: list, m: int) -> tuple[Any, int]:
    """Exact bound on max_{w in P} sum_k d_k ||y_k||^2 from the leaf tree; (bound, leaves)."""
    dim = m * len(cert.d)
    faces = [(a, sg) for a in range(dim) for sg in (1, -1)]
    if len(cert.tree) != len(faces):
        raise NotCertified(f"modal certificate: {len(cert.tree)} face trees, expected {len(faces)}")
    one = flint.fmpq(1)
    best, count = _Q0, 0
    for (a, sg), tf in zip(faces, cert.tree):
        lo = [-one] * dim
        hi = [one] * dim
        lo[a] = hi[a] = flint.fmpq(sg)
        for blo, bhi, c in _leaves(tf, lo, hi):
            if len(c) != m:
                raise NotCertified("modal certificate: a leaf needs m multipliers")
            b = leaf_bound_sq(blo, bhi, c, cert, vertices, cell_of, m)
            if b is None:
                raise NotCertified("modal certificate: a leaf spans 90 degrees or more")
            count += 1
            best = max(best, b)
    return best, count


def verify_modal(n_agents: int, edges, cert: ModalCertificate, vertices: list, cell_of: list,
                 rho: list, m: int) -> Any:
    """Re-check a modal certificate; returns the proven bound on max ||z||^2 over Psi.

    Parameters
    ----------
    n_agents, edges
        The graph (the Laplacian is rebuilt from the edges).
    cert : ModalCertificate
    vertices : list of lists of exact points
        The vertices of each distinct Voronoi cell V_i (they must be exact).
    cell_of : list of int
        Agent i's cell index.
    rho : list of fmpq
        rho_i >= delta_i^2 per agent.
    m : int
        Dimension.

    Raises
    ------
    NotCertified
        If any check fails.
    """
    if not (cert.tau > 0) or any(not (x > 0) for x in cert.d) or any(not (x > 0) for x in cert.scale):
        raise NotCertified("modal certificate: tau, d_k and the scales must be > 0")
    if len(cert.scale) != m * len(cert.d):
        raise NotCertified("modal certificate: need m K scales")
    if not modal_matrix_pd(n_agents, edges, cert):
        raise NotCertified("modal certificate: tau L^2 - L + Psi D Psi^T is not proven positive semidefinite")
    ball = cert.tau * sum(rho, _Q0)
    if not cert.d:
        return ball
    low, _ = modal_part_sq(cert, vertices, cell_of, m)
    return low + ball
