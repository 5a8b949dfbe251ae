"""Virtual calibration: :func:`simulate` runs many trials of a plan and compares with its prediction.

Each trial (:mod:`.trial`) draws a true robot, measures the plan on it, identifies it with the code
of ``robocal identify`` and records the position error of the working point at every test pose,
after calibration and before. Over the trials, per test pose:

* ``empirical_rms_error``: sqrt of the mean squared error norm, m, against the plan's
  ``predicted_rms_error`` (sqrt(eta_j), from the same experiments and noise, with the problem's
  ``unmodelled_error`` and ``accuracy_floor`` (:mod:`robocal.unmodelled_error`; its parts
  ``predicted_noise_rms_error`` and ``predicted_unmodelled_rms_error``); with repeated
  measurements the tracker's noise averages, ``sigma / sqrt(repeats)``, the unmodelled error not);
* ``empirical_quantile_error``: the ``quantile`` (0.95) sample quantile of the error norm, m,
  against ``predicted_quantile_error`` (exact for the predicted Gaussian error,
  :mod:`robocal.quantile`);
* ``before_rms_error``: the RMS error of the nominal robot, m (see :mod:`.trial`).

The Monte-Carlo uncertainty of an empirical RMS over N trials is about
``RMS / sqrt(2 N)`` (``empirical_rms_stderr``, from the sample). Trials are independent and seeded
by ``(seed, trial)``: the result does not depend on the executor, the number of workers or a
Dask cluster (:mod:`.dispatch`). The work is estimated before it starts (:mod:`.budget`).

Several tracker stations (a :class:`~robocal.models.stations.StationModel` problem, k >= 2
``[[tracker]]``): every trial draws the frames of stations 2..k (the ``station_frame`` source,
on by default; a source with ``min_stations`` above the problem's stations is left out), measures
each target from the stations that see it (the problem's ``line_of_sight``, as the plan), fits
every station's frame, and the prediction is the multi-station one (``robocal evaluate``'s: the
station frame parameters, the visible rows only). One station with a line of sight that hides
a target at some experiment: the trials leave that target out there and the prediction counts
only the targets measured, as the plan (:func:`~robocal.simulation.stations.trial_visibility`);
one station that sees every target, or no tracker: every target of every experiment.

The true robots carry what the error sources draw: with ``link_sag`` or ``joint_periodic``
(errors no identification model has) the empirical error shows what the model cannot express,
and a plan's ``unmodelled_error`` / ``accuracy_floor`` say how much of it the prediction
expects.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInput
from ..quantile import DEFAULT_QUANTILE, check_level, error_norm_quantile
from .settings import SimulationSettings
from .trial import TrialSetup
from .truth import reference_model


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of :func:`simulate` (SI units; see the module docstring).

    Attributes:
        quantile: the quantile level. trials, seed, repeats: what was run.
        sources: ``(name, settings)`` of each error source drawn (not those that need more
            tracker stations than the problem has).
        model_kind: the identification model.
        predicted_rms_error, predicted_quantile_error: (s,) m, from the plan's covariance
            (with its unmodelled_error and accuracy_floor).
        empirical_rms_error, empirical_quantile_error, empirical_rms_stderr: (s,) m.
        before_rms_error, before_quantile_error: (s,) m, the nominal robot.
        error_norm, before_norm: (trials, s) error norms after and before calibration, m.
        noise_ratio: (trials,) residual standard deviation / sigma of each fit.
        warnings: what the plan's model does not express (see :mod:`robocal.planning.unmodelled`).
        seconds: wall time.
        predicted_noise_rms_error, predicted_unmodelled_rms_error: (s,) m, the parts of
            predicted_rms_error (in quadrature) from the tracker's noise and from what the model
            cannot express (:mod:`robocal.unmodelled_error`).
        predicted_covariance: (s, 3, 3) m^2, the predicted error covariance at each test pose.
        unmodelled_error, accuracy_floor: the values the prediction used, m.
    """

    quantile: float
    trials: int
    seed: int
    repeats: int
    sources: tuple[tuple[str, dict], ...]
    model_kind: str
    predicted_rms_error: np.ndarray
    predicted_quantile_error: np.ndarray
    empirical_rms_error: np.ndarray
    empirical_quantile_error: np.ndarray
    empirical_rms_stderr: np.ndarray
    before_rms_error: np.ndarray
    before_quantile_error: np.ndarray
    error_norm: np.ndarray = field(repr=False)
    before_norm: np.ndarray = field(repr=False)
    noise_ratio: np.ndarray = field(repr=False)
    warnings: tuple[str, ...] = ()
    seconds: float = 0.0
    predicted_noise_rms_error: np.ndarray | None = field(default=None, repr=False)
    predicted_unmodelled_rms_error: np.ndarray | None = field(default=None, repr=False)
    predicted_covariance: np.ndarray | None = field(default=None, repr=False)
    unmodelled_error: float = 0.0
    accuracy_floor: float = 0.0

    @property
    def rms_ratio(self) -> np.ndarray:
        """empirical / predicted RMS error at each test pose."""
        return self.empirical_rms_error / self.predicted_rms_error

    @property
    def quantile_ratio(self) -> np.ndarray:
        """empirical / predicted quantile error at each test pose."""
        return self.empirical_quantile_error / self.predicted_quantile_error


def simulate(problem, q, wrench_world=None, settings: SimulationSettings | None = None,
             quantile: float | None = None, executor: Executor | None = None,
             progress=None, seed: int | None = None) -> SimulationResult:
    """Virtual calibration of the experiments ``(q, wrench_world)`` of a plan.

    Args:
        problem: the plan's :class:`~robocal.Problem` (model, noise, test poses):
            ``scenario.problem``, or :func:`robocal.simulation.problem_from_plan` of a plan file.
        q: experiment configurations (m, n), rad or m; wrench_world: (m, 6), N and N·m
            (None: zeros).
        settings: trials, repeats, error sources and sizes (default: 100 trials, every default
            source at its default size).
        quantile: the level (default: ``problem.quantile`` if it has one, else 0.95).
        executor: where the trials run (:mod:`.dispatch`): None (here), a
            ``concurrent.futures`` executor (threads, processes, ``client.get_executor()``) or a
            Dask ``distributed.Client`` (the setup is scattered to the workers once).
        progress: optional ``progress(stage, done, total)``: stage ``"trials"``, from 0 to the
            number of trials.
        seed: seed of every draw (default: ``settings.seed``, else 0).

    Raises:
        UnidentifiableParameters / IdentificationError: the experiments do not identify the model.
    """
    from ..planning.unmodelled import unmodelled_effects
    from .budget import simulation_budget
    from .dispatch import chunk_size, executor_workers, run_chunks

    t0 = time.perf_counter()
    settings = settings or SimulationSettings()
    level = check_level(quantile if quantile is not None
                        else getattr(problem, "quantile", DEFAULT_QUANTILE))
    seed = int(seed if seed is not None else (settings.seed or 0))
    from ..models.stations import robot_model
    from .stations import problem_stations, trial_visibility

    model = robot_model(problem.model)  # the robot's model; the stations' frames: below
    stations_xyz = problem_stations(problem)
    stations = 1 if stations_xyz is None else len(stations_xyz)
    sources = tuple(s for s in settings.sources if s.min_stations <= stations)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    w = np.zeros((len(q), 6)) if wrench_world is None else np.atleast_2d(
        np.asarray(wrench_world, dtype=float))
    if not model.uses_wrench:
        w = np.zeros_like(w)
    u = float(getattr(problem, "unmodelled_error", 0.0) or 0.0)
    f = float(getattr(problem, "accuracy_floor", 0.0) or 0.0)
    visible = trial_visibility(problem, q)  # None: every target of every experiment
    if visible is not None and not visible[:, 0].any():
        raise InvalidInput("tracker station 1 sees no target at these experiments: the "
                           "errors are taken in its frame" if stations > 1 else
                           "the tracker sees no target at these experiments")
    cov, noise_rms, unmodelled_rms = _prediction(
        problem.model, q, w, problem, u, f, settings.repeats,
        None if visible is None else problem.line_of_sight)
    setup = TrialSetup(model, reference_model(model), sources, q, w, problem.test_q,
                       problem.test_wrench_world, problem.sigma, problem.sigma_rot,
                       settings.repeats, seed, stations_xyz, visible)
    n = settings.trials
    budget = simulation_budget(model, q, n, settings.repeats, len(problem.test_q), visible)
    size = chunk_size(budget, executor_workers(executor))
    chunks = [list(range(a, min(n, a + size))) for a in range(0, n, size)]
    report = progress or (lambda *a: None)
    results = run_chunks(setup, chunks, executor, lambda done, total: report("trials", done,
                                                                             total))
    after = np.array([np.linalg.norm(r.after, axis=1) for r in results])
    before = np.array([np.linalg.norm(r.before, axis=1) for r in results])
    if not np.all(np.isfinite(after)):
        raise InvalidInput("a simulated identification gave non-finite errors")
    emp_rms = np.sqrt(np.mean(after**2, axis=0))
    # delta method: std of the mean square / (2 RMS sqrt(N))
    stderr = np.std(after**2, axis=0, ddof=1) / (2 * np.maximum(emp_rms, 1e-300) * math.sqrt(n))
    warnings = tuple(e.message for e in unmodelled_effects(problem))
    out = SimulationResult(
        level, n, seed, settings.repeats,
        tuple((s.name, s.settings()) for s in sources), model.kind,
        np.sqrt(np.trace(cov, axis1=1, axis2=2)), np.atleast_1d(error_norm_quantile(cov, level)),
        emp_rms, np.quantile(after, level, axis=0), stderr,
        np.sqrt(np.mean(before**2, axis=0)), np.quantile(before, level, axis=0),
        after, before, np.array([r.noise_ratio for r in results]), warnings,
        time.perf_counter() - t0, noise_rms, unmodelled_rms, cov, u, f)
    for a in (out.predicted_rms_error, out.predicted_quantile_error, out.empirical_rms_error,
              out.empirical_quantile_error, out.empirical_rms_stderr, out.before_rms_error,
              out.before_quantile_error, out.error_norm, out.before_norm, out.noise_ratio,
              out.predicted_noise_rms_error, out.predicted_unmodelled_rms_error,
              out.predicted_covariance):
        a.setflags(write=False)
    return out


def _prediction(model, q, w, problem, u: float, f: float, repeats: int, line_of_sight=None):
    """The predicted covariance (s, 3, 3) m^2 and its noise and unmodelled RMS parts (s,) m.

    ``repeats`` measurements of a target average the tracker's noise, not what the model cannot
    express (the same at every repeat of a pose): the plan is evaluated with
    ``sigma / sqrt(repeats)`` and the same ``unmodelled_error`` and ``accuracy_floor``. Without
    either (u = f = 0) this is the classic covariance divided by ``repeats``, computed as
    before (the same bytes). ``line_of_sight`` (several stations, or one that hides a target):
    the rows no station sees are not measured (:func:`robocal.evaluate`).
    """
    from ..evaluation import evaluate

    if not (u or f):
        ev = evaluate(model, q, w, problem.test_q, problem.test_wrench_world, problem.sigma,
                      problem.sigma_rot, line_of_sight=line_of_sight)
        cov = np.asarray(ev.covariance) / repeats
        return cov, np.sqrt(np.trace(cov, axis1=1, axis2=2)), np.zeros(len(cov))
    scale = 1.0 / math.sqrt(repeats)
    sigma_rot = None if problem.sigma_rot is None else problem.sigma_rot * scale
    ev = evaluate(model, q, w, problem.test_q, problem.test_wrench_world, problem.sigma * scale,
                  sigma_rot, line_of_sight=line_of_sight, unmodelled_error=u,
                  accuracy_floor=f)
    return (np.array(ev.covariance), np.array(ev.noise_rms_error),
            np.array(ev.unmodelled_rms_error))


__all__ = ["SimulationResult", "simulate"]
