"""Branch-and-bound on the SDP bound: split one cell by a hyperplane where the relaxation is loose.

A node is P intersected with rational cuts s - <c, w_a> >= 0. Branching on (a, c, s) makes two
children with cuts (a, c, s) and (a, -c, -s); together they cover the node. A child replaces its
parent only when both children carry a verified certificate, so at every moment the leaves
cover P and the largest leaf bound is a certified upper bound on max ||z||^2. The split is taken
on the agent whose lifted block has the largest variance tr(V_aa - v_a v_a^T), along its
principal direction, through the relaxation's mean.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.tolerances import BRANCH_VAR_RTOL, TINY
from nnverify.errors import NotCertified, SolverFailure
from nnverify.bounds.wc_certificate import (
    SdpCertificate,
    cut_row_float,
    round_certificate,
    verify_certificate,
)
from nnverify.bounds._types import BnbOutcome
from nnverify.bounds.wc_local import ascend
from nnverify.bounds.wc_problem import PsiProblem
from nnverify.bounds.wc_sdp import SdpSolution, solve_relaxation


@dataclass
class Node:
    cuts: tuple
    sol: SdpSolution
    cert: SdpCertificate
    children: list = field(default_factory=list)
    split: tuple | None = None
    dead: bool = False

    @property
    def t(self) -> float:
        return (int(self.cert.t.p) / int(self.cert.t.q))


def _q(x: float, bits: int = 30) -> flint.fmpq:
    return flint.fmpq(int(round(x * (1 << bits))), 1 << bits)


def _block(problem: PsiProblem, X: np.ndarray, a: int) -> tuple[np.ndarray, np.ndarray]:
    N, m = problem.n_agents, problem.dimension
    if a < N - 1:
        E = np.zeros((m, problem.n))
        E[:, a * m:(a + 1) * m] = np.eye(m)
    else:
        E = -np.kron(np.ones((1, N - 1)), np.eye(m))
    mean = E @ X[1:, 0]
    cov = E @ X[1:, 1:] @ E.T - np.outer(mean, mean)
    return mean, cov


def _solve_node(problem: PsiProblem, cuts: tuple, rlt: str) -> tuple[SdpSolution, SdpCertificate]:
    extra = np.array([cut_row_float(problem, a, c, s) for a, c, s in cuts]) if cuts else None
    sol = solve_relaxation(problem, extra=extra, rlt=rlt)
    cert = round_certificate(problem, sol, cuts=cuts)
    return sol, cert


def branch_and_bound(problem: PsiProblem, root: Node, *, lower_sq: float, best_v: np.ndarray,
                     gap_target: float, max_nodes: int = 64, rlt: str = "full") -> BnbOutcome:
    """Refine the root's certified bound until upper/lower <= gap_target or ``max_nodes`` nodes are solved.

    The budget is a count (every split solves two children), so the tree, and with it the
    bound, depends on the input only. Splits are taken in a fixed order (largest leaf bound
    first, ties by creation order); the split hyperplane is rounded to 2^-30 so that the last
    bits of the relaxation's solution do not change the tree.
    """
    heap: list[tuple[float, int, Node]] = [(-root.t, 0, root)]
    counter, nodes = 1, 1
    target_sq = gap_target ** 2
    while heap:
        negt, _, node = heap[0]
        if -negt <= lower_sq * target_sq or nodes + 2 > max_nodes:
            break
        heapq.heappop(heap)
        X = node.sol.X
        best_a, best_var, best_dir, best_mean = None, 0.0, None, None
        for a in range(problem.n_agents):
            mean, cov = _block(problem, X, a)
            w, U = np.linalg.eigh(cov)
            if w[-1] > best_var:
                best_a, best_var, best_dir, best_mean = a, float(w[-1]), U[:, -1], mean
        if best_a is None or best_var <= BRANCH_VAR_RTOL * max(lower_sq, TINY):
            node.dead = True
            continue
        c = [_q(x) for x in best_dir]
        s = _q(float(np.dot(best_dir, best_mean)))
        kids = []
        try:
            for sign in (1, -1):
                cut = (best_a, tuple(ci * sign for ci in c), s * sign)
                cuts = node.cuts + (cut,)
                sol, cert = _solve_node(problem, cuts, rlt)
                kids.append(Node(cuts=cuts, sol=sol, cert=cert))
        except (SolverFailure, NotCertified):
            node.dead = True  # keep it as a leaf; its own certificate still covers it
            continue
        node.children, node.split = kids, (best_a, tuple(c), s)
        nodes += 2
        for k in kids:
            v0 = k.sol.X[1:, 0]
            try:
                v, fv = ascend(problem, v0)
            except SolverFailure:
                fv = -1.0
            if fv > lower_sq:
                lower_sq, best_v = fv, v
            heapq.heappush(heap, (-k.t, counter, k))
            counter += 1
    leaves = collect_leaves(root)
    upper = max((lf.cert.t for lf in leaves), default=root.cert.t)
    return BnbOutcome(upper_sq=upper, lower_sq=lower_sq, best_v=best_v, nodes=nodes, leaves=len(leaves))


def collect_leaves(node: Node) -> list[Node]:
    if not node.children:
        return [node]
    out: list[Node] = []
    for k in node.children:
        out.extend(collect_leaves(k))
    return out


def tree_certificate(node: Node) -> dict[str, Any]:
    """The tree as plain data: {"cuts", "certificate"} at leaves, {"split", "children"} inside."""
    if not node.children:
        return {"cuts": node.cuts, "certificate": node.cert}
    return {"cuts": node.cuts, "split": node.split, "children": [tree_certificate(k) for k in node.children]}


def verify_tree(problem: PsiProblem, tree: dict[str, Any], cuts: tuple = ()) -> flint.fmpq:
    """Verify a branch-and-bound certificate; returns the certified bound on max ||z||^2.

    Checks that each split's two children carry exactly the parent's cuts plus (a, c, s) and
    (a, -c, -s) (so they cover the parent) and that every leaf certificate verifies for its cuts.

    Raises
    ------
    NotCertified
        On any mismatch or failed leaf.
    """
    if tuple(tree.get("cuts", ())) != tuple(cuts):
        raise NotCertified("branch-and-bound certificate: node cuts do not match the path from the root")
    if "children" not in tree:
        cert = tree["certificate"]
        if tuple(cert.cuts) != tuple(cuts):
            raise NotCertified("branch-and-bound certificate: leaf certificate proves a different region")
        return verify_certificate(problem, cert)
    a, c, s = tree["split"]
    kids = tree["children"]
    if len(kids) != 2:
        raise NotCertified("branch-and-bound certificate: a split needs exactly two children")
    c = tuple(c)
    want = [cuts + ((a, c, s),), cuts + ((a, tuple(-ci for ci in c), -s),)]
    vals = [verify_tree(problem, k, w) for k, w in zip(kids, want)]
    return max(vals)
