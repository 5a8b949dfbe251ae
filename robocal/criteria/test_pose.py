"""The test-pose criterion (eq. 12 and 15 of the reference paper): max over test poses of eta_j.

``eta_j = trace(B0_j cov(X) B0_j^T)`` is the expected squared position error of the working tool
point at test pose j after the identified parameters are used for compensation (m^2), with
``cov(X) = (sum_i B_i^T Sigma^-1 B_i)^-1``; for position measurements with noise sigma this is
``sigma^2 trace(B0_j (sum_i B_i^T B_i)^-1 B0_j^T)``, eq. (12). Eq. (15) is the maximum over the test
poses. ``sqrt(eta_j)`` is the RMS position error in m. On the scaled, whitened matrix M~ and the
scaled test rows ``G_j = B0_j S^-1`` (3 × p), ``eta_j = trace(G_j M~^-1 G_j^T)``: the measure does
not depend on the choice of base parameters or on column scaling.

Every eta of the package is computed here: :func:`test_pose_eta` (from a Cholesky factor: values,
exchange, lower bound), :func:`test_pose_covariances` (the evaluation), and the test rows'
products with M~^-1 for the rank-r updates and the refinement's gradients.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..errors import InvalidInput
from .base import Criterion, Epigraph, cholesky_or_none, stacked_information, woodbury_parts
from .entry_major import cholesky_soa, lower_solve_rows, row_grams_soa


def test_pose_covariances(L: np.ndarray, test_rows_scaled: np.ndarray) -> np.ndarray:
    """Position error covariance at each test pose, ``G M~^-1 G^T``, shape (s, 3, 3), m^2.

    Args:
        L: lower Cholesky factor of the scaled, whitened information matrix M~.
        test_rows_scaled: G, the test rows with columns divided by the model's scale, (s, 3, p).
    """
    s, r, p = test_rows_scaled.shape
    X = scipy.linalg.solve_triangular(L, test_rows_scaled.reshape(-1, p).T, lower=True)
    X = X.T.reshape(s, r, p)
    return np.einsum("sap,sbp->sab", X, X)


def test_pose_eta(L: np.ndarray, test_rows_scaled: np.ndarray) -> np.ndarray:
    """eta_j = trace(G_j M~^-1 G_j^T) (m^2) at each test pose, from M~'s lower Cholesky factor L;
    ``test_rows_scaled``: G, (s, 3, p)."""
    s, r0, p = test_rows_scaled.shape
    X = scipy.linalg.solve_triangular(L, test_rows_scaled.reshape(-1, p).T, lower=True)
    return np.sum(X**2, axis=0).reshape(s, r0).sum(axis=1)


def batched_test_pose_eta(Ms: np.ndarray, test_rows_scaled: np.ndarray) -> np.ndarray:
    """eta (k, s) of many identified information matrices Ms (k, p, p), by direct solves."""
    s, r0, p = test_rows_scaled.shape
    Gf = test_rows_scaled.reshape(-1, p)
    X = np.linalg.solve(Ms, np.broadcast_to(Gf.T, (len(Ms),) + Gf.T.shape))
    e = np.einsum("kp,ckp->ck", Gf, X.transpose(0, 2, 1)).reshape(len(Ms), s, r0)
    return e.sum(axis=2)


def test_pose_eta_and_jacobian(B: np.ndarray, dB: np.ndarray | None, test_rows_scaled: np.ndarray):
    """eta (s,) of the design of stacked rows B (m, r, p) and, with dB (m, nv, r, p), its Jacobian
    in the design variables (s, m nv): d eta_j / d B_i = -2 B_i P G_j^T G_j P, P = M~^-1. A dB
    of k < m experiments holds the derivatives of the last k (the others fixed): (s, k nv)."""
    s, r0, p = test_rows_scaled.shape
    Gf = test_rows_scaled.reshape(-1, p)
    P = np.linalg.inv(stacked_information(B))
    H = Gf @ P  # (3s, p)
    f = np.sum(H * Gf, axis=1).reshape(s, r0).sum(axis=1)
    if dB is None:
        return f, None
    m, nv = dB.shape[:2]
    W = B[len(B) - m :] @ H.T  # (m, r, 3s)
    dW = dB @ H.T  # (m, nv, r, 3s)
    J = -2 * np.einsum("mra,mvra->mva", W, dW).reshape(m, nv, s, r0).sum(axis=3)
    return f, J.reshape(m * nv, s).T


SUB_BLOCK_WORDS = 80_000
"""Words of the product of one sub-block of candidates with every test pose in the exact
evaluation with many test poses (:func:`sub_block`): about 640 kB, a third of a core's L2.
Measured on UR10-sized rows (r = 3, 6, 9; p = 12-40; s = 200-1000), the best sub-blocks held
58 000-115 000 words; 64 candidates at s = 1000 were 1.26x slower than 8."""

SUB_BLOCK = 64
"""The most candidates in one sub-block (few test poses); the fewest is 8."""


def sub_block(r: int, r0: int, s: int) -> int:
    """Candidates per sub-block of the exact evaluation with s test poses of r0 rows, for
    candidates of r rows (the values do not depend on it)."""
    return max(8, min(SUB_BLOCK, SUB_BLOCK_WORDS // (r * r0 * s)))


test_pose_covariances.__test__ = False  # not pytest tests despite the names
test_pose_eta.__test__ = False
batched_test_pose_eta.__test__ = False
test_pose_eta_and_jacobian.__test__ = False


class TestRowsCriterion(Criterion):
    """A criterion of the test poses: holds the scaled test rows G (s, 3, p) once bound."""

    needs_test_rows = True
    __test__ = False

    def __init__(self, test_rows: np.ndarray | None = None):
        self.test_rows = None
        if test_rows is not None:
            G = np.array(test_rows, dtype=float)
            if G.ndim != 3 or len(G) == 0 or not np.all(np.isfinite(G)):
                raise InvalidInput(f"test rows must be a finite (s, rows, p) array with s >= 1, "
                                   f"got shape {G.shape}")
            G.setflags(write=False)
            self.test_rows = G
            self.G = np.ascontiguousarray(G.reshape(-1, G.shape[-1]))  # (3s, p)
            self.s, self.r0 = G.shape[0], G.shape[1]

    def bind(self, test_rows: np.ndarray) -> TestRowsCriterion:
        return type(self)(test_rows)

    def _key(self) -> tuple:
        G = self.test_rows
        return () if G is None else (G.shape, G.tobytes())

    def __repr__(self) -> str:
        shape = "unbound" if self.test_rows is None else f"{self.s} test poses"
        return f"{type(self).__name__}({shape})"

    def _require(self) -> None:
        if self.test_rows is None:
            raise InvalidInput(f"criterion {self.name} needs the scaled test rows: use "
                               "criterion.bind(test_rows)")

    def value(self, M: np.ndarray) -> float:
        self._require()
        return super().value(M)

    def additions(self, M: np.ndarray, rows: np.ndarray, naive: bool = False) -> np.ndarray:
        self._require()
        return super().additions(M, rows, naive)

    def etas(self, M: np.ndarray) -> np.ndarray:
        """eta_j (m^2) of information matrix M~, (s,); inf when M~ does not identify."""
        self._require()
        factor = cholesky_or_none(M)
        return (np.full(self.s, np.inf) if factor is None
                else test_pose_eta(factor[0], self.test_rows))

    def _report_etas(self, M: np.ndarray) -> np.ndarray:
        """eta as :func:`robocal.evaluate` computes it: the trace of the covariances."""
        self._require()
        cov = test_pose_covariances(scipy.linalg.cholesky(M, lower=True), self.test_rows)
        return np.trace(cov, axis1=1, axis2=2)


class TestPose(TestRowsCriterion):
    """max_j eta_j (m^2): the expected squared error at the worst test pose, eq. (15)."""

    name = "test-pose"
    minimise = True
    unit = "m^2 (max eta)"
    bounded = True
    __test__ = False

    def __init__(self, test_rows: np.ndarray | None = None):
        super().__init__(test_rows)
        if test_rows is not None:
            self._blocks = np.kron(np.eye(min(self.s, 64)), np.ones((self.r0, 1)))  # block sums

    def _value(self, M, factor):
        return float(test_pose_eta(factor[0], self.test_rows).max())

    def _values(self, Ms, w):
        return batched_test_pose_eta(Ms, self.test_rows).max(axis=1)

    def _additions(self, M, factor, rows):
        # trace(G_j (M + B^T B)^-1 G_j^T) = trace(G_j P G_j^T) - ||L^-1 B P G_j^T||^2 with
        # L L^T = S = I + B P B^T: whiten each candidate's rows by L^-1 first, so that the big
        # product is a single matrix multiplication (compute-bound) over all candidates
        c, r, p = rows.shape
        if self.s > 64:
            return self._many_additions(factor, rows)
        P, U, S = woodbury_parts(factor, rows)
        GP = self.G @ P  # (3s, p)
        base = np.sum(GP * self.G, axis=1).reshape(self.s, self.r0).sum(axis=1)
        Linv = np.linalg.inv(np.linalg.cholesky(S))  # (c, r, r), S has eigenvalues >= 1
        Y = (Linv @ rows).reshape(-1, p)  # (c r, p)
        # few test poses: sum the 3 rows of each by a small matrix product
        W = Y @ GP.T  # (c r, 3s)
        W *= W
        dec = W.reshape(c, r, -1).sum(axis=1) @ self._blocks
        return (base[None] - dec).max(axis=-1)

    def _many_additions(self, factor, rows):
        """:meth:`_additions` with many test poses (s > 64), where the product with the test
        rows is most of the work: the candidates' factors entry-major (a few vector operations
        instead of one small LAPACK call per candidate), then the product in sub-blocks."""
        c, r, p = rows.shape
        P = scipy.linalg.cho_solve(factor, np.eye(p))
        U = (rows.reshape(-1, p) @ P).reshape(c, r, p)
        St = row_grams_soa(U, rows, symmetric=True)  # B P B^T, (r, r, c)
        for k in range(r):
            St[k, k] += 1.0
        Y = lower_solve_rows(cholesky_soa(St)[0], rows)  # L^-1 B, (r, c, p); S >= I
        GP = self.G @ P  # (3s, p)
        base = np.sum(GP * self.G, axis=1).reshape(self.s, self.r0).sum(axis=1)
        # in sub-blocks of candidates that stay in cache, one product per row of the test
        # poses (r0 products of (r n, p) by (p, s)), into a buffer ordered (test row, candidate
        # row, candidate, test pose) so that every sum below adds whole contiguous slabs: the
        # same additions in the same order as summing the squares over the candidate's rows,
        # then over the test pose's rows (the values do not depend on the blocks)
        s, r0 = self.s, self.r0
        H = np.ascontiguousarray(GP.reshape(s, r0, p).transpose(1, 2, 0))  # (r0, p, s)
        out = np.empty(c)
        Yb = Wb = None
        step = sub_block(r, r0, s)
        for a in range(0, c, step):
            n = min(c, a + step) - a
            if Yb is None or Yb.shape[1] != n:  # allocated once (and once for a last, short one)
                Yb, Wb = np.empty((r, n, p)), np.empty((r0, r, n, s))
            Yb[...] = Y[:, a : a + n]
            np.matmul(Yb.reshape(r * n, p), H, out=Wb.reshape(r0, r * n, s))
            np.multiply(Wb, Wb, out=Wb)
            rs = Wb[:, 0]  # (r0, n, s): sums over the candidate's rows
            for k in range(1, r):
                np.add(rs, Wb[:, k], out=rs)
            dec = rs[0]  # (n, s): then over the test pose's rows
            for k in range(1, r0):
                np.add(dec, rs[k], out=dec)
            np.subtract(base[None], dec, out=dec)
            out[a : a + n] = dec.max(axis=-1)
        return out

    def value_and_gradient(self, B):
        """max_j eta_j and the gradient of the largest eta_j (the max is not smooth where two
        test poses tie; the refinement uses :meth:`epigraph`)."""
        self._require()
        M = stacked_information(B)
        if not np.isfinite(self.value(M)):
            return float("inf"), np.zeros_like(B)
        f, _ = test_pose_eta_and_jacobian(B, None, self.test_rows)
        j = int(np.argmax(f))
        Gj, P = self.test_rows[j], np.linalg.inv(M)
        return float(f[j]), -2 * B @ (P @ Gj.T @ Gj @ P)

    def epigraph(self, B):
        """minimise t subject to t >= eta_j / scale for every test pose j (scale: the start's
        value, so that t is O(1))."""
        self._require()
        scale = max(self.value(stacked_information(B)), 1e-300)
        f0, _ = test_pose_eta_and_jacobian(B, None, self.test_rows)
        G = self.test_rows

        def constraint(B, dB):
            f, J = test_pose_eta_and_jacobian(B, dB, G)
            return -(f / scale), -(J / scale)

        def objective(t):
            return t[0], np.array([1.0])

        return Epigraph(start=np.array([(f0 / scale).max() * (1 + 1e-9)]),
                        bounds=((None, None),), objective=objective,
                        coupling=np.ones((self.s, 1)), constraint=constraint, ftol=1e-10)

    def lower_bound(self, rows, m, iterations=3000, should_stop=None, workers=1):
        """The convex relaxation's certified bound (:func:`robocal.planning.bound.relaxation_bound`)."""
        from ..planning import bound

        self._require()
        kwargs = {} if should_stop is None else {"should_stop": should_stop}
        return bound.relaxation_bound(rows, self.test_rows, m, iterations=iterations,
                                      workers=workers, **kwargs)

    def screen(self, rows, workers=1):
        from ..planning.screening import MaxScreen

        self._require()
        return MaxScreen(rows, self.test_rows, workers)

    def surrogate(self, bound):
        """The weighted mean of eta with the relaxation's dual weights (which test poses limit
        the design): smooth, it steers the first exchange sweeps."""
        from .test_pose_mean import TestPoseMean

        if bound is None or bound.test_pose_weights is None:
            return None
        return TestPoseMean(self.test_rows, weights=bound.test_pose_weights)

    def report(self, M, experiments):
        eta = self._report_etas(M)
        return {"test-pose": float(eta.max()), "max_rms_error": float(np.sqrt(eta).max())}
