"""Provably best designs on small candidate pools: exhaustive enumeration or branch and bound.

The exact problem chooses m distinct candidates of a pool of N (``C(N, m)`` subsets,
:func:`subset_count`) minimising a criterion's value (:meth:`robocal.criteria.Criterion.value`,
inf for designs that do not identify every parameter: reciprocal condition number of M~ below
``RCOND_MIN``, not merely a successful Cholesky factorisation). This module is the planner's
entry point (:func:`exact_search`, :func:`prove_on_pool`) and holds the small-pool policy; the
searches live in two modules, whose functions, result and constants are importable from here:

* **Exhaustive** (``C(N, m) <= EXHAUSTIVE_MAX_SUBSETS``, :mod:`robocal.planning.enumeration`):
  every subset, evaluated in batches. Criteria that fall as M~ grows (test-pose,
  test-pose-mean, D, O1) get a certified lower bound of every subset from ``M~_S + delta I``
  and the exact value only where that bound beats the best found; A, E and the condition number
  use one batched eigendecomposition. Proves the optimum for every criterion.
* **Branch and bound** otherwise, on pools of at most ``BRANCH_MAX_POOL`` candidates, for the
  criteria whose value is a convex function of the relaxed weights
  (:mod:`robocal.planning.branch_bound`, which derives the node bound): nodes whose certified
  bound reaches the best design found are pruned. The condition number is not convex in w: it
  has no bound and is proven only by exhaustive enumeration. Branch and bound stops after
  ``BRANCH_MAX_NODES`` bounded nodes or ``BRANCH_MAX_SUBSETS`` enumerated completions (counts,
  not seconds: the same inputs give the same design on any machine); the design is then not
  proven (``ExactResult.proven`` False).

Which criteria get proofs: every one by exhaustive enumeration; test-pose, test-pose-mean, A,
D, O1 and E also by branch and bound (:data:`BOUNDED_CRITERIA`, :func:`has_bound`).

Small pools also get more exchange starts, begun from random designs
(:func:`small_pool_starts`, :func:`start_random_first`), and :func:`exact_seconds` estimates
the exact search's time for the budget (:mod:`robocal.planning.budget`).

Both searches report their counts to the progress bar (:func:`robocal.progress.tick`): the
subsets enumerated of C(N, m) after each batch; the nodes bounded of ``BRANCH_MAX_NODES`` and
the completions enumerated of ``BRANCH_MAX_SUBSETS``.
"""

from __future__ import annotations

import numpy as np

from ..criteria.a_optimality import AOptimality
from ..criteria.base import Criterion
from ..criteria.d_optimality import DOptimality
from ..criteria.e_optimality import EOptimality
from ..criteria.test_pose import TestPose
from ..criteria.test_pose_mean import TestPoseMean
from .branch_bound import BRANCH_MAX_NODES, BRANCH_MAX_SUBSETS, branch_and_bound, node_bound
from .branch_bound import FRANK_WOLFE_STEPS as FRANK_WOLFE_STEPS
from .branch_bound import PRUNE_RTOL as PRUNE_RTOL
from .branch_bound import SUBTREE_ENUMERATION as SUBTREE_ENUMERATION
from .enumeration import BATCH as BATCH
from .enumeration import RIDGE_RTOL as RIDGE_RTOL
from .enumeration import (
    ExactResult,
    _better,
    exhaustive_search,
    exhaustive_searches,
    subset_count,
)
from .enumeration import _combinations as _combinations
from .enumeration import _monotone as _monotone
from .enumeration import _ridged_values as _ridged_values

EXHAUSTIVE_MAX_SUBSETS = 50_000
"""Pools with at most this many m-subsets are enumerated: 2-6 s for a 6-axis arm with 3
reflectors (p = 33, 43 758 subsets, 2 cores under load). The branch and bound is no faster on
such pools: with m near the identifiability minimum the relaxation is far below every design
(D: log det 17 apart at a 7-of-18 node) and prunes little."""

BRANCH_SECONDS_PER_NODE = 3e-3
"""Time of one node bound at p = 33, s (a few Frank-Wolfe steps: 1-2.4 ms measured with one
BLAS thread under load)."""

BRANCH_MAX_POOL = 64
"""Branch and bound is tried on pools of at most this many candidates."""

BOUNDED_CRITERIA = ("test-pose", "test-pose-mean", "A", "D", "O1", "E")
"""Criteria with a branch-and-bound certificate (every criterion is proven by enumeration)."""


def has_bound(criterion: Criterion) -> bool:
    """True when branch and bound can certify ``criterion`` (its value is convex in w)."""
    return isinstance(criterion, (TestPose, TestPoseMean, AOptimality, DOptimality, EOptimality))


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
