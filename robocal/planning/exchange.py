"""Exact m-experiment design by exchange (Fedorov / Cook-Nachtsheim).

A sweep visits every experiment of the design in turn, removes it, and puts back the candidate
that gives the best objective (possibly the same one): each visit evaluates the whole pool with
rank-r updates (:meth:`robocal.criteria.Criterion.additions`). Sweeps repeat until none improves the design.
Designs hold distinct candidates (the relaxation behind the lower bound has weights <= 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..criteria.base import CHUNK, Criterion
from ..criteria.d_optimality import DOptimality
from ..progress import tick
from . import screening
from .parallel import map_blocks

IMPROVEMENT_RTOL = 1e-7
"""An exchange must lower the objective by this fraction to be made."""


@dataclass(frozen=True)
class ExchangeResult:
    design: tuple[int, ...]
    value: float
    sweeps: int
    evaluations: int


def information(rows: np.ndarray, design) -> np.ndarray:
    flat = rows[list(design)].reshape(-1, rows.shape[-1])
    return flat.T @ flat


RIDGE_RTOL = 1e-10
"""Ridge of the D-optimal gains used to build and repair designs, relative to trace(M) / p."""


def mean_row_information(rows: np.ndarray) -> float:
    """mean_c trace(B_c^T B_c) of the pool (the ridge's floor in :func:`ridge_gains`)."""
    return float(np.mean(np.einsum("crp,crp->c", rows, rows)))


def ridge_gains(M: np.ndarray, rows: np.ndarray, row_information: float | None = None
                ) -> np.ndarray:
    """log det(M + eps I + B_c^T B_c) - log det(M + eps I) for every candidate, with a tiny ridge
    eps: a candidate that adds a direction M lacks gains about log(information / eps), more than
    any gain along directions M already has, so rank-deficient designs fill up first.
    ``row_information``: :func:`mean_row_information` of ``rows`` if the caller has it."""
    p = M.shape[0]
    if row_information is None:
        row_information = mean_row_information(rows)
    eps = RIDGE_RTOL * max(float(np.trace(M)), row_information, 1e-300) / p
    cf = scipy.linalg.cho_factor(M + eps * np.eye(p), lower=True)
    out = np.empty(len(rows))
    for a in range(0, len(rows), CHUNK):
        chunk = rows[a : a + CHUNK]
        Y = scipy.linalg.solve_triangular(cf[0], chunk.reshape(-1, p).T, lower=True)
        Y = Y.T.reshape(len(chunk), chunk.shape[1], p)
        S = np.eye(chunk.shape[1])[None] + Y @ Y.transpose(0, 2, 1)
        out[a : a + CHUNK] = np.linalg.slogdet(S)[1]
    return out


def greedy_start(rows: np.ndarray, m: int, rng: np.random.Generator, random_first: int = 1,
                 seed_design=()) -> list[int]:
    """A nonsingular start: ``random_first`` random candidates (or ``seed_design``), then greedy
    D-optimal additions on a lightly regularised information matrix, repaired if singular."""
    N, _, p = rows.shape
    design = list(dict.fromkeys(int(c) for c in seed_design))[:m]
    if not design:
        design = [int(c) for c in rng.choice(N, size=min(random_first, m, N), replace=False)]
    M = information(rows, design)
    row_information = mean_row_information(rows) if len(design) < m else None
    while len(design) < m:
        vals = -ridge_gains(M, rows, row_information)
        vals[design] = np.inf
        c = int(np.argmin(vals))
        design.append(c)
        M = M + rows[c].T @ rows[c]
    return repair(rows, design)  # a given seed design (rounded relaxation) may be singular


def repair(rows: np.ndarray, design) -> list[int]:
    """Make a design identify every parameter: D-optimal exchanges on a ridge-regularised
    information matrix (which rank-deficient designs still order) until it is nonsingular."""
    design = [int(c) for c in design]
    d_obj = DOptimality()
    row_information = None
    for _ in range(3):
        M = information(rows, design)
        if np.isfinite(d_obj.value(M)):
            break
        for pos in range(len(design)):
            i = design[pos]
            M_minus = M - rows[i].T @ rows[i]
            if row_information is None:
                row_information = mean_row_information(rows)
            vals = -ridge_gains(M_minus, rows, row_information)
            vals[design[:pos] + design[pos + 1 :]] = np.inf
            c = int(np.argmin(vals))
            design[pos] = c
            M = M_minus + rows[c].T @ rows[c]
    return design


def _candidatewise(criterion: Criterion) -> bool:
    """Whether the criterion's additions value each candidate by itself (the base class's
    chunked rank-r updates), so that blocks of the pool may be evaluated separately."""
    from ..criteria.test_pose import TestRowsCriterion

    return type(criterion).additions in (Criterion.additions, TestRowsCriterion.additions)


def _additions(criterion: Criterion, M: np.ndarray, rows: np.ndarray, naive: bool,
               workers: int) -> np.ndarray:
    """``criterion.additions`` over the pool; with ``workers > 1`` on threads over its fixed
    chunks of ``CHUNK`` candidates (the same values: each chunk is computed as in one call)."""
    if workers > 1 and not naive and len(rows) > CHUNK and _candidatewise(criterion):
        return map_blocks(lambda a, b: criterion.additions(M, rows[a:b]), len(rows), CHUNK,
                          workers)
    return criterion.additions(M, rows, naive=naive)


def exchange(rows: np.ndarray, criterion: Criterion, start, max_sweeps: int = 50,
             should_stop=lambda: False, naive: bool = False, screen: bool = True,
             workers: int = 1) -> ExchangeResult:
    """Improve ``start`` (m candidate indices) for ``criterion`` (bound to the test rows if it
    needs them) by exchange sweeps until no exchange helps.

    A start that does not identify every parameter is repaired first (:func:`repair`).
    ``naive=True`` evaluates candidates by recomputing each inverse (for benchmarks and tests).
    ``screen`` (default) uses the criterion's exact screening where it has one
    (:mod:`robocal.planning.screening`: same design, few candidates evaluated); ``screen=False``
    evaluates every candidate at every position (the reference it is benchmarked against).
    ``workers``: threads over candidate blocks, screened or not (same design for any number).
    Each position visited is reported to the planner's progress (:func:`robocal.progress.tick`,
    rate-limited): position j of m in sweep s.
    """
    design = [int(c) for c in start]
    M = information(rows, design)
    value = criterion.value(M)
    if not np.isfinite(value):
        design = repair(rows, design)
        M = information(rows, design)
        value = criterion.value(M)
    scr = None if naive or not screen else criterion.screen(rows, workers)
    if scr is not None and np.isfinite(value):
        scr.refresh(M)
    sweeps = evaluations = 0
    improved = True
    while improved and sweeps < max_sweeps and not should_stop():
        improved = False
        sweeps += 1
        for pos in range(len(design)):
            i = design[pos]
            M_minus = M - rows[i].T @ rows[i]
            evaluations += len(rows)
            others = design[:pos] + design[pos + 1 :]
            if scr is not None and np.isfinite(value):
                threshold = value - IMPROVEMENT_RTOL * abs(value)
                c, best = screening.best_swap(criterion, rows, M_minus,
                                              scr.lower_bounds(i, value), threshold, others)
                better = c >= 0 and best < threshold
            else:
                vals = _additions(criterion, M_minus, rows, naive, workers)
                vals[others] = np.inf
                c = int(np.argmin(vals))
                better = (np.isfinite(vals[c]) and not np.isfinite(value)) or (
                    vals[c] < value - IMPROVEMENT_RTOL * abs(value))
            if c != i and better:
                design[pos] = c
                M = M_minus + rows[c].T @ rows[c]
                value = criterion.value(M)  # exact, not the updated estimate
                improved = True
                if scr is not None and np.isfinite(value):
                    scr.refresh(M)
            tick("position", pos + 1, len(design), within=f"sweep {sweeps}")
            if should_stop():
                break
    return ExchangeResult(tuple(design), float(value), sweeps, evaluations)
