"""Small matrices stored entry-major: a stack of n matrices (r x r, r a few) held as (r, r, n),
each entry a contiguous (n,) vector, so that factorisations and products run as a few vector
operations over all n instead of one small LAPACK or BLAS call per matrix. Each matrix's result
is computed from its own entries only, so it does not depend on which others share the stack (the
exchange evaluates subsets of the pool and must get the same bits).
"""

from __future__ import annotations

import numpy as np


def cholesky_soa(St: np.ndarray):
    """Lower Cholesky factors of small matrices stored entry-major, St (r, r, n) (each entry a
    contiguous (n,) vector), and which were positive definite (n,) (the others get a unit
    pivot)."""
    r, _, n = St.shape
    L = np.zeros_like(St)
    ok = np.ones(n, dtype=bool)
    for j in range(r):
        d = St[j, j].copy()
        for k in range(j):
            d -= L[j, k] * L[j, k]
        bad = ~(d > 1e-13 * np.abs(St[j, j]))
        ok &= ~bad
        d[bad] = 1.0
        L[j, j] = np.sqrt(d)
        inv = 1.0 / L[j, j]
        for i in range(j + 1, r):
            acc = St[i, j].copy()
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc * inv
    return L, ok


def lower_inverse_soa(Lt: np.ndarray) -> np.ndarray:
    """Inverses of lower triangular matrices stored entry-major, (r, r, n), by forward
    substitution over r (vectorised over n)."""
    r = Lt.shape[0]
    Li = np.zeros_like(Lt)
    for i in range(r):
        d = 1.0 / Lt[i, i]
        Li[i, i] = d
        for j in range(i):
            acc = Lt[i, j] * Li[j, j]
            for k in range(j + 1, i):
                acc += Lt[i, k] * Li[k, j]
            Li[i, j] = -acc * d
    return Li


def batched_cholesky(S: np.ndarray):
    """Lower Cholesky factors of small matrices S (n, r, r), vectorised over n (entry by entry
    on contiguous (n,) vectors), and which were positive definite (n,) (the others get a unit
    pivot)."""
    L, ok = cholesky_soa(np.ascontiguousarray(S.transpose(1, 2, 0)))
    return L.transpose(2, 0, 1), ok


def lower_inverse(L: np.ndarray) -> np.ndarray:
    """Inverses of lower triangular matrices L (n, r, r), by forward substitution over r,
    vectorised over n (the products with them are then batched matrix products)."""
    Li = lower_inverse_soa(np.ascontiguousarray(L.transpose(1, 2, 0)))
    return np.ascontiguousarray(Li.transpose(2, 0, 1))


def soa(X: np.ndarray) -> np.ndarray:
    """(n, a, b) -> entry-major (a, b, n), contiguous."""
    return np.ascontiguousarray(X.transpose(1, 2, 0))


def gram_soa(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """``X_c Y_c^T`` of entry-major X (a, k, n), Y (b, k, n): (a, b, n), one broadcast product
    per inner index (faster than a stacked matmul for matrices of a few rows)."""
    out = X[:, None, 0] * Y[None, :, 0]
    for k in range(1, X.shape[1]):
        out += X[:, None, k] * Y[None, :, k]
    return out


def row_grams_soa(U: np.ndarray, V: np.ndarray, symmetric: bool = False) -> np.ndarray:
    """``U_c V_c^T`` (r, r, n), entry-major, of candidates' rows U, V (n, r, k) with k large:
    each entry one row-wise dot product; ``symmetric``: the result is known to be symmetric
    (e.g. ``B_c P B_c^T``), its lower triangle is copied from the upper one."""
    n, r, _ = U.shape
    out = np.empty((r, r, n))
    for a in range(r):
        for b in range(a if symmetric else 0, r):
            out[a, b] = np.einsum("nk,nk->n", U[:, a], V[:, b])
            if symmetric:
                out[b, a] = out[a, b]
    return out


def row_max(v: np.ndarray) -> np.ndarray:
    """``v.max(axis=1)`` of a tall array with a few columns (n, k), one column at a time (the
    same values; numpy's reduction over rows of two to four entries is several times slower)."""
    out = v[:, 0].copy()
    for j in range(1, v.shape[1]):
        np.maximum(out, v[:, j], out=out)
    return out


def lower_solve_rows(Lt: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``L_c^-1 B_c`` for lower triangular L stored entry-major, Lt (r, r, n), and stacked rows
    B (n, r, k), by forward substitution: (r, n, k), row-major by row of the result."""
    r, _, n = Lt.shape
    Y = np.empty((r, n, B.shape[2]))
    for a in range(r):
        acc = B[:, a].copy()
        for b in range(a):
            acc -= Lt[a, b][:, None] * Y[b]
        np.multiply(acc, (1.0 / Lt[a, a])[:, None], out=Y[a])
    return Y
