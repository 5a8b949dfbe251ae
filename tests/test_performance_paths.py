"""The fast paths of the planner (issue 13) against their definitions: the relaxation bound's
screened certificate (robocal/planning/bound.py), the mean screen's remove-then-add values and
cheap first bound (robocal/planning/screening.py), the entry-major small factorisations, and the
refinement's single model call for the rows and their derivatives (robocal/planning/refine.py)."""

from __future__ import annotations

import numpy as np
import pytest
from problems import (
    assert_screened_exchange_is_the_full_one,
    brute_force,
    paper_pool,
    paper_scenario,
    random_rows,
    random_test_rows,
    screen_swaps,
)
from threadpoolctl import threadpool_limits

from robocal.criteria import TestPose, TestPoseMean, entry_major, test_pose
from robocal.planning import bound, screening
from robocal.planning.exchange import exchange, greedy_start


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_blas():
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _psd(p, rank, seed):
    X = np.random.default_rng(seed).normal(size=(p, rank))
    return X @ X.T


def _forms(rows, A):
    return np.einsum("crp,pq,crq->c", rows, A, rows)


# -- the bound's blocked products and certificate screen ----------------------------------------

def test_blocked_products_are_the_direct_ones(monkeypatch):
    """q_c = trace(B_c A B_c^T) and M(w) = sum_c w_c B_c^T B_c by blocks (several, on threads):
    equal to the direct sums, and the same bits for any number of workers."""
    monkeypatch.setattr(bound, "ACTIVE_BLOCK", 7)
    rows = random_rows(50, 3, 5, 1)
    w = np.random.default_rng(2).random(50)
    A = _psd(5, 5, 3)
    flat = rows.reshape(-1, 5)
    q1 = bound.quadratic_forms(flat, A, 3)
    np.testing.assert_allclose(q1, _forms(rows, A), rtol=1e-12)
    M1 = bound.weighted_information(flat, w, 3)
    np.testing.assert_allclose(M1, np.einsum("c,crp,crq->pq", w, rows, rows), rtol=1e-12)
    np.testing.assert_array_equal(bound.quadratic_forms(flat, A, 3, workers=3), q1)
    np.testing.assert_array_equal(bound.weighted_information(flat, w, 3, workers=3), M1)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("shift", [1e-3, 0.3, 5.0])
def test_certificate_screen_bounds_and_selects_the_m_largest(seed, shift):
    """Against a reference A0, every q_c(A) is below its screen bound, and the screened sum of
    the m largest q_c equals the sum over the whole pool (near and far from the reference, with
    a low-rank reference as C_lambda can be)."""
    N, r, p, m = 300, 3, 6, 7
    rows = random_rows(N, r, p, seed)
    A0 = _psd(p, 4, seed + 10)  # singular reference: only the beta term bounds its null space
    A = A0 + shift * _psd(p, p, seed + 20) / p
    scr = bound.CertificateScreen(rows)
    np.testing.assert_allclose(scr.reference(A0), _forms(rows, A0), rtol=1e-12)
    exact = _forms(rows, A)
    assert np.all(scr.upper_bounds(A) >= exact * (1 - 1e-12))
    for active in (np.sort(np.random.default_rng(seed).choice(N, 40, replace=False)),
                   np.sort(np.argsort(-exact)[:40])):  # any active set; the support's
        before = scr.computed
        got = scr.largest_sum(A, active, exact[active], m)
        assert got == pytest.approx(np.sort(exact)[-m:].sum(), rel=1e-12)
    if shift == 1e-3:  # close to the reference: few candidates beside the support evaluated
        assert scr.computed - before < N // 4


def _bound_cases():
    out = []
    for seed in range(3):
        out.append((f"random-{seed}", random_rows(60, 2, 4, seed), random_test_rows(6, 3, 4, seed)))
    rows, G = paper_pool(4, 3, seed=0, nodes=11)
    out.append(("paper", rows, G))
    return out


BOUND_CASES = _bound_cases()


@pytest.mark.parametrize("m", [2, 3, 5])
@pytest.mark.parametrize("case", range(len(BOUND_CASES)), ids=[c[0] for c in BOUND_CASES])
def test_screened_bound_is_the_full_bound(case, m, monkeypatch):
    """The screened certificate (forced on small pools, several blocks) gives a bound within the
    tolerance of the full certificate's, valid (below the exact optimum where brute force is
    cheap), and the same bits with one or three workers."""
    _, rows, G = BOUND_CASES[case]
    monkeypatch.setattr(bound, "ACTIVE_BLOCK", 16)
    monkeypatch.setattr(bound, "GRADIENT_BLOCK", 16)
    full = bound.relaxation_bound(rows, G, m, screen=False)
    fast = bound.relaxation_bound(rows, G, m, screen=True)
    assert fast.lower_bound > 0
    assert fast.lower_bound == pytest.approx(full.lower_bound, rel=3e-3)
    assert fast.relaxed_value >= fast.lower_bound
    if len(rows) <= 12:
        opt, _ = brute_force(rows, TestPose(G), m)
        assert fast.lower_bound <= opt * (1 + 1e-12)
    threads = bound.relaxation_bound(rows, G, m, screen=True, workers=3)
    assert threads.lower_bound == fast.lower_bound and threads.iterations == fast.iterations
    np.testing.assert_array_equal(threads.weights, fast.weights)


def test_screened_certificate_at_every_iterate_is_the_full_one():
    """At any stopping point the screened certificate equals the full one for the same iterate:
    stopped after k iterations with the same trajectory up to rounding, the bounds agree."""
    rows, G = random_rows(80, 2, 4, 7), random_test_rows(5, 3, 4, 7)
    for k in (1, 11, 31, 101):
        a = bound.relaxation_bound(rows, G, 3, iterations=k, tolerance=0.0, screen=False)
        b = bound.relaxation_bound(rows, G, 3, iterations=k, tolerance=0.0, screen=True)
        assert b.lower_bound == pytest.approx(a.lower_bound, rel=1e-9, abs=1e-300)


# -- entry-major small matrices ---------------------------------------------------------------

def test_entry_major_factorisations():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(50, 4, 9))
    S = np.eye(4) + X @ X.transpose(0, 2, 1)
    St = entry_major.soa(S)
    L, ok = entry_major.cholesky_soa(St)
    assert ok.all()
    np.testing.assert_allclose(L.transpose(2, 0, 1), np.linalg.cholesky(S), rtol=1e-12)
    Li = entry_major.lower_inverse_soa(L)
    np.testing.assert_allclose(Li.transpose(2, 0, 1), np.linalg.inv(np.linalg.cholesky(S)),
                               rtol=1e-10, atol=1e-12)
    Y = rng.normal(size=(50, 3, 9))
    np.testing.assert_allclose(entry_major.gram_soa(entry_major.soa(X), entry_major.soa(Y)),
                               entry_major.soa(X @ Y.transpose(0, 2, 1)), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(entry_major.row_grams_soa(X, X, symmetric=True),
                               entry_major.soa(X @ X.transpose(0, 2, 1)), rtol=1e-12)
    bad = S.copy()
    bad[3] = -np.eye(4)
    assert not entry_major.cholesky_soa(entry_major.soa(bad))[1][3]


@pytest.mark.parametrize("r", [1, 3, 6])
def test_entry_major_forward_substitution_solves_each_candidate(r):
    """``lower_solve_rows``: L_c^-1 B_c for every candidate, against a dense solve, laid out by
    row of the result."""
    rng = np.random.default_rng(r)
    X = rng.normal(size=(40, r, r + 2))
    L = np.linalg.cholesky(np.eye(r) + X @ X.transpose(0, 2, 1))
    B = rng.normal(size=(40, r, 7))
    Y = entry_major.lower_solve_rows(entry_major.soa(L), B)
    assert Y.shape == (r, 40, 7)
    np.testing.assert_allclose(Y.transpose(1, 0, 2), np.linalg.solve(L, B), rtol=1e-12,
                               atol=1e-12)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_row_max_is_numpys_max(k):
    """The screens' column-at-a-time max over a few test poses: numpy's row max, -inf and NaN
    included."""
    v = np.random.default_rng(k).normal(size=(40, k))
    v[3, 0], v[5, -1], v[7] = np.nan, -np.inf, -np.inf
    np.testing.assert_array_equal(entry_major.row_max(v), v.max(axis=1))


# -- the mean screen ------------------------------------------------------------------------------

def _mean_criteria(G):
    lam = np.random.default_rng(5).dirichlet(np.ones(len(G)))
    return [TestPoseMean(G), TestPoseMean(G, weights=lam)]


@pytest.mark.parametrize("prefilter", [False, True])
@pytest.mark.parametrize("m", [2, 4, 8])
def test_mean_screen_values_and_first_bound(m, prefilter, monkeypatch):
    """At every position: the remove-then-add values equal the exact values of the swaps (every
    candidate without the first bound; with it, every candidate that can beat the current value),
    and every bound is below the exact value. m = 2 (m r = p) takes the add-then-remove path."""
    monkeypatch.setattr(screening, "MEAN_PREFILTER_POOL", 0 if prefilter else 10**9)
    monkeypatch.setattr(screening, "BLOCK", 16)
    rows, G = random_rows(120, 3, 6, m), random_test_rows(10, 3, 6, m + 1)
    design = greedy_start(rows, m, np.random.default_rng(0))
    for crit in _mean_criteria(G):
        for exact, lb, value in screen_swaps(crit, rows, design):
            near = np.isfinite(exact) & ((exact < value) if prefilter else True)
            np.testing.assert_allclose(lb[near], exact[near], rtol=5e-8)  # the 1e-8 margin


@pytest.mark.parametrize("m", [3, 6])
def test_mean_screen_with_first_bound_gives_the_full_exchange(m, monkeypatch):
    """Same designs and values as every candidate evaluated, one or three threads."""
    monkeypatch.setattr(screening, "MEAN_PREFILTER_POOL", 0)
    monkeypatch.setattr(screening, "BLOCK", 32)
    rows, G = random_rows(250, 3, 6, 20 + m), random_test_rows(15, 3, 6, 21 + m)
    assert_screened_exchange_is_the_full_one(rows, _mean_criteria(G), m)


@pytest.mark.parametrize("m", [3, 6])
def test_mean_screen_rank_deficient_weights_and_near_ties(m, monkeypatch):
    """A weighted mean whose C has rank 3 < p (one test pose of nonzero weight: the parts'
    generalized eigenvalues of (C, M) are zero up to rounding) on a pool with exact and near
    duplicates (1e-12 apart, ties in value): every bound is below every swap's exact value, and
    the screened exchange is the full one."""
    monkeypatch.setattr(screening, "MEAN_PREFILTER_POOL", 0)
    monkeypatch.setattr(screening, "BLOCK", 32)
    rows = random_rows(120, 3, 6, 40 + m)
    rows = np.concatenate([rows, rows[:20], rows[:20] * (1 + 1e-12)])
    lam = np.zeros(6)
    lam[2] = 1.0
    crit = TestPoseMean(random_test_rows(6, 3, 6, 41 + m), weights=lam)
    design = greedy_start(rows, m, np.random.default_rng(0))
    assert len(screen_swaps(crit, rows, design)) == m  # each position's bounds checked there
    assert_screened_exchange_is_the_full_one(rows, [crit], m)


# -- refinement rows ------------------------------------------------------------------------------

def test_refine_rows_in_one_call_are_the_separate_rows():
    """One model call for the design's rows, the shifted configurations and the unit forces
    gives the rows of each computed by itself (the same bits), and the q derivatives match
    central differences of the model's rows; the force derivatives are exact (rows affine)."""
    from robocal.criteria import whiten
    from robocal.planning.refine import FD_STEP, _Design

    problem = paper_scenario(5).problem
    model = problem.model
    rng = np.random.default_rng(3)
    m, F = 4, 100.0
    q = model.robot.random_configurations(m, rng)
    u = rng.normal(size=(m, 3)) * 0.3
    d = _Design(model, problem.row_sigma, m, F)
    x = np.concatenate([q, u], axis=1).ravel()
    B, dB = d.rows_and_derivatives(x)
    w = np.zeros((m, 6))
    w[:, :3] = u * F

    def rows(qq, ww):
        return whiten(model.rows(qq, ww), problem.row_sigma, model.column_scale)

    np.testing.assert_array_equal(B, rows(q, w))
    n = model.robot.dof
    for k in range(n):
        e = np.zeros(n)
        e[k] = FD_STEP
        fd = (rows(q + e, w) - rows(q - e, w)) / (2 * FD_STEP)
        np.testing.assert_allclose(dB[:, k], fd, rtol=1e-9, atol=1e-12 * np.abs(fd).max())
    for a in range(3):  # B is affine in the force: d B / d u_a = F (B(e_a) - B(0))
        unit = np.zeros((m, 6))
        unit[:, a] = F
        exact = rows(q, unit) - rows(q, np.zeros((m, 6)))
        np.testing.assert_allclose(dB[:, n + a], exact, rtol=1e-12, atol=1e-15)
    d.row_mask = np.array([[True, False]] * m)[:, : B.shape[1]] if B.shape[1] <= 2 else \
        (np.arange(B.shape[1])[None] % 2 == 0).repeat(m, axis=0)
    Bm, dBm = d.rows_and_derivatives(x)
    np.testing.assert_array_equal(Bm, B * d.row_mask[:, :, None])
    np.testing.assert_array_equal(dBm, dB * d.row_mask[:, None, :, None])


# -- threads in the dense exchange --------------------------------------------------------------

@pytest.mark.parametrize("name", ["D", "A", "test-pose", "E"])
def test_dense_exchange_on_threads_is_the_serial_one(name, monkeypatch):
    """Every candidate evaluated (no screen) on three threads over fixed chunks: the same design
    and value as one thread, for candidate-wise criteria and for a criterion (E) whose additions
    screen the whole pool (then not split)."""
    from robocal.criteria import base, get_criterion
    from robocal.planning import exchange as exchange_module

    monkeypatch.setattr(base, "CHUNK", 64)
    monkeypatch.setattr(exchange_module, "CHUNK", 64)
    rows, G = random_rows(400, 3, 6, 31), random_test_rows(8, 3, 6, 32)
    crit = get_criterion(name).bind(G)
    start = greedy_start(rows, 5, np.random.default_rng(2))
    one = exchange(rows, crit, start, screen=False)
    three = exchange(rows, crit, start, screen=False, workers=3)
    assert one.design == three.design and one.value == three.value
    assert exchange_module._candidatewise(crit) == (name != "E")


# -- the test-pose additions with many test poses ---------------------------------------------

@pytest.mark.parametrize("r0", [2, 3])
def test_many_test_pose_additions_direct_and_the_same_bits_on_any_subset(r0):
    """More test poses than the small-matrix path takes (s > 64): the sub-blocked values equal
    the direct recomputation, and any subset of the pool (sizes around the sub-block) gets the
    same bits as in the whole pool (the screened exchange evaluates subsets)."""
    rows, G = random_rows(200, 3, 6, 31), random_test_rows(70, r0, 6, 32)
    crit = TestPose(G)
    M = np.einsum("crp,crq->pq", rows[:4], rows[:4])
    full = crit.additions(M, rows)
    np.testing.assert_allclose(full, crit.additions(M, rows, naive=True), rtol=1e-9)
    rng = np.random.default_rng(33)
    for size in (1, 63, 64, 65, 130):
        idx = np.sort(rng.choice(len(rows), size, replace=False))
        np.testing.assert_array_equal(crit.additions(M, rows[idx]), full[idx])


@pytest.mark.parametrize("words", [1, 20_000, 10**9])
def test_many_test_pose_additions_do_not_depend_on_the_sub_block(words, monkeypatch):
    """The sub-block (8 to 64 candidates, from the words its product may hold) changes only the
    work: the same bits for the fewest, an intermediate and the most candidates per block."""
    rows, G = random_rows(150, 3, 6, 41), random_test_rows(90, 3, 6, 42)
    crit = TestPose(G)
    M = np.einsum("crp,crq->pq", rows[:4], rows[:4])
    full = crit.additions(M, rows)
    monkeypatch.setattr(test_pose, "SUB_BLOCK_WORDS", words)
    assert test_pose.sub_block(3, 3, 90) == {1: 8, 20_000: 24, 10**9: 64}[words]
    np.testing.assert_array_equal(crit.additions(M, rows), full)
