"""Named small planning problems with known answers (in the spirit of qpsolvers' tests/problems.py).

Each builder is seeded and returns plain arrays, so tests can recompute every value directly:

- :func:`random_rows`: synthetic scaled, whitened candidate rows ``B~_c`` (N, r, p).
- :func:`paper_scenario`: the reference paper's 2-link example (Section 5) as shipped in
  ``scripts/examples``; :data:`PAPER` holds its Table 4 (max RMS error, mm).
- :func:`paper_pool`: a small candidate pool of that example and its scaled test rows.
- :func:`brute_force`: the exact optimum of a criterion over all m-subsets of a pool.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import itertools
import signal
import sys
from pathlib import Path

import numpy as np

from robocal.planning.candidates import build_pool
from robocal.planning.exchange import information
from robocal.scenario import load_scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "scripts" / "examples"

PAPER = {
    # Table 4 of the reference paper: max over the 61 nodes of sqrt(eta_E^p), mm
    ("test-pose", 1): 0.137,
    ("test-pose", 5): 0.055,
    ("D", 1): 0.170,
    ("D", 5): 0.069,
    ("E", 1): 0.240,
    ("E", 5): 0.121,
}


def paper_scenario(experiments: int):
    """The paper's scenario with 1 or 5 experiments (``paper_2r_one`` / ``paper_2r_five``)."""
    name = {1: "paper_2r_one.toml", 5: "paper_2r_five.toml"}[experiments]
    return load_scenario(EXAMPLES / name)


def paper_pool(configurations: int, force_directions: int, seed: int, nodes: int | None = None):
    """(rows, test_rows) of a small pool for the paper's example.

    Rows and test rows are divided by one common factor so that the test-pose values are O(1)
    (the test-pose objective is invariant to the design only up to that factor: eta -> eta / c^2
    for rows -> c rows, which leaves every comparison in the tests unchanged).

    Args:
        nodes: keep only this many of the 61 test poses, evenly spread (None: all).
    """
    scenario = paper_scenario(5)
    problem = scenario.problem
    G = problem.scaled_test_rows()
    if nodes is not None:
        G = G[np.linspace(0, len(G) - 1, nodes).round().astype(int)]
    pool = build_pool(problem.model, configurations, force_directions, 100.0, problem.row_sigma,
                      np.random.default_rng(seed))
    rows = np.array(pool.rows)
    c = np.sqrt(np.mean(np.einsum("crp,crp->c", rows, rows)))
    g = np.sqrt(np.mean(np.einsum("srp,srp->s", G, G)))
    return rows / c, np.array(G) / g


PLANAR_REFLECTORS = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]
"""Three reflectors on the planar arm's tool: enough rows per pose for small exact searches."""


def planar_reflector_problem(seed: int = 1):
    """The planar arm with three reflectors, its geometric position model and 4 random test
    poses: (robot, model, problem)."""
    import robocal
    from robocal.measurements import get_measurement
    from robocal.models import build_model

    robot = robocal.load_robot("planar2r", None, PLANAR_REFLECTORS)
    model = build_model(robot, "geometric", get_measurement("position"), 0, 1.0)
    rng = np.random.default_rng(seed)
    tq = robot.lower + (robot.upper - robot.lower) * rng.random((4, robot.dof))
    return robot, model, robocal.Problem(model, 1e-4, tq, np.zeros((4, 6)))


def planar_pool_rows(setup, N: int, seed: int):
    """N random configurations of :func:`planar_reflector_problem`'s arm and their rows."""
    robot, model, problem = setup
    rng = np.random.default_rng(seed)
    cand = robot.lower + (robot.upper - robot.lower) * rng.random((N, robot.dof))
    pool = build_pool(model, 0, 1, 1.0, problem.row_sigma, np.random.default_rng(0),
                      candidates=cand)
    return cand, pool.rows


def random_rows(N: int, r: int, p: int, seed: int) -> np.ndarray:
    """N synthetic candidates of r rows and p columns with unequal column scales."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(N, r, p)) * np.exp(0.5 * rng.normal(size=p))


def random_test_rows(s: int, r0: int, p: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(s, r0, p))


def brute_force(rows: np.ndarray, criterion, m: int) -> tuple[float, tuple[int, ...]]:
    """min over all m-subsets of distinct candidates of ``criterion.value`` and its argmin."""
    best, arg = np.inf, ()
    for design in itertools.combinations(range(len(rows)), m):
        v = criterion.value(information(rows, design))
        if v < best:
            best, arg = v, design
    return float(best), arg


def screen_swaps(crit, rows: np.ndarray, design) -> list:
    """``(exact, lower, value)`` at each position of ``design`` for ``crit``'s exchange screen:
    the exact criterion value of every swap (M - B_i^T B_i + B_c^T B_c, brute force), the
    screen's lower bounds and the design's value, with ``finite`` swaps checked to be bounded
    from below (the screen's contract)."""
    M = rows[list(design)].reshape(-1, rows.shape[-1])
    M = M.T @ M
    scr = crit.screen(rows)
    scr.refresh(M)
    value = crit.value(M)
    out = []
    for i in design:
        M_minus = M - rows[i].T @ rows[i]
        exact = np.array([crit.value(M_minus + rows[c].T @ rows[c]) for c in range(len(rows))])
        lower = scr.lower_bounds(i, value)
        finite = np.isfinite(exact)
        assert np.all(lower[finite] <= exact[finite] * (1 + 1e-12)), crit.name
        out.append((exact, lower, value))
    return out


def assert_screened_exchange_is_the_full_one(rows: np.ndarray, criteria, m: int) -> None:
    """For each criterion: the screened exchange (one and three threads) gives the design and
    value of the exchange that evaluates every candidate, from the same greedy start."""
    from robocal.planning.exchange import exchange, greedy_start

    for crit in criteria:
        start = greedy_start(rows, m, np.random.default_rng(m))
        full = exchange(rows, crit, start, screen=False)
        for workers in (1, 3):
            fast = exchange(rows, crit, start, workers=workers)
            assert fast.design == full.design and fast.value == full.value, (crit.name, workers)


class TtyBuffer(io.StringIO):
    """A text buffer that says it is a terminal (the progress bars draw only on one)."""

    def isatty(self):
        return True


@contextlib.contextmanager
def launcher_restored():
    """Run in-process calls of the launcher (:func:`robocal._launch.main`), then give the caller
    its own SIGINT/SIGTERM/SIGHUP handlers back and reset the launcher's state."""
    from robocal import _launch

    names = ("SIGINT", "SIGTERM", "SIGHUP")
    handlers = {s: signal.getsignal(s) for s in (getattr(signal, n) for n in names
                                                 if hasattr(signal, n))}
    try:
        yield
    finally:
        for s, handler in handlers.items():
            signal.signal(s, handler)
        _launch._state.update(phase="import", signalled=0)


def load_script(name: str):
    """The module of ``scripts/NAME.py`` (a benchmark whose problems or experiment a test
    shares), imported once."""
    if name in sys.modules:
        return sys.modules[name]
    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module

