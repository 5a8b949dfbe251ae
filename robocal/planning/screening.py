"""Exact screening for the exchange: skip the candidates that cannot be the best swap.

At a position of an exchange sweep the experiment i leaves the design (information M, P = M^-1)
and a candidate c comes in: the new matrix is ``M_c = M + B_c^T B_c - B_i^T B_i``. The exchange
needs only the best candidate, and only if it beats the current value. A screen gives a cheap
**lower bound** of every candidate's value; the exact values (the criterion's own
:meth:`~robocal.criteria.Criterion.additions`, the same code as without screening) are then
computed only for candidates in increasing order of their bound, until the next bound exceeds the
best exact value found (branch and bound). The chosen candidate is the one the full evaluation
picks (the smallest index among equal values), so designs do not change; only the work does.

The bound is written as an *add-then-remove* update from the full design (valid whether or not
M - B_i^T B_i identifies every parameter, the case that made small m slow), with
``S_c = I + B_c P B_c^T = L_c L_c^T`` and ``K_c = B_c P B_i^T`` (r × r)::

    P_c' = P - P B_c^T S_c^-1 B_c P                     (after adding c)
    T_c  = I - B_i P_c' B_i^T = T + (L_c^-1 K_c)^T (L_c^-1 K_c),   T = I - B_i P B_i^T
    eta_j(M_c) = eta_j(M) - ||L_c^-1 B_c P G_j^T||^2 + ||Lt_c^-1 (B_i P_c' G_j^T)||^2,  Lt_c Lt_c^T = T_c

Per design change the candidate parts that do not depend on i (L_c, L_c^-1 B_c P G_J^T) are
computed once (:meth:`Screen.refresh`); per position only r × r quantities per candidate
(one product of the pool with a p × r matrix). The test-pose screen (max over test poses) uses
a subset J of the test poses (the worst ``WORST`` of the current design): the max over J is a
lower bound of the max over all; a first, cheaper bound from the two worst test poses without
experiment i (``S_c`` at M_- is >= ``S_c`` at M, so ``L_c`` bounds the decrease) leaves only
the candidates it cannot rule out to that one. The test-pose-mean screen is exact (mean of eta as
``trace(C M_c^-1)``, computed remove-then-add where M - B_i^T B_i is well conditioned, see
:class:`MeanScreen`) and used as a bound minus a margin; on large pools a cheaper first bound
leaves the exact value only to the candidates that can beat the current one. Both are lowered
by ``MARGIN_RTOL`` of the larger of the bound and the current value, against rounding (the
updates lose about eps * cond(T_c) relative; a swap whose T_c is that ill-conditioned has a
value far above the current one). A candidate whose T_c is not positive definite gets no bound (-inf): it is
evaluated exactly. Candidates are processed in blocks of ``BLOCK``
(:mod:`robocal.planning.parallel`: threads with ``workers > 1``, same values).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..criteria.entry_major import (
    batched_cholesky,
    cholesky_soa,
    gram_soa,
    lower_inverse,
    lower_inverse_soa,
    row_grams_soa,
    row_max,
    soa,
)
from .parallel import map_blocks

WORST = 4
"""Test poses of the test-pose screen (the worst of the current design)."""

PREFILTER = 2
"""Test poses of the test-pose screen's first, cheaper bound (the worst without experiment i)."""

MARGIN_RTOL = 1e-8
"""Bounds are lowered by this fraction of the current value (rounding of the updates)."""

BLOCK = 2048
"""Candidates processed at once by the screens."""

GRAM_BLOCK = 512
"""Candidates whose rows' products are formed at once in the mean screen's parts (so that they
stay in L2 for the small Gram matrices; the values do not depend on it)."""


def _inverse(M: np.ndarray) -> np.ndarray:
    cf = scipy.linalg.cho_factor(M, lower=True)
    return scipy.linalg.cho_solve(cf, np.eye(len(M)))


class Screen:
    """Lower bounds of every candidate's value at each position of a sweep (see the module
    docstring); subclasses: :class:`MaxScreen`, :class:`MeanScreen`."""

    def __init__(self, rows: np.ndarray, workers: int = 1):
        self.rows = rows
        self.N, self.r, self.p = rows.shape
        self.workers = workers
        self.P = None

    def _blocks(self, fn):
        """fn(a, b) over fixed candidate blocks [a, b) (concatenated along axis 0)."""
        return map_blocks(fn, self.N, BLOCK, self.workers)

    def refresh(self, M: np.ndarray) -> None:
        """The candidate parts of a new design of information M (identified)."""
        self.M, self.P = M, _inverse(M)
        self._refresh()

    def _refresh(self) -> None:
        raise NotImplementedError

    def _common(self, a: int, b: int, extra: np.ndarray):
        """L_c^-1 of S_c = I + B_c P B_c^T = L_c L_c^T and the products B_c ``extra`` (n, r, k)
        of one block."""
        rb = self.rows[a:b]
        n, r, p = rb.shape
        U = (rb.reshape(-1, p) @ np.hstack([self.P, extra])).reshape(n, r, -1)
        S = np.matmul(U[:, :, :p], rb.transpose(0, 2, 1))
        S[:, np.arange(r), np.arange(r)] += 1.0
        L, _ = batched_cholesky(S)
        return lower_inverse(L), U[:, :, p:]

    def _removal(self, sl, i: int, extra_i: np.ndarray):
        """Per block (a slice or indices of candidates) at position i: Kw = L_c^-1 B_c P B_i^T
        (n, r, r), ``Lti`` = Lt_c^-1 of T_c, which T_c are positive definite, and
        L_c^-1 B_c ``extra_i`` (n, r, k)."""
        rb = self.rows[sl]
        n, r, p = rb.shape
        X = np.matmul(self.Li[sl],
                      (rb.reshape(-1, p) @ np.hstack([self.PBi, extra_i])).reshape(n, r, -1))
        Kw = X[:, :, :r]
        Tc = self.T[None] + np.matmul(Kw.transpose(0, 2, 1), Kw)
        Lt, ok = batched_cholesky(Tc)
        return Kw, lower_inverse(Lt), ok, X[:, :, r:]

    def lower_bounds(self, i: int, current: float) -> np.ndarray:
        """A lower bound of the value of swapping experiment i for each candidate, (N,)."""
        Bi = self.rows[i]
        self.PBi = self.P @ Bi.T  # (p, r)
        self.T = np.eye(self.r) - Bi @ self.PBi
        lb = self._lower_bounds(i, current)
        return lb - MARGIN_RTOL * np.maximum(np.abs(lb), abs(current))

    def _lower_bounds(self, i: int, current: float) -> np.ndarray:
        raise NotImplementedError


class MaxScreen(Screen):
    """Test-pose screen: max over the worst test poses J of eta_j after the swap."""

    def __init__(self, rows, test_rows, workers=1):
        super().__init__(rows, workers)
        self.G = np.asarray(test_rows, dtype=float)  # (s, 3, p)
        self.Gf = self.G.reshape(-1, self.p)

    def _refresh(self):
        s, r0 = self.G.shape[:2]
        eta = np.sum((self.Gf @ self.P) * self.Gf, axis=1).reshape(s, r0).sum(axis=1)
        self.eta = eta
        self.J = np.sort(np.argsort(-eta, kind="stable")[: min(WORST, s)])
        self.eta_J = eta[self.J]
        self.GJ = self.G[self.J].reshape(-1, self.p)  # (3K, p)
        K = len(self.J)
        # sums of squares per test pose as one product: (n, r 3K) @ (r 3K, K)
        self.sel = np.tile(np.kron(np.eye(K), np.ones((r0, 1))), (self.r, 1))
        PGJ = self.P @ self.GJ.T

        def block(a, b):
            Li, H = self._common(a, b, PGJ)
            Hw = np.matmul(Li, H)
            add = (Hw * Hw).reshape(b - a, -1) @ self.sel
            return Li, Hw, add

        self.Li, self.Hw, self.add = self._blocks(block)

    def _prefilter(self, i: int):
        """A cheaper bound from the worst ``PREFILTER`` test poses of M - B_i^T B_i (P_- = P +
        Z Z^T): ``eta_j(M_c) >= eta_j(M_-) - ||L_c^-1 B_c P_- G_j^T||^2``, since S_c at M_-
        is >= S_c at M = L_c L_c^T. None when M - B_i^T B_i is singular."""
        if np.linalg.eigvalsh(self.T)[0] <= 1e-10:
            return None
        Lt = np.linalg.cholesky(self.T)
        Z = self.PBi @ np.linalg.inv(Lt).T  # (p, r)
        s, r0 = self.G.shape[:2]
        GZ = self.Gf @ Z
        eta_minus = self.eta + np.sum(GZ * GZ, axis=1).reshape(s, r0).sum(axis=1)
        jstar = np.sort(np.argsort(-eta_minus, kind="stable")[: min(PREFILTER, s)])
        A = (self.P + Z @ Z.T) @ self.G[jstar].reshape(-1, self.p).T  # (p, 3k)
        sel = np.tile(np.kron(np.eye(len(jstar)), np.ones((r0, 1))), (self.r, 1))
        top = eta_minus[jstar]

        def block(a, b):
            rb = self.rows[a:b]
            Vw = np.matmul(self.Li[a:b], (rb.reshape(-1, self.p) @ A).reshape(b - a, self.r, -1))
            return row_max(top[None] - (Vw * Vw).reshape(b - a, -1) @ sel)

        return self._blocks(block)

    def _full(self, sl, i, HiJ):
        n = len(self.rows[sl])
        Kw, Lti, ok, _ = self._removal(sl, i, np.zeros((self.p, 0)))
        X = HiJ[None] - np.matmul(Kw.transpose(0, 2, 1), self.Hw[sl])
        Xw = np.matmul(Lti, X)
        back = (Xw * Xw).reshape(n, -1) @ self.sel
        lb = row_max(self.eta_J[None] - self.add[sl] + back)
        return np.where(ok, lb, -np.inf)

    def _lower_bounds(self, i, current):
        HiJ = self.PBi.T @ self.GJ.T  # B_i P G_J^T (r, 3K)
        pre = self._prefilter(i)
        if pre is None:
            return self._blocks(lambda a, b: (self._full(slice(a, b), i, HiJ),))[0]
        # candidates the cheap bound leaves below the current value get the tighter one
        idx = np.flatnonzero(pre - MARGIN_RTOL * np.maximum(np.abs(pre), abs(current))
                             < current)
        lb = pre.copy()
        for a in range(0, len(idx), BLOCK):
            sub = idx[a : a + BLOCK]
            lb[sub] = np.maximum(pre[sub], self._full(sub, i, HiJ))
        return lb


REMOVE_FIRST_COND = 1e4
"""The mean screen's remove-then-add form is used at a position when T's smallest eigenvalue is
above the inverse of this and ``trace(C P_-)`` at most this times the current value (its
rounding is then far below ``MARGIN_RTOL``); otherwise the add-then-remove form."""


MEAN_PREFILTER_POOL = 4096
"""Pools above this size use the mean screen's cheap first bound (:meth:`MeanScreen._remove_first`);
on smaller ones every candidate's value is computed (the screen is then exact)."""


class MeanScreen(Screen):
    """Test-pose-mean screen: ``trace(C M_c^-1)`` after the swap, with ``C = R R^T``.

    Where M_- = M - B_i^T B_i is well conditioned the value is computed *remove-then-add*, with
    ``P_- = P + Z Z^T`` (Z = P B_i^T Lt^-T, Lt Lt^T = T), ``K_c = B_c Z``, ``F_c = B_c P C Z``,
    ``D = Z^T C Z``, and the refresh's ``S0_c = I + B_c P B_c^T``, ``E0_c = B_c P C P B_c^T``::

        S_c = S0_c + K_c K_c^T,   E_c = E0_c + F_c K_c^T + K_c F_c^T + K_c D K_c^T
        trace(C M_c^-1) = trace(C P_-) - trace(S_c^-1 E_c)

    (one product of the pool with a p x 3r matrix, then r x r work stored entry-major). On
    pools above ``MEAN_PREFILTER_POOL`` a cheaper bound first rules out most candidates (see
    :meth:`_remove_first`). Elsewhere by the add-then-remove update of the module docstring
    (its candidate parts are computed on first need after a refresh).
    """

    def __init__(self, rows, C, R, workers=1):
        super().__init__(rows, workers)
        self.C, self.R = np.asarray(C, dtype=float), np.asarray(R, dtype=float)

    def _refresh(self):
        PR = self.P @ self.R
        self.PR = PR
        self.base = float(np.sum(PR * self.R))  # trace(C P)
        self.PC = self.P @ self.C
        self.PCP = PR @ PR.T
        self._parts = False  # the add-then-remove parts: computed when first needed
        self._first = False  # the remove-then-add parts: the same

    def _remove_first_parts(self):
        """S0_c, E0_c (entry-major) and, on large pools, gain_c = trace(S0_c^-1 E0_c), from one
        product of the pool: with the generalized eigenvectors V of (C, M) (``V^T M V = I``,
        ``C V = M V diag(d)``), ``P = V V^T`` and ``P C P = V diag(d) V^T``, so that ``Y_c = B_c V``
        gives ``S0_c = I + Y_c Y_c^T`` and ``E0_c = Y_c diag(d) Y_c^T`` (half the product and the
        passes of computing B_c P and B_c P R)."""
        if self._first:
            return
        self._first = True
        r, p = self.r, self.p
        d, V = scipy.linalg.eigh(self.C, self.M)
        d = np.maximum(d, 0.0)  # C >= 0: a negative d is rounding; 0 only raises E0 (lowers bounds)

        def block(a, b):
            n = b - a
            S0, E0 = np.empty((r, r, n)), np.empty((r, r, n))
            for u in range(0, n, GRAM_BLOCK):  # Y and diag(d) Y of a sub-block stay in L2
                v = min(n, u + GRAM_BLOCK)
                Y = (self.rows[a + u : a + v].reshape(-1, p) @ V).reshape(v - u, r, p)
                S0[:, :, u:v] = row_grams_soa(Y, Y, symmetric=True)
                E0[:, :, u:v] = row_grams_soa(Y * d, Y, symmetric=True)
            S0[np.arange(r), np.arange(r)] += 1.0
            if self.N <= MEAN_PREFILTER_POOL:
                return S0.transpose(2, 0, 1), E0.transpose(2, 0, 1), np.zeros(n)
            Lit = lower_inverse_soa(cholesky_soa(S0)[0]).transpose(1, 0, 2)
            e = np.sum((gram_soa(Lit, Lit) * E0).reshape(-1, n), axis=0)
            return S0.transpose(2, 0, 1), E0.transpose(2, 0, 1), e

        S0, E0, self.gain = self._blocks(block)  # gain: trace(S0^-1 E0), the decrease on adding
        self.S0, self.E0 = soa(S0), soa(E0)  # (r, r, N)

    def _add_remove_parts(self):
        if not self._parts:
            def block(a, b):
                Li, H = self._common(a, b, self.PR)
                Yw = np.matmul(Li, H)  # L_c^-1 B_c P R (n, r, k)
                added = self.base - np.sum(Yw**2, axis=(1, 2))
                return Li, np.matmul(Yw, Yw.transpose(0, 2, 1)), added

            self.Li, self.Ew, self.added = self._blocks(block)
            self._parts = True

    def _lower_bounds(self, i, current):
        if np.linalg.eigvalsh(self.T)[0] > 1.0 / REMOVE_FIRST_COND:
            Z = self.PBi @ np.linalg.inv(np.linalg.cholesky(self.T)).T  # P_- = P + Z Z^T
            CZ = self.C @ Z
            base_minus = self.base + float(np.sum(Z * CZ))  # trace(C P_-)
            if base_minus <= REMOVE_FIRST_COND * abs(current):
                return self._remove_first(Z, CZ, base_minus, current)
        return self._add_then_remove(i)

    def _remove_first(self, Z, CZ, base_minus, current):
        """Values after the swap (remove-then-add form), computed for the candidates a cheap
        bound cannot rule out: with S_c >= S0_c >= I and ``B_c P_- R = B_c P R + K_c Z^T R``,
        ``trace(S_c^-1 E_c) <= (sqrt(gain_c) + ||K_c||_F ||Z^T R||_2)^2``."""
        self._remove_first_parts()
        r, p = self.r, self.p
        sigma = float(np.linalg.norm(Z.T @ self.R, 2))

        def prefilter(a, b):
            K = (self.rows[a:b].reshape(-1, p) @ Z).reshape(b - a, -1)
            kn = np.sqrt(np.einsum("nk,nk->n", K, K))
            gain = np.sqrt(np.maximum(self.gain[a:b], 0.0))  # >= 0 (rounding: no NaN)
            return (base_minus - (gain + kn * sigma) ** 2 * (1 + 1e-12),)

        if self.N > MEAN_PREFILTER_POOL:
            lb = self._blocks(prefilter)[0]
            idx = np.flatnonzero(lb - MARGIN_RTOL * np.maximum(np.abs(lb), abs(current)) < current)
        else:
            lb, idx = np.full(self.N, -np.inf), np.arange(self.N)
        A = np.hstack([Z, self.PC @ Z, Z @ (Z.T @ CZ)])  # B_c A = [K_c, F_c, K_c D]

        def block(a, b):
            sub = idx[a:b]
            Y = soa((self.rows[sub].reshape(-1, p) @ A).reshape(b - a, r, 3 * r))
            K, F, KD = Y[:, :r], Y[:, r : 2 * r], Y[:, 2 * r :]
            S = self.S0[:, :, sub] + gram_soa(K, K)
            X = gram_soa(F, K)
            E = self.E0[:, :, sub] + X + X.transpose(1, 0, 2) + gram_soa(KD, K)
            Lit = lower_inverse_soa(cholesky_soa(S)[0]).transpose(1, 0, 2)  # S >= I
            Sinv = gram_soa(Lit, Lit)  # L^-T L^-1
            return (base_minus - np.sum((Sinv * E).reshape(-1, b - a), axis=0),)

        if len(idx):
            lb[idx] = np.maximum(lb[idx], map_blocks(block, len(idx), BLOCK, self.workers)[0])
        return lb

    def _add_then_remove(self, i):
        self._add_remove_parts()
        PCPBi = self.PCP @ self.rows[i].T  # (p, r)
        D0 = self.rows[i] @ PCPBi

        def block(a, b):
            Kw, Lti, ok, Fw = self._removal(slice(a, b), i, PCPBi)
            KwT = Kw.transpose(0, 2, 1)
            KF = np.matmul(KwT, Fw)
            N = D0[None] - KF - KF.transpose(0, 2, 1) + np.matmul(KwT, np.matmul(self.Ew[a:b], Kw))
            val = self.added[a:b] + np.sum(np.matmul(Lti, N) * Lti, axis=(1, 2))
            return (np.where(ok, val, -np.inf),)

        return self._blocks(block)[0]


CHUNK = 64
"""Candidates evaluated exactly at once by :func:`best_swap`."""


def best_swap(criterion, rows: np.ndarray, M_minus: np.ndarray, lb: np.ndarray, threshold: float,
              others) -> tuple[int, float]:
    """The candidate the full evaluation would choose (smallest value, then smallest index)
    among those that can go below ``threshold``, and its exact value; (-1, inf) when none can.

    ``lb``: lower bounds of each candidate's value (:meth:`Screen.lower_bounds`); candidates in
    ``others`` (the rest of the design) are excluded.
    """
    lb = lb.copy()
    lb[list(others)] = np.inf
    cand = np.flatnonzero(lb < threshold)
    order = cand[np.argsort(lb[cand], kind="stable")]
    best_v, best_c = np.inf, -1
    for a in range(0, len(order), CHUNK):
        if lb[order[a]] > best_v:
            break
        idx = order[a : a + CHUNK]
        idx = idx[lb[idx] <= best_v]
        v = criterion.additions(M_minus, rows[idx])
        for c, val in zip(idx.tolist(), v.tolist()):
            if val < best_v or (val == best_v and c < best_c):
                best_v, best_c = val, c
    return best_c, best_v
