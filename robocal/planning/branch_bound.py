"""Branch and bound over a pool's m-subsets, for the criteria whose value is convex in the weights.

The criteria are those whose value is a convex function of the relaxed weights ``w``
(``M(w) = sum_c w_c B~_c^T B~_c``): test-pose (max_j eta_j: a maximum of convex functions),
test-pose-mean and A (linear in M^-1), D and O1 (-log det M, O1 ranks designs as D does) and E
(-sqrt(lambda_min)) (:func:`robocal.planning.exact.has_bound`). A node fixes the chosen
candidates F and leaves k more to choose among the remaining R; every completion is a feasible
point of the relaxation ``w_F = 1, 0 <= w_R <= 1, sum(w_R) = k``, and for any such w with
subgradient g (``g_c = d phi / d w_c``) convexity gives the certified bound (as in
:mod:`robocal.planning.bound`)::

    phi(w') >= phi(w) - g_R . w_R + (sum of the k smallest g_c over R)

A few Frank-Wolfe steps from uniform weights tighten it (:func:`node_bound`); nodes whose bound
reaches the best design found are pruned. Subtrees of at most ``SUBTREE_ENUMERATION``
completions are enumerated in one batch with the enumeration's helpers
(:mod:`robocal.planning.enumeration`). The condition number is not convex in w: it has no bound
and is proven only by exhaustive enumeration. Branch and bound stops after ``BRANCH_MAX_NODES``
bounded nodes or ``BRANCH_MAX_SUBSETS`` enumerated completions (counts, not seconds: the same
inputs give the same design on any machine); the design is then not proven
(``ExactResult.proven`` False).

Reports its counts to the progress bar (:func:`robocal.progress.tick`): the nodes bounded of
``BRANCH_MAX_NODES`` and the completions enumerated of ``BRANCH_MAX_SUBSETS``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.linalg

from ..criteria.a_optimality import AOptimality
from ..criteria.base import Criterion, cholesky_or_none
from ..criteria.d_optimality import DOptimality
from ..criteria.e_optimality import EOptimality
from ..criteria.test_pose import test_pose_eta
from ..criteria.test_pose_mean import TestPoseMean
from ..progress import tick
from .enumeration import (
    ExactResult,
    _batch_values,
    _better,
    _certified_best,
    _combinations,
    _information,
    _monotone,
    _subset_informations,
    subset_count,
)

BRANCH_MAX_NODES = 5_000
"""Branch and bound gives up (unproven) after this many bounded nodes..."""

BRANCH_MAX_SUBSETS = 100_000
"""...or after enumerating this many completions in its subtrees."""

SUBTREE_ENUMERATION = 512
"""Branch and bound enumerates a node's completions in one batch when there are at most this many."""

FRANK_WOLFE_STEPS = 4
"""Frank-Wolfe steps per node bound."""

PRUNE_RTOL = 1e-9
"""A node is pruned when its bound is within this fraction of the best value found."""


def _value_and_weight_gradient(criterion: Criterion, M: np.ndarray, rows: np.ndarray):
    """phi(M) and g_c = d phi(M + t B_c^T B_c) / dt at t = 0 for the candidates ``rows``
    (c, r, p): a subgradient of the convex phi(w). (inf, None) when M does not identify."""
    factor = cholesky_or_none(M)
    if factor is None:
        return float("inf"), None
    c, r, p = rows.shape
    flat = rows.reshape(-1, p)
    if isinstance(criterion, EOptimality):
        w, V = np.linalg.eigh(M)
        lam = max(float(w[0]), 1e-300)
        bv = (flat @ V[:, 0]).reshape(c, r)
        return -math.sqrt(lam), -np.sum(bv**2, axis=1) / (2 * math.sqrt(lam))
    P = scipy.linalg.cho_solve(factor, np.eye(p))
    if isinstance(criterion, DOptimality):  # -log det M (O1 ranks as D)
        value = -2.0 * float(np.sum(np.log(np.diag(factor[0]))))
        return value, -np.einsum("ip,ip->i", flat @ P, flat).reshape(c, r).sum(axis=1)
    if isinstance(criterion, AOptimality):
        R = P
        value = float(np.trace(P))
    elif isinstance(criterion, TestPoseMean):
        R = P @ criterion.R
        value = float(np.sum(criterion.R * R))
    else:  # TestPose: the active (largest) test pose's eta
        eta = test_pose_eta(factor[0], criterion.test_rows)
        j = int(np.argmax(eta))
        R = P @ criterion.test_rows[j].T
        value = float(eta[j])
    W = flat @ R
    return value, -np.sum((W * W).reshape(c, -1), axis=1)


def node_bound(criterion: Criterion, M_fixed: np.ndarray, rows_free: np.ndarray, k: int,
               steps: int = FRANK_WOLFE_STEPS, stop_at: float = np.inf,
               info_free: np.ndarray | None = None) -> float:
    """Certified lower bound of the value of every design ``M_fixed + (k of rows_free)`` (see
    the module docstring); -inf when no relaxed design near uniform weights identifies.

    Args:
        M_fixed: information of the chosen candidates, (p, p).
        rows_free: rows of the candidates still free, (n, r, p), n >= k.
        k: how many of them a completion takes.
        stop_at: return as soon as the bound reaches this value (the node is pruned).
        info_free: ``B~_c^T B~_c`` of those candidates, (n, p, p), if already computed.
    """
    n = len(rows_free)
    info = (np.einsum("crp,crq->cpq", rows_free, rows_free) if info_free is None
            else info_free)
    w = np.full(n, k / n)
    best = -np.inf
    for _ in range(steps + 1):
        phi, g = _value_and_weight_gradient(criterion, M_fixed + np.tensordot(w, info, 1),
                                            rows_free)
        if g is None:
            return best
        order = np.argpartition(g, k - 1)[:k] if k < n else np.arange(n)
        best = max(best, phi - float(g @ w) + float(g[order].sum()))
        if best >= stop_at:
            return best
        vertex = np.zeros(n)
        vertex[order] = 1.0
        w = 0.5 * (w + vertex)  # a Frank-Wolfe step of length 1/2 (every w stays feasible)
    return best


def branch_and_bound(rows: np.ndarray, criterion: Criterion, m: int, incumbent=None,
                     max_nodes: int = BRANCH_MAX_NODES, order=None,
                     max_subsets: int = BRANCH_MAX_SUBSETS,
                     time_limit: float | None = None) -> ExactResult:
    """The best m-subset by depth-first branch and bound with the node bound of
    :func:`node_bound` (``has_bound(criterion)`` must hold); subtrees of at most
    ``SUBTREE_ENUMERATION`` completions are enumerated in one batch.

    Args:
        incumbent: a design to beat (e.g. the exchange's), m candidate indices.
        max_nodes, max_subsets: stop (unproven) after this many node bounds or enumerated
            completions. time_limit: seconds, for scripts only (None: the planner's searches
            give the same design on any machine).
        order: the order candidates are branched on (default: pool order); good candidates
            first find good designs early.
    """
    N, _, p = rows.shape
    info = np.einsum("crp,crq->cpq", rows, rows)
    order = [int(c) for c in (np.arange(N) if order is None else order)]
    best_design = tuple(sorted(int(c) for c in incumbent)) if incumbent is not None else None
    best_value = (criterion.value(_information(rows, best_design)) if best_design is not None
                  else np.inf)
    nodes, leaves, complete, t0 = 0, 0, True, time.perf_counter()

    def tol(v):
        return v - PRUNE_RTOL * abs(v) if np.isfinite(v) else np.inf

    def report():
        tick("node", nodes, max_nodes, upper=True, within=f"{leaves}/{max_subsets} completions")

    stack = [((), 0)]  # (chosen candidates, next position in order)
    while stack:
        chosen, pos = stack.pop()
        k = m - len(chosen)
        free = order[pos:]
        if len(free) < k:
            continue
        M = info[list(chosen)].sum(axis=0) if chosen else np.zeros((p, p))
        if subset_count(len(free), k) <= SUBTREE_ENUMERATION:
            if leaves >= max_subsets:
                complete = False
                break
            subsets = _combinations(free, k)
            leaves += len(subsets)
            if _monotone(criterion):  # certified lower bounds, exact values where they help
                Ms = _subset_informations(info.reshape(N, p * p), p, subsets, M)
                value, c = _certified_best(criterion, Ms, best_value)
            else:
                vals = _batch_values(criterion, info, M, subsets)
                c = int(np.argmin(vals))
                value, c = (float(vals[c]), c) if _better(float(vals[c]), best_value) else (
                    best_value, -1)
            if c >= 0:
                best_value = value
                best_design = tuple(sorted(chosen + tuple(int(x) for x in subsets[c])))
            report()
            continue
        if nodes >= max_nodes or leaves >= max_subsets or (
                time_limit is not None and time.perf_counter() - t0 > time_limit):
            complete = False
            break
        nodes += 1
        report()
        if chosen and np.isfinite(best_value):
            lb = node_bound(criterion, M, rows[free], k, stop_at=tol(best_value),
                            info_free=info[free])
            if lb >= tol(best_value):
                continue
        # children: the next chosen candidate is order[i]; pushed so that i = pos pops first
        for i in range(len(order) - k, pos - 1, -1):
            stack.append((chosen + (order[i],), i + 1))
    if best_design is None:
        best_design, best_value = tuple(range(m)), np.inf
    value = criterion.value(_information(rows, best_design))
    return ExactResult(best_design, float(value), complete, "branch-and-bound",
                       subset_count(N, m), nodes)


__all__ = ["BRANCH_MAX_NODES", "BRANCH_MAX_SUBSETS", "FRANK_WOLFE_STEPS", "PRUNE_RTOL",
           "SUBTREE_ENUMERATION", "branch_and_bound", "node_bound"]
