"""Quantiles of the position error norm of a Gaussian error: "within X mm at 95 %".

The predicted position error of the working point after calibration is Gaussian with mean zero
and covariance C (3x3, m^2; :func:`robocal.evaluate`). Its squared norm is a weighted sum of
chi-square variables, ``|e|^2 = sum_i lambda_i z_i^2`` with ``lambda_i`` the eigenvalues of C
(a generalized chi-square). With z = rho u (rho^2 ~ chi2_3 independent of the direction u,
uniform on the sphere), its distribution function is an average over the sphere::

    P(|e|^2 <= x) = E_u[ P(chi2_3 <= x / (u^T diag(lambda) u)) ]

computed by a product Gauss-Legendre rule on one octant (the integrand is smooth and even in
each coordinate; 64 x 64 nodes give ~1e-12 relative here, tested against an independent nested
integral and against sampling), and the quantile r_p (m) with ``P(|e| <= r_p) = p`` by
safeguarded Newton steps (bisection when a step leaves the bracket) between the
certain bounds ``sqrt(lambda_max chi2_1(p)) <= r_p <= sqrt(lambda_max chi2_3(p))``. For an
isotropic C = s^2 I it is ``s sqrt(chi2_3(p))`` (the Maxwell distribution); the RMS error
sqrt(trace C) and the 95 % quantile differ by a factor 1.6 (isotropic) to 1.96 (one direction).
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidInput

DEFAULT_QUANTILE = 0.95
"""Level of the predicted error quantile (``[calibration] quantile``)."""

_RTOL = 1e-12

SPHERE_NODES = 64
"""Gauss-Legendre nodes per angle of the quadrature over the sphere (see the module docstring)."""


def check_level(level) -> float:
    """A quantile level: a number strictly between 0 and 1."""
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level < 1:
        raise InvalidInput(f"the quantile level must be a number between 0 and 1 (0.95: 95 %), "
                           f"got {level!r}")
    return float(level)


def _eigenvalues(covariance) -> np.ndarray:
    C = np.asarray(covariance, dtype=float)
    if C.shape[-2:] != (3, 3) or not np.all(np.isfinite(C)):
        raise InvalidInput(f"a covariance must be a finite 3x3 matrix (m^2), got shape {C.shape}")
    lam = np.linalg.eigvalsh(0.5 * (C + np.swapaxes(C, -1, -2)))
    return np.clip(lam, 0.0, None)


def _sphere_rule(n: int):
    """Gauss-Legendre nodes and weights on one octant of the unit sphere: (n*n, 3) unit vectors
    (squared coordinates) and weights summing to 1."""
    x, w = np.polynomial.legendre.leggauss(n)
    mu, w_mu = 0.5 * (x + 1.0), 0.5 * w                     # cos(polar angle) on [0, 1]
    phi, w_phi = 0.25 * np.pi * (x + 1.0), 0.25 * np.pi * w  # azimuth on [0, pi/2]
    s2 = 1.0 - mu**2
    u2 = np.stack([np.outer(s2, np.cos(phi) ** 2), np.outer(s2, np.sin(phi) ** 2),
                   np.outer(mu**2, np.ones(n))], axis=-1).reshape(-1, 3)
    weight = np.outer(w_mu, w_phi).ravel() * (2.0 / np.pi)  # octant area pi/2
    return u2, weight


_U2, _WEIGHT = _sphere_rule(SPHERE_NODES)


BLOCK_ROWS = 256
"""Test poses per block of :func:`_cdf_squared`: its temporaries are (block, nodes) arrays, about
8 of 8 MB each, instead of 8 of 33 kB per test pose (1 GB at 5 000 test poses, 20 GB at 100 000).
Each row is computed alone, so the blocks give the same numbers, bit for bit."""


def _cdf_squared(x, lam, with_density: bool = False):
    """P(sum lam_i z_i^2 <= x) for each row of lam (s, 3) >= 0 and x (s,) > 0: the average over
    directions u of P(chi2_3 <= x / (u^T diag(lam) u)); with its density in x if asked. Rows are
    processed :data:`BLOCK_ROWS` at a time (bounded memory)."""
    lam = np.asarray(lam)
    x = np.asarray(x, dtype=float)
    if len(lam) <= BLOCK_ROWS:
        return _cdf_squared_block(x, lam, with_density)
    # a last block of one row would take numpy's vector product, not the matrix one: no 1-row block
    starts = [i for i in range(0, len(lam), BLOCK_ROWS) if len(lam) - i > 1] + [len(lam)]
    parts = [_cdf_squared_block(x[a:b], lam[a:b], with_density)
             for a, b in zip(starts[:-1], starts[1:])]
    if not with_density:
        return np.concatenate(parts)
    return np.concatenate([c for c, _ in parts]), np.concatenate([d for _, d in parts])


def _cdf_squared_block(x, lam, with_density: bool):
    from scipy.special import erf

    g = np.asarray(lam) @ _U2.T                                    # (s, nodes)
    x = np.asarray(x, dtype=float)[:, None]
    inv_g = np.divide(1.0, g, out=np.full_like(g, np.inf), where=g > 1e-300)
    h = np.sqrt(np.minimum(0.5 * x * inv_g, 1e6))                  # sqrt(t / 2), t = x / g
    gauss = np.exp(-h * h)
    # chi2_3: P(chi2_3 <= t) = erf(h) - 2 h exp(-h^2) / sqrt(pi); density sqrt(t/2pi) e^(-t/2)
    cdf = (erf(h) - (2.0 / np.sqrt(np.pi)) * h * gauss) @ _WEIGHT
    if not with_density:
        return cdf
    dens = (h * gauss * np.where(np.isfinite(inv_g), inv_g, 0.0)) @ _WEIGHT / np.sqrt(np.pi)
    return cdf, dens


def error_norm_cdf(radius, covariance) -> float:
    """P(|e| <= radius) for e ~ N(0, covariance); radius in m, covariance (3, 3) in m^2."""
    lam = _eigenvalues(covariance)
    r = float(radius)
    if r <= 0:
        return 0.0
    top = lam.max()
    if top <= 0:
        return 1.0
    return float(np.clip(_cdf_squared([r * r / top], [lam / top])[0], 0.0, 1.0))


def error_norm_quantile(covariance, level: float = DEFAULT_QUANTILE):
    """The radius r (m) with P(|e| <= r) = level for e ~ N(0, covariance).

    Args:
        covariance: (3, 3) m^2, or a stack (s, 3, 3) (one quantile per matrix).
        level: between 0 and 1.

    Returns:
        a float (one matrix) or an array (s,) of radii, m.
    """
    from scipy.stats import chi2

    level = check_level(level)
    lam = _eigenvalues(covariance)
    single = lam.ndim == 1
    lam = np.atleast_2d(lam)
    top = lam.max(axis=1)
    unit = lam / np.where(top > 0, top, 1.0)[:, None]
    # safeguarded Newton on x = r^2 / lambda_max inside the certain bracket
    lo = np.full(len(lam), chi2.ppf(level, 1) * (1 - 1e-9))
    hi = np.full(len(lam), chi2.ppf(level, 3) * (1 + 1e-9))
    # start: the moment-matched scaled chi-square (Satterthwaite), clipped into the bracket
    s1, s2 = unit.sum(axis=1), np.maximum((unit**2).sum(axis=1), 1e-300)
    x = np.clip(s2 / np.maximum(s1, 1e-300) * chi2.ppf(level, s1 * s1 / s2), lo, hi)
    for _ in range(100):
        F, f = _cdf_squared(x, unit, with_density=True)
        lo = np.where(F < level, x, lo)
        hi = np.where(F >= level, x, hi)
        step = x - (F - level) / np.where(f > 0, f, np.inf)
        inside = (step >= lo) & (step <= hi)
        new = np.where(inside, step, 0.5 * (lo + hi))
        done = np.abs(new - x) <= _RTOL * x
        x = new
        if np.all(done):
            break
    r = np.sqrt(top * x)
    r = np.where(top > 0, r, 0.0)
    return float(r[0]) if single else r


__all__ = ["DEFAULT_QUANTILE", "check_level", "error_norm_cdf", "error_norm_quantile"]
