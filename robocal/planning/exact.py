"""Provably best designs on small candidate pools: exhaustive enumeration or branch and bound.

The exact problem chooses m distinct candidates of a pool of N (``C(N, m)`` subsets,
:func:`subset_count`) minimising a criterion's value (:meth:`robocal.criteria.Criterion.value`,
inf for designs that do not identify every parameter: reciprocal condition number of M~ below
``RCOND_MIN``, not merely a successful Cholesky factorisation).

* **Exhaustive** (``C(N, m) <= EXHAUSTIVE_MAX_SUBSETS``): every subset, evaluated in batches
  (``M~_S = sum_c B~_c^T B~_c`` from the candidates' precomputed rank-r terms). Criteria that
  fall as M~ grows (test-pose, test-pose-mean, D, O1) get a certified lower bound of every
  subset from ``M~_S + delta I`` (LU factorisations only) and the exact value, identifiability
  test included, only where that bound beats the best found; A, E and the condition number use
  one batched eigendecomposition. Proves the optimum for every criterion.
* **Branch and bound** otherwise, for the criteria whose value is a convex function of the
  relaxed weights ``w`` (``M(w) = sum_c w_c B~_c^T B~_c``): test-pose (max_j eta_j: a maximum of
  convex functions), test-pose-mean and A (linear in M^-1), D and O1 (-log det M, O1 ranks
  designs as D does) and E (-sqrt(lambda_min)). A node fixes the chosen candidates F and leaves k
  more to choose among the remaining R; every completion is a feasible point of the relaxation
  ``w_F = 1, 0 <= w_R <= 1, sum(w_R) = k``, and for any such w with subgradient g (``g_c = d phi /
  d w_c``) convexity gives the certified bound (as in :mod:`robocal.planning.bound`)::

      phi(w') >= phi(w) - g_R . w_R + (sum of the k smallest g_c over R)

  A few Frank-Wolfe steps from uniform weights tighten it; nodes whose bound reaches the best
  design found are pruned. The condition number is not convex in w: it has no bound and is
  proven only by exhaustive enumeration. Branch and bound stops after ``BRANCH_MAX_NODES``
  bounded nodes or ``BRANCH_MAX_SUBSETS`` enumerated completions (counts, not seconds: the same
  inputs give the same design on any machine); the design is then not proven
  (``ExactResult.proven`` False).

Which criteria get proofs: every one by exhaustive enumeration; test-pose, test-pose-mean, A,
D, O1 and E also by branch and bound (:data:`BOUNDED_CRITERIA`).

Both report their counts to the progress bar (:func:`robocal.progress.tick`): the subsets
enumerated of C(N, m) after each batch; the nodes bounded of ``BRANCH_MAX_NODES`` and the
completions enumerated of ``BRANCH_MAX_SUBSETS``.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..criteria.a_optimality import AOptimality
from ..criteria.base import Criterion, batched_identified, cholesky_or_none
from ..criteria.d_optimality import DOptimality
from ..criteria.e_optimality import EOptimality
from ..criteria.test_pose import TestPose, test_pose_eta
from ..criteria.test_pose_mean import TestPoseMean
from ..progress import tick

EXHAUSTIVE_MAX_SUBSETS = 50_000
"""Pools with at most this many m-subsets are enumerated: 2-6 s for a 6-axis arm with 3
reflectors (p = 33, 43 758 subsets, 2 cores under load). The branch and bound is no faster on
such pools: with m near the identifiability minimum the relaxation is far below every design
(D: log det 17 apart at a 7-of-18 node) and prunes little."""

BRANCH_MAX_NODES = 5_000
"""Branch and bound gives up (unproven) after this many bounded nodes..."""

BRANCH_MAX_SUBSETS = 100_000
"""...or after enumerating this many completions in its subtrees."""

BRANCH_SECONDS_PER_NODE = 3e-3
"""Time of one node bound at p = 33, s (a few Frank-Wolfe steps: 1-2.4 ms measured with one
BLAS thread under load)."""

BRANCH_MAX_POOL = 64
"""Branch and bound is tried on pools of at most this many candidates."""

SUBTREE_ENUMERATION = 512
"""Branch and bound enumerates a node's completions in one batch when there are at most this many."""

BATCH = 1024
"""Designs evaluated per batched eigendecomposition."""

FRANK_WOLFE_STEPS = 4
"""Frank-Wolfe steps per node bound."""

PRUNE_RTOL = 1e-9
"""A node is pruned when its bound is within this fraction of the best value found."""

BOUNDED_CRITERIA = ("test-pose", "test-pose-mean", "A", "D", "O1", "E")
"""Criteria with a branch-and-bound certificate (every criterion is proven by enumeration)."""


@dataclass(frozen=True)
class ExactResult:
    """Outcome of an exact search.

    Attributes:
        design: chosen candidate indices, increasing.
        value: the criterion's value there (inf when no subset identifies every parameter).
        proven: True when no m-subset of the pool has a lower value.
        method: ``"exhaustive"`` or ``"branch-and-bound"``.
        subsets: C(N, m). nodes: subsets completed (exhaustive) or nodes bounded (B&B).
    """

    design: tuple[int, ...]
    value: float
    proven: bool
    method: str
    subsets: int
    nodes: int

    @property
    def note(self) -> str:
        """For people: what was proven."""
        if self.proven:
            how = (f"all {self.subsets} subsets enumerated" if self.method == "exhaustive"
                   else f"branch and bound over {self.subsets} subsets, {self.nodes} nodes")
            return f"optimal over the pool (proven: {how})"
        return (f"not proven optimal: branch and bound stopped after {self.nodes} nodes of "
                f"{self.subsets} subsets")


def subset_count(pool_size: int, m: int) -> int:
    """Number of m-subsets of a pool of ``pool_size`` candidates."""
    return math.comb(int(pool_size), int(m))


def has_bound(criterion: Criterion) -> bool:
    """True when branch and bound can certify ``criterion`` (its value is convex in w)."""
    return isinstance(criterion, (TestPose, TestPoseMean, AOptimality, DOptimality, EOptimality))


def _information(rows: np.ndarray, idx) -> np.ndarray:
    flat = rows[list(idx)].reshape(-1, rows.shape[-1])
    return flat.T @ flat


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


def _better(value: float, best: float) -> bool:
    return value < best and (np.isfinite(value) or not np.isfinite(best))


def _subset_informations(flat: np.ndarray, p: int, subsets: np.ndarray,
                         M0: np.ndarray | None = None) -> np.ndarray:
    """``M0 + sum of the candidates' information matrices`` (k, p, p) for each row of
    ``subsets`` (k, j) of candidate indices, from ``flat`` (N, p * p): one GEMM for them all."""
    indicator = np.zeros((len(subsets), len(flat)))
    np.put_along_axis(indicator, subsets, 1.0, axis=1)
    Ms = (indicator @ flat).reshape(-1, p, p)
    return Ms if M0 is None else M0[None] + Ms


def _identified_values(criteria, Ms: np.ndarray) -> np.ndarray:
    """Values (len(criteria), k) of each criterion at each of ``Ms`` (k, p, p), inf where a
    design does not identify every parameter: one batched eigendecomposition serves them all
    (the identifiability check and the criteria's batched values)."""
    out = np.full((len(criteria), len(Ms)), np.inf)
    ok, w = batched_identified(Ms)
    if np.any(ok):
        for k, criterion in enumerate(criteria):
            out[k, ok] = criterion._values(Ms[ok], w[ok])
    return out


def _batch_values(criterion: Criterion, info: np.ndarray, M0: np.ndarray, subsets: np.ndarray
                  ) -> np.ndarray:
    """Values of ``M0 + sum of info[c]`` for each row of ``subsets`` (k, j) of candidate indices,
    in chunks of ``BATCH`` (:func:`_subset_informations`, :func:`_identified_values`); inf where a
    design does not identify every parameter."""
    out = np.full(len(subsets), np.inf)
    N, p = len(info), len(M0)
    flat = info.reshape(N, p * p)
    for a in range(0, len(subsets), BATCH):
        Ms = _subset_informations(flat, p, subsets[a : a + BATCH], M0)
        out[a : a + BATCH] = _identified_values((criterion,), Ms)[0]
    return out


def _combinations(items, k: int) -> np.ndarray:
    return np.array(list(itertools.combinations(items, k)), dtype=np.intp).reshape(-1, k)


def exhaustive_search(rows: np.ndarray, criterion: Criterion, m: int) -> ExactResult:
    """The best m-subset by enumeration of every one, evaluated in batches
    (:func:`_batch_values`; per-subset rank-r updates cost more in call overhead than they save
    at these sizes)."""
    return exhaustive_searches(rows, (criterion,), m)[0]


RIDGE_RTOL = 1e-12
"""Ridge of the enumeration's lower bounds, relative to trace(M) / p (:func:`_ridged_values`)."""


def _monotone(criterion: Criterion) -> bool:
    """True when the value falls as M grows in the Loewner order and is cheap without
    eigenvalues (the enumeration's fast path, :func:`_ridged_values`). A also falls, but its
    trace of the inverse costs more than the eigenvalues it is computed from otherwise."""
    return isinstance(criterion, (TestPose, TestPoseMean, DOptimality))


def _ridged_values(criterion: Criterion, Ms: np.ndarray) -> np.ndarray:
    """Values of ``Ms + delta I`` (delta = RIDGE_RTOL trace(M) / p > 0 per matrix) for a
    :func:`_monotone` criterion: as ``M + delta I`` is above M in the Loewner order, each is a
    lower bound of the criterion's value at M (inf when M does not identify), computed without
    an eigendecomposition (LU factorisations only); -inf where the arithmetic fails."""
    p = Ms.shape[-1]
    delta = RIDGE_RTOL * np.maximum(np.trace(Ms, axis1=1, axis2=2), 1e-300) / p
    R = Ms + delta[:, None, None] * np.eye(p)
    try:
        if isinstance(criterion, DOptimality):  # -log det (O1 ranks as D)
            sign, logdet = np.linalg.slogdet(R)
            out = np.where(sign > 0, -logdet, -np.inf)
        else:  # test-pose, test-pose-mean: solves with the test rows only
            out = np.asarray(criterion._values(R, None), dtype=float)
    except np.linalg.LinAlgError:
        return np.full(len(Ms), -np.inf)
    return np.where(np.isnan(out), -np.inf, out)


def _certified_best(criterion: Criterion, Ms: np.ndarray, best: float) -> tuple[float, int]:
    """The lowest exact value among ``Ms`` (k, p, p) if below ``best``, for a :func:`_monotone`
    criterion: the designs in increasing order of their lower bound (:func:`_ridged_values`)
    get the exact value (:meth:`Criterion.value`, identifiability test included) until the bound
    reaches the best value found. Returns (value, index), or (best, -1) when none is below."""
    lower = _ridged_values(criterion, Ms)
    if not np.isfinite(best):  # none found yet: skip the unidentified at once
        lower[~batched_identified(Ms)[0]] = np.inf
    found = -1
    for j in np.argsort(lower, kind="stable"):
        if not lower[j] < best:
            break
        v = criterion.value(Ms[j])
        if _better(v, best):
            best, found = v, int(j)
    return best, found


def exhaustive_searches(rows: np.ndarray, criteria, m: int) -> list[ExactResult]:
    """:func:`exhaustive_search` for each of ``criteria`` in one enumeration (the batched
    information matrices, and their eigenvalues where needed, are shared).

    Criteria that fall as M grows (test-pose, test-pose-mean, D, O1: :func:`_monotone`) are
    enumerated by certified lower bounds: every design's value at ``M + delta I``
    (:func:`_ridged_values`, LU factorisations, no eigendecomposition), then in each batch the
    designs in increasing order of that bound get the exact value (:meth:`Criterion.value`: the
    identifiability test included) until the bound reaches the best exact value found; no design
    left out can be better. A, E and the condition number use one batched eigendecomposition."""
    N, _, p = rows.shape
    info = np.einsum("crp,crq->cpq", rows, rows)
    flat = info.reshape(N, p * p)
    best_value = np.full(len(criteria), np.inf)
    best_design = [tuple(range(m))] * len(criteria)
    fast = [_monotone(c) for c in criteria]
    slow = [k for k, f in enumerate(fast) if not f]
    it = itertools.combinations(range(N), m)
    count, done = subset_count(N, m), 0
    while True:
        chunk = np.array(list(itertools.islice(it, BATCH)), dtype=np.intp)
        if len(chunk) == 0:
            break
        done += len(chunk)
        Ms = _subset_informations(flat, p, chunk)
        for k, criterion in enumerate(criteria):
            if fast[k]:
                best_value[k], j = _certified_best(criterion, Ms, best_value[k])
                if j >= 0:
                    best_design[k] = tuple(int(x) for x in chunk[j])
        if slow:
            values = _identified_values([criteria[k] for k in slow], Ms)
            for k, vals in zip(slow, values):
                c = int(np.argmin(vals))
                if _better(float(vals[c]), best_value[k]):
                    best_value[k], best_design[k] = float(vals[c]), tuple(int(x) for x in chunk[c])
        tick("subset", done, count)
    return [ExactResult(d, float(crit.value(_information(rows, d))), True, "exhaustive", count,
                        count) for crit, d in zip(criteria, best_design)]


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


def exact_search(rows: np.ndarray, criterion: Criterion, m: int, incumbent=None,
                 order=None) -> ExactResult | None:
    """The proven best design when the pool is small enough, else None.

    Exhaustive when ``C(N, m) <= EXHAUSTIVE_MAX_SUBSETS``; branch and bound when the criterion
    has a bound and N <= ``BRANCH_MAX_POOL`` (the result may then be unproven if it stops).
    """
    N = len(rows)
    if m > N:
        return None
    if subset_count(N, m) <= EXHAUSTIVE_MAX_SUBSETS:
        return exhaustive_search(rows, criterion, m)
    if has_bound(criterion) and N <= BRANCH_MAX_POOL:
        return branch_and_bound(rows, criterion, m, incumbent, order=order)
    return None


SMALL_POOL = 64
"""Pools up to this size get more exchange starts (:func:`small_pool_starts`)."""

SMALL_POOL_STARTS = 24
"""Exchange starts at least, on a small pool."""

SMALL_POOL_MAX_STARTS = 48
"""Exchange starts at most, on a small pool."""

SMALL_POOL_START_BUDGET = 15_360
"""Exchange starts on a small pool: this many (candidates x experiments) units in all, between
SMALL_POOL_STARTS and SMALL_POOL_MAX_STARTS (48 starts up to N m = 320, e.g. 32 candidates and
m = 10; 24 from N m = 640). A start's cost grows with N m. On the 6-axis batteries of
``scripts/bench_exact.py`` (182 cases of 16-23 candidates) the exchange found the exhaustive
optimum in 170 cases from 24 starts, 179 from 48 and 180 from 96 (at twice the time of 48)."""


def start_random_first(pool_size: int, m: int) -> int:
    """Random candidates an exchange start begins with (the rest is greedy D-optimal): the
    whole design on small pools, where greedy completions of different random seeds end in the
    same local optimum (a battery of random 16-40 candidate problems: 28 of 35 optima found from
    12 greedy starts, 34 from 12 random ones); a third of it on large pools."""
    return m if pool_size <= SMALL_POOL else max(1, m // 3)


def small_pool_starts(pool_size: int, starts: int, m: int, exact: bool = False) -> int:
    """Exchange starts for a pool of ``pool_size`` candidates and m experiments: more on small
    pools, where a start costs little and the exchange alone often stops at a local optimum
    (:data:`SMALL_POOL_START_BUDGET`); ``starts`` (the user's) on large pools or when more.
    With ``exact`` (the planner's exact search runs) on a pool it enumerates, the enumeration
    decides the design: SMALL_POOL_STARTS."""
    if pool_size > SMALL_POOL:
        return starts
    if exact and subset_count(pool_size, m) <= EXHAUSTIVE_MAX_SUBSETS:
        return max(starts, SMALL_POOL_STARTS)
    budgeted = SMALL_POOL_START_BUDGET // max(1, pool_size * int(m))
    return max(starts, min(SMALL_POOL_MAX_STARTS, max(SMALL_POOL_STARTS, budgeted)))


ENUMERATION_SECONDS_PER_SUBSET = (2e-5, 1.4e-4)
"""Enumeration time per subset, s: a fixed part and one that grows with p^3 (given at p = 33:
43 758 subsets of a 6-axis arm with 3 reflectors took 1.7 s for D, 3.2 s for test-pose and
5.9 s for E on 2 cores under load)."""


def exact_seconds(pool_size: int, m: int, parameters: int, criterion: Criterion) -> float:
    """Estimated seconds of the planner's exact search (:func:`exact_search`): enumeration time
    for the pools it enumerates, the branch and bound's at its node and completion limits where
    it runs, else 0."""
    if m > pool_size:
        return 0.0
    count = subset_count(pool_size, m)
    fixed, cubic = ENUMERATION_SECONDS_PER_SUBSET
    scale = (parameters / 33) ** 3
    if count <= EXHAUSTIVE_MAX_SUBSETS:
        return count * (fixed + cubic * scale)
    if has_bound(criterion) and pool_size <= BRANCH_MAX_POOL:
        return (BRANCH_MAX_SUBSETS * (fixed + cubic * scale)
                + BRANCH_MAX_NODES * BRANCH_SECONDS_PER_NODE * scale)
    return 0.0


def prove_on_pool(rows: np.ndarray, criterion: Criterion, m: int, best, bound=None):
    """The planner's step: the exact search from the exchange's ``best``
    (:class:`~robocal.planning.exchange.ExchangeResult`), branching first on the candidates the
    relaxation ``bound`` weighs most. Returns (the better of the two as an ExchangeResult, the
    :class:`ExactResult` or None when the pool is too large)."""
    from .exchange import ExchangeResult

    order = None
    if bound is not None:
        order = np.argsort(-np.asarray(bound.weights), kind="stable")
    result = exact_search(rows, criterion, m, incumbent=best.design, order=order)
    if result is None:
        return best, None
    if _better(result.value, best.value):
        best = ExchangeResult(result.design, result.value, best.sweeps, best.evaluations)
    return best, result


__all__ = ["BOUNDED_CRITERIA", "BRANCH_MAX_NODES", "BRANCH_MAX_SUBSETS", "EXHAUSTIVE_MAX_SUBSETS",
           "ExactResult", "branch_and_bound", "exact_search", "exact_seconds", "exhaustive_search",
           "exhaustive_searches", "has_bound", "node_bound", "prove_on_pool", "small_pool_starts",
           "start_random_first", "subset_count"]
