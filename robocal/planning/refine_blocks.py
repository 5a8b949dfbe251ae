"""Block-coordinate refinement for large designs: one experiment at a time, the others fixed.

The joint SLSQP of :func:`robocal.planning.refine.refine` works on all m nv variables at once and
its dense subproblem costs O((m nv)^3) per iteration (35 s at m = 100 for a 6-axis arm with
forces). Above ``JOINT_VARIABLES`` variables the refinement moves one experiment i at a time:
the other experiments enter only through their information ``M_o = sum_{k != i} B_k^T B_k``
(exact, updated by adding and removing one block of rows), written as ``ceil(p / r)`` pseudo
experiments of r rows (the rows of the Cholesky factor of M_o, zero-padded), so that each
subproblem is the criterion's own (epigraph or gradient) program on 1 + p / r experiments with
only experiment i's variables: O(nv^3 + s p^2) per iteration, linear in m per pass. A move is
kept only if the exact criterion value goes down and the experiment keeps every constraint.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
import scipy.optimize

from ..progress import tick

JOINT_VARIABLES = 400
"""Designs with more variables (m nv) than this are refined block by block."""

PASSES = 2
"""Passes over the experiments at most (a pass that gains less than ``PASS_RTOL`` ends it)."""

PASS_RTOL = 1e-4

BLOCK_ITERATIONS = 15
"""SLSQP iterations per experiment."""


def _last_columns(constraint, nv: int):
    """An epigraph constraint's Jacobian in the last experiment's variables only."""

    def fun(B, dB):
        h, J = constraint(B, dB)
        return h, J[:, -nv:]

    return fun


def _minimise_smooth(blk, criterion, x0, bounds, cons, max_iterations: int):
    """SLSQP on the criterion's gradient in the last experiment's rows."""

    def fun(x):
        B, dB = blk.rows_and_derivatives(x)
        val, gB = criterion.value_and_gradient(B)
        if not np.isfinite(val):
            return 1e300, np.zeros_like(x)
        return val, np.einsum("rp,vrp->v", gB[-1], dB[-1])

    constraints = [{"type": "ineq", "fun": c, "jac": cj} for c, cj in cons]
    return scipy.optimize.minimize(fun, x0, jac=True, method="SLSQP", bounds=bounds,
                                   constraints=constraints,
                                   options={"maxiter": max_iterations, "ftol": 1e-12})


class _Block:
    """Rows and derivatives of one experiment after the pseudo experiments of M_o (same
    interface as :class:`robocal.planning.refine._Design` for the minimisers)."""

    def __init__(self, single, pseudo: np.ndarray):
        self.single, self.pseudo = single, pseudo  # pseudo: (k, r, p)

    def rows_and_derivatives(self, x):
        """Rows (k + 1, r, p) and the derivatives of the last (experiment i's) in its variables,
        (1, nv, r, p): the criteria's epigraph constraints then derive that experiment only."""
        B, dB = self.single.rows_and_derivatives(x)
        return np.concatenate([self.pseudo, B]), dB


def _pseudo(M_o: np.ndarray, r: int):
    """Rows R (k, r, p) with sum R_k^T R_k = M_o, or None when M_o is not positive definite."""
    try:
        U = scipy.linalg.cholesky(M_o, lower=False)  # M_o = U^T U
    except np.linalg.LinAlgError:
        return None
    p = len(M_o)
    k = -(-p // r)
    padded = np.zeros((k * r, p))
    padded[:p] = U
    return padded.reshape(k, r, p)


def refine_blocks(d, criterion, x0, lo, hi, cons_single, exact, minimise_epigraph,
                  constraint_ok):
    """Block-coordinate refinement of the variables x0 (m nv); returns (x, iterations).

    ``d``: the full design's evaluator; ``cons_single``: the SLSQP constraint blocks of one
    experiment; ``exact(x)``: the exact criterion value of a full x; ``constraint_ok(q_i)``.
    Each experiment is reported to the planner's progress (:func:`robocal.progress.tick`)
    against the ``PASSES`` m experiments of every pass (a cap: a pass that gains little ends it).
    """
    from .refine import _Design

    m, nv = d.m, d.nv
    single = _Design(d.model, d.row_sigma, 1, d.F)
    X = x0.reshape(m, nv).copy()
    B = d.rows(*d.split(X.ravel()))  # (m, r, p)
    r = B.shape[1]
    M = np.einsum("mrp,mrq->pq", B, B)
    value = exact(X.ravel())
    bounds = list(zip(lo, hi))
    iterations = 0
    for npass in range(PASSES):
        start = value
        for i in range(m):
            tick("experiment", npass * m + i + 1, PASSES * m, upper=True,
                 within=f"pass {npass + 1}")
            M_o = M - B[i].T @ B[i]
            pseudo = _pseudo(M_o, r)
            if pseudo is None:
                continue
            blk = _Block(single, pseudo)
            Bb = np.concatenate([pseudo, B[i][None]])
            epi = criterion.epigraph(Bb)
            xi0 = X[i].copy()
            if epi is None:
                res = _minimise_smooth(blk, criterion, xi0, bounds, cons_single,
                                       BLOCK_ITERATIONS)
                xi = res.x
            else:
                epi = dataclasses.replace(epi, constraint=_last_columns(epi.constraint, nv))
                res = minimise_epigraph(blk, epi, xi0, bounds, cons_single, BLOCK_ITERATIONS)
                xi = res.x[len(epi.start):]
            iterations += int(res.nit)
            xi = np.clip(xi, lo, hi)
            if single.nf:
                u = xi[single.n:]
                xi[single.n:] = u / max(np.linalg.norm(u), 1.0)
            Bi = single.rows(*single.split(xi))[0]
            Mi = M_o + Bi.T @ Bi
            vi = criterion.value(Mi)
            if np.isfinite(vi) and vi < value and constraint_ok(xi[: single.n]):
                X[i], B[i], M, value = xi, Bi, Mi, vi
        if start - value <= PASS_RTOL * abs(start):
            break
    return X.ravel(), iterations
