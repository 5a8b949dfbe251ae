"""Certified lower bound of the test-pose criterion over a candidate pool (used by
:meth:`robocal.criteria.TestPose.lower_bound`).

The exact problem chooses m distinct candidates. Its convex relaxation lets each candidate carry
a weight 0 <= w_c <= 1 with sum(w) = m, M(w) = sum_c w_c B~_c^T B~_c, and minimises
phi(w) = max_j trace(G_j M(w)^-1 G_j^T). Any exact design is feasible for it, so its optimum is a
lower bound of the exact optimum.

For test-pose weights lambda on the simplex, f_lambda(w) = sum_j lambda_j trace(G_j M(w)^-1 G_j^T)
<= phi(w) is convex in w, and its gradient is g_c = -||B~_c M^-1 C_lambda^1/2||^2 with
C_lambda = sum_j lambda_j G_j^T G_j. By convexity, for every feasible w' ::

    f_lambda(w') >= f_lambda(w) + g^T (w' - w) >= f_lambda(w) - g^T w + (sum of the m smallest g_c)

and f_lambda is homogeneous of degree -1 (g^T w = -f_lambda(w)), so every iterate (w, lambda)
certifies ``LB = 2 f_lambda(w) + sum of the m smallest g_c`` <= min_w phi(w) <= exact optimum. The
saddle point is approached by multiplicative weights on w (the classic multiplicative algorithm
for L-optimal designs, capped at 1) and exponentiated-gradient ascent on lambda, whose gradient
is f_j(w) (Danskin). The bound is valid at every iterate, converged or not.

The iterations work on the active set (the candidates whose weight the multiplicative update has
not driven to nothing). On large pools the certificate, which needs the m smallest g_c over the
whole pool, is screened (:class:`CertificateScreen`): certified upper bounds of every |g_c| from
a reference leave only a few candidates besides the active set to compute exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..criteria.test_pose import test_pose_eta
from ..progress import tick
from .parallel import aside, map_blocks


@dataclass(frozen=True)
class RelaxationBound:
    """Outcome of the relaxation.

    Attributes:
        lower_bound: certified lower bound of max_j eta_j over exact designs from the pool (m^2).
        relaxed_value: phi(w) of the best weights found (an upper bound of the relaxed optimum).
        weights: those weights, shape (N,).
        iterations: iterations run.
        test_pose_weights: the dual weights lambda of the best bound, shape (s,): how much each
            test pose limits the design.
    """

    lower_bound: float
    relaxed_value: float
    weights: np.ndarray
    iterations: int
    test_pose_weights: np.ndarray | None = None

    @property
    def relaxation_gap(self) -> float:
        return self.relaxed_value / self.lower_bound - 1 if self.lower_bound > 0 else float("inf")


PRUNE_EVERY = 10
"""Iterations between support reductions (the bound is certified on every candidate then)."""

PRUNE_RTOL = 1e-7
"""Weights below this fraction of the largest are set to zero at a support reduction."""

LARGE_POOL = 8192
PRUNE_RTOL_LARGE = 1e-4
"""The same for pools of more than ``LARGE_POOL`` candidates: the active set shrinks sooner
(measured at N = 20 000: 1.9x faster, the bound 4e-6 lower relative, the same tolerance met).
Any weights give a valid certificate; pruning only steers the iterates."""


def _cap_to_simplex(w: np.ndarray, m: float) -> np.ndarray:
    """The scaling ``min(1, a w)`` of w >= 0 whose sum is m (exact, by sorting)."""
    order = np.argsort(-w)
    ws = w[order]
    tail = np.concatenate([np.cumsum(ws[::-1])[::-1], [0.0]])  # tail[k] = sum of ws[k:]
    for k in range(int(m) + 1):  # k weights capped at 1
        if tail[k] <= 0:
            break
        a = (m - k) / tail[k]
        if a * ws[k] <= 1.0 + 1e-12 and (k == 0 or a * ws[k - 1] >= 1.0 - 1e-12):
            return np.minimum(1.0, a * w)
    return np.minimum(1.0, w * (m / max(w.sum(), 1e-300)))


GRADIENT_BLOCK = 8192
"""Candidates per block of the full gradient (memory: a block's products, not the pool's)."""


def full_gradient(rows: np.ndarray, PR: np.ndarray, workers: int = 1) -> np.ndarray:
    """``g_c = -||B~_c M^-1 R||^2`` for every candidate, in fixed blocks (threads with
    ``workers > 1``; the same numbers for any number of them)."""
    N, r, p = rows.shape

    def block(a, b):
        W = rows[a:b].reshape(-1, p) @ PR
        return -np.sum((W * W).reshape(b - a, -1), axis=1)

    return map_blocks(block, N, GRADIENT_BLOCK, workers)


ACTIVE_BLOCK = 1024
"""Candidates per block of the screened bound's products (a block's rows stay in L2). The
blocks fix the rounding: the BLAS's rounding of a candidate's row depends on the size of the
product it is in for many p (27, 33-36, 41-44, ... measured with OpenBLAS 0.3.30), so the
blocks are the same for any number of threads and the unscreened path keeps its one product."""


def quadratic_forms(flat: np.ndarray, A: np.ndarray, r: int, workers: int = 1) -> np.ndarray:
    """``q_c = trace(B_c A B_c^T)`` of candidates whose rows are stacked in ``flat`` (n r, p),
    by fixed blocks of ``ACTIVE_BLOCK`` (products formed in place: no pool-sized temporaries;
    threads with ``workers > 1``, the same numbers)."""

    def block(a, b):
        X = flat[a * r : b * r]
        W = X @ A
        W *= X
        return W.reshape(b - a, -1).sum(axis=1)

    return map_blocks(block, len(flat) // r, ACTIVE_BLOCK, workers)


def weighted_information(flat: np.ndarray, wa: np.ndarray, r: int,
                         workers: int = 1) -> np.ndarray:
    """``M(w) = sum_c w_c B_c^T B_c`` of stacked rows ``flat`` (n r, p) as ``X^T X`` with
    X = sqrt(w) B (a symmetric rank-k product: half the operations), by fixed blocks whose
    partial sums are added in block order (the same matrix for any ``workers``)."""
    p = flat.shape[1]
    sw = np.sqrt(np.repeat(wa, r))

    def block(a, b):
        X = flat[a * r : b * r] * sw[a * r : b * r, None]
        return (X.T @ X)[None]

    parts = map_blocks(block, len(wa), ACTIVE_BLOCK, workers)
    M = np.zeros((p, p))
    for part in parts:
        M += part
    return M


SCREEN_SCALES = (1.0, 1.02, 1.1, 1.5, 3.0)
"""Scales alpha of the certificate screen's bounds (see :class:`CertificateScreen`)."""

SCREEN_SLACK = 1e-9
"""Relative slack of the screen's test (rounding of the reference values and eigenvalues)."""

SCREEN_REFRESH = 0.125
"""A reference is recomputed over every candidate once this fraction is left unscreened."""


class CertificateScreen:
    """The certificate's m largest ``q_c = -g_c`` without the gradient of every candidate.

    With ``A = M^-1 C_lambda M^-1``, ``q_c = trace(B~_c A B~_c^T)``. A reference ``A0`` with
    every ``q_c(A0)`` is kept (computed over the whole pool); for any alpha,
    ``A - alpha A0 <= beta(alpha) I`` with ``beta = lambda_max(A - alpha A0)``, so ::

        q_c(A) <= alpha q_c(A0) + beta(alpha) ||B~_c||_F^2     for every candidate c,

    and the smallest of these over a few alpha is a certified upper bound of q_c. A candidate
    whose bound is below the m-th largest exact q of the active set cannot be one of the m
    largest: only the others are computed exactly (blocks of candidates on threads with
    ``workers > 1``). The selected m, hence the certificate, are those of the full gradient
    (up to rounding in the order of the m additions).
    """

    def __init__(self, rows: np.ndarray, workers: int = 1):
        self.rows, self.workers = rows, workers
        self.N, self.r, self.p = rows.shape
        self.norms = np.einsum("crp,crp->c", rows, rows)  # ||B~_c||_F^2
        self.A0 = self.q0 = None
        self.computed = 0  # candidates evaluated exactly (statistics)

    def _forms(self, A: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
        """q_c(A) of every candidate (or of ``idx``), in fixed blocks."""
        n = self.N if idx is None else len(idx)
        if n == 0:
            return np.zeros(0)

        def block(a, b):
            sub = self.rows[a:b] if idx is None else self.rows[idx[a:b]]
            return quadratic_forms(sub.reshape(-1, self.p), A, self.r)  # (within a block)

        self.computed += n
        return map_blocks(block, n, GRADIENT_BLOCK, self.workers)

    def reference(self, A: np.ndarray) -> np.ndarray:
        """q_c(A) of every candidate, kept as the new reference."""
        self.A0, self.q0 = A, self._forms(A)
        self.scale0 = float(np.abs(np.linalg.eigvalsh(A)).max())
        return self.q0

    def upper_bounds(self, A: np.ndarray) -> np.ndarray:
        """Certified upper bounds of every q_c(A), from the reference (N,); the slack covers
        the rounding of q_c(A0) and of the eigenvalues (about eps p ||A|| ||B~_c||^2)."""
        scale = float(np.abs(np.linalg.eigvalsh(A)).max())
        ub = np.full(self.N, np.inf)
        for alpha in SCREEN_SCALES:
            beta = (float(np.linalg.eigvalsh(A - alpha * self.A0)[-1])
                    + SCREEN_SLACK * (scale + alpha * self.scale0))
            ub = np.minimum(ub, alpha * (1 + SCREEN_SLACK) * self.q0 + beta * self.norms)
        return ub

    def largest_sum(self, A: np.ndarray, active: np.ndarray, q_active: np.ndarray,
                    m: int) -> float:
        """The sum of the m largest q_c(A) over the pool, from the exact ``q_active`` of the
        active candidates and of those the screen cannot rule out."""
        if len(active) >= m and self.A0 is not None:
            tau = float(np.partition(q_active, len(q_active) - m)[len(q_active) - m])
            inactive = np.ones(self.N, dtype=bool)
            inactive[active] = False
            idx = np.flatnonzero(inactive & (self.upper_bounds(A) >= tau * (1 - SCREEN_SLACK)))
            if len(idx) <= SCREEN_REFRESH * self.N:
                q = np.concatenate([q_active, self._forms(A, idx)])
                return float(np.sort(np.partition(q, len(q) - m)[len(q) - m :]).sum())
        q = self.reference(A)
        return float(np.sort(np.partition(q, self.N - m)[self.N - m :]).sum())


ASIDE_WORK = 1 << 17
"""Multiply-adds of the test poses' eta (s r0 p^2) from which it runs on a helper thread with
``workers > 1`` (below, the hand-off costs more than the work)."""

TIME_LIMIT = 60.0
"""Seconds after which :func:`relaxation_bound` stops by default (its bound stays valid)."""


def relaxation_bound(rows: np.ndarray, test_rows: np.ndarray, m: int, iterations: int = 3000,
                     tolerance: float = 1e-3, time_limit: float = TIME_LIMIT,
                     should_stop=lambda: False, workers: int = 1,
                     screen: bool | None = None) -> RelaxationBound:
    """Lower bound of min over m-subsets of the pool of max_j trace(G_j M^-1 G_j^T).

    Args:
        rows: scaled, whitened candidate rows B~, (N, r, p).
        test_rows: scaled test rows G, (s, 3, p).
        m: number of experiments (at most N).
        iterations: largest number of iterations.
        tolerance: stop when (relaxed value - bound) / bound falls below it.
        time_limit: stop after this many seconds (the bound found so far stays valid).
        workers: threads over fixed candidate blocks (the certificate's gradient; with the
            screen also the active set's products): the same bound for any number.
        screen: certify with :class:`CertificateScreen` (the m smallest gradients without the
            gradient of every candidate; the same certificate up to rounding) rather than the
            full gradient; default: for pools of more than ``LARGE_POOL`` candidates.

    Between support reductions the iterations work on the active set only, whose rows are
    gathered once per reduction (a zero weight stays zero under the multiplicative update).
    Each iteration is reported to the planner's progress (:func:`robocal.progress.tick`,
    rate-limited) against the cap ``iterations``.
    """
    N, r, p = rows.shape
    s, r0 = test_rows.shape[:2]
    if screen is None:
        screen = N > LARGE_POOL
    cert = CertificateScreen(rows, workers) if screen and m < N else None
    GG = np.einsum("sap,saq->spq", test_rows, test_rows)  # (s, p, p)
    w = np.full(N, m / N)
    lam = np.full(s, 1.0 / s)
    best_lb, best_ub, best_lam = 0.0, np.inf, lam.copy()
    best_support = (np.arange(N), w.copy())  # the best weights: (candidates, their weights)
    t0 = time.perf_counter()
    it = 0
    active = np.arange(N)  # candidates whose weight is still worth computing with
    wa = w.copy()  # their weights (every other weight is 0)
    fa = rows[active].reshape(-1, p)  # a copy (BLAS results can depend on alignment)
    for it in range(1, iterations + 1):
        tick("iteration", it, iterations, upper=True)
        full = it % PRUNE_EVERY == 1 or len(active) == N
        if it % PRUNE_EVERY == 0:
            # support reduction: weights the multiplicative update has driven to nothing are set
            # to 0 (still a feasible design); the certificate below always uses every candidate
            keep = wa >= (PRUNE_RTOL if N <= LARGE_POOL else PRUNE_RTOL_LARGE) * wa.max()
            wa = _cap_to_simplex(np.where(keep, wa, 0.0), m)
            kept = np.flatnonzero(wa > 0)
            if len(kept) != len(active):
                active, wa = active[kept], wa[kept]
                fa = rows[active].reshape(-1, p)
        if cert is None:
            M = (fa * np.repeat(wa, r)[:, None]).T @ fa
        else:
            M = weighted_information(fa, wa, r, workers)
        try:
            cf = scipy.linalg.cho_factor(M, lower=True)
        except np.linalg.LinAlgError:
            break
        # f_j(w), with the screen beside the active set's forms (which need lambda, not f)
        f_job = aside(workers if s * r0 * p * p >= ASIDE_WORK else 1, test_pose_eta, cf[0],
                      test_rows)
        P = scipy.linalg.cho_solve(cf, np.eye(p))
        if cert is not None:  # the screened certificate works with A = P C_lambda P itself
            A = P @ (lam @ GG.reshape(s, -1)).reshape(p, p) @ P
            A = 0.5 * (A + A.T)
            ga = -quadratic_forms(fa, A, r, workers)
        f = f_job.result()
        phi = float(f.max())
        if phi < best_ub:
            best_ub = phi
            best_support = (active, wa)  # both are replaced, never changed in place
        f_lam = float(lam @ f)
        if cert is not None:
            if full:
                lb = 2 * f_lam - cert.largest_sum(A, active, -ga, m)
        else:
            if s * r0 <= p:  # C_lambda = R R^T with R = [sqrt(lambda_j) G_j^T]
                R = (test_rows * np.sqrt(lam)[:, None, None]).reshape(-1, p).T
            else:
                ew, ev = np.linalg.eigh(np.einsum("s,spq->pq", lam, GG))
                keep = ew > ew[-1] * 1e-14
                R = ev[:, keep] * np.sqrt(ew[keep])
            PR = P @ R
            if full:  # gradient over every candidate: the certificate
                g = full_gradient(rows, PR, workers)  # d f_lambda / d w_c
                sel = np.argpartition(g, m - 1)[:m] if m < N else np.arange(N)
                lb = 2 * f_lam + float(g[sel].sum())
                ga = g[active]
            else:  # one product (see ACTIVE_BLOCK)
                ga = -np.sum(((fa @ PR) ** 2).reshape(len(active), -1), axis=1)
        if full and lb > best_lb:
            best_lb, best_lam = lb, lam.copy()
        if full and (best_ub - best_lb <= tolerance * best_lb or should_stop()):
            break
        if time.perf_counter() - t0 > time_limit:
            break
        # dual ascent on lambda (Danskin: the gradient of min_w f_lambda is f_j at the minimiser)
        lam = lam * np.exp(2.0 * (f - phi) / phi)
        lam /= lam.sum()
        # multiplicative algorithm for the L-optimal design of C_lambda, capped at 1
        wa = _cap_to_simplex(wa * np.maximum(-ga, 0.0) / f_lam, m)
    best_w = np.zeros(N)
    best_w[best_support[0]] = best_support[1]
    best_w.setflags(write=False)
    best_lam.setflags(write=False)
    return RelaxationBound(float(best_lb), float(best_ub), best_w, it, best_lam)
