"""Exhaustive enumeration of a small pool's m-subsets: the proven best design for every criterion.

Every m-subset of the pool's N candidates (``C(N, m)`` subsets, :func:`subset_count`) is
evaluated, in batches of ``BATCH`` (``M~_S = sum_c B~_c^T B~_c`` from the candidates'
precomputed rank-r terms, one GEMM per batch: :func:`_subset_informations`). A design that does
not identify every parameter has the value inf (:meth:`robocal.criteria.Criterion.value`:
reciprocal condition number of M~ below ``RCOND_MIN``, not merely a successful Cholesky
factorisation). Criteria that fall as M~ grows (test-pose, test-pose-mean, D, O1:
:func:`_monotone`) get a certified lower bound of every subset from ``M~_S + delta I``
(:func:`_ridged_values`, LU factorisations only) and the exact value, identifiability test
included, only where that bound beats the best found (:func:`_certified_best`): no design left
out can be better. A, E and the condition number use one batched eigendecomposition
(:func:`_identified_values`). Proves the optimum for every criterion (:class:`ExactResult`,
``proven`` True); the same inputs give the same design.

The branch and bound (:mod:`robocal.planning.branch_bound`) enumerates its small subtrees with
the same batch helpers; :mod:`robocal.planning.exact` chooses between the two.

Reports its count to the progress bar (:func:`robocal.progress.tick`): the subsets enumerated
of C(N, m) after each batch.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..criteria.base import Criterion, batched_identified
from ..criteria.d_optimality import DOptimality
from ..criteria.test_pose import TestPose
from ..criteria.test_pose_mean import TestPoseMean
from ..progress import tick

BATCH = 1024
"""Designs evaluated per batched eigendecomposition."""

RIDGE_RTOL = 1e-12
"""Ridge of the enumeration's lower bounds, relative to trace(M) / p (:func:`_ridged_values`)."""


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


def _information(rows: np.ndarray, idx) -> np.ndarray:
    flat = rows[list(idx)].reshape(-1, rows.shape[-1])
    return flat.T @ flat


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


__all__ = ["BATCH", "ExactResult", "RIDGE_RTOL", "exhaustive_search", "exhaustive_searches",
           "subset_count"]
