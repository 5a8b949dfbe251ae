"""What a virtual calibration will take, estimated before it starts: trials x experiments.

A trial's time is mostly the identification's residual evaluations (some 10-15 per fit, each
through every experiment's deflection and point Jacobians) plus the true and identified working
points at the test poses. :func:`simulation_budget` models it as::

    seconds per trial = T_TRIAL + T_ROW * R * n * (1 + 0.1 (repeats - 1)) + T_TEST * s * n

(R measured rows of one repeat of the m experiments, n joints, s test poses), with rates fitted
to single trials of the shipped examples (2R arm to the KR 270 on its track, 0.08-0.22 s each)
on a 2-core machine with one BLAS thread. R counts what a trial measures
(:func:`~robocal.simulation.stations.trial_visibility`): ``m * r`` (r rows per experiment, every
target) with one station that sees every target; with several stations the rows of every
(station, target) pair seen, with one station that hides targets those of the targets seen
(r / t rows per target). The figures are the order of magnitude, not a promise; they size the
executor tasks (:mod:`.dispatch`) and feed the progress bar.
"""

from __future__ import annotations

from dataclasses import dataclass

T_TRIAL = 0.06
"""Fixed seconds per trial (drawing the truth, the fit's set-up, the registration)."""
T_ROW = 1.2e-4
"""Seconds per experiment row and joint (the fit's residual evaluations)."""
T_TEST = 2.9e-4
"""Seconds per test pose and joint (true and identified working points)."""


@dataclass(frozen=True)
class SimulationBudget:
    """The size of a virtual calibration.

    Attributes:
        trials: true robots drawn, each measured and identified.
        experiments, rows, repeats: m, the rows an experiment gives from one station (every
            target), the repeats.
        joints, test_poses: n and s.
        seconds_per_trial: estimated seconds of one trial on one core.
        measured_rows: R, the rows one repeat of the m experiments measures (every station's
            rows of the targets it sees); None: ``m * rows``.
    """

    trials: int
    experiments: int
    rows: int
    repeats: int
    joints: int
    test_poses: int
    seconds_per_trial: float
    measured_rows: int | None = None

    @property
    def total_rows(self) -> int:
        """R: the measured rows of one repeat of every experiment."""
        return self.experiments * self.rows if self.measured_rows is None else self.measured_rows

    @property
    def seconds(self) -> float:
        """Estimated seconds of the whole run on one core."""
        return self.trials * self.seconds_per_trial

    def wall_seconds(self, workers: int = 1) -> float:
        """Estimated wall time on ``workers`` cores (perfect sharing: the trials are
        independent), s."""
        return self.trials / max(1, workers) * self.seconds_per_trial if self.trials else 0.0

    def describe(self, workers: int = 1) -> str:
        """One line for people."""
        line = (f"{self.trials} trials x {self.experiments} experiments ({self.total_rows} rows"
                f"{f' x {self.repeats} repeats' if self.repeats > 1 else ''}, {self.joints} "
                f"joints, {self.test_poses} test poses): ~{self.seconds:.0f} s of one core")
        if workers > 1:
            line += f", ~{self.wall_seconds(workers):.0f} s on {workers} workers"
        return line


def simulation_budget(model, q, trials: int, repeats: int, test_poses: int,
                      visible=None) -> SimulationBudget:
    """The estimate of ``trials`` trials of the experiments ``q`` ((m, n), rad or m) with
    ``model`` (the robot's identification model: its rows per experiment) and ``test_poses``
    test poses; ``visible``: what a trial measures, (m, k, t) bool per experiment, station and
    target (:func:`~robocal.simulation.stations.trial_visibility`), None: every target of every
    experiment from one station.

    Raises:
        InvalidInput: ``visible`` is not (m, k, t) with t targets that split the rows.
    """
    import numpy as np

    from ..errors import InvalidInput

    q = np.atleast_2d(np.asarray(q, dtype=float))
    m, n = q.shape
    rows = int(model.rows(q[:1], np.zeros((1, 6))).shape[1]) if m else 0
    measured = None
    if visible is not None:
        seen = np.asarray(visible, dtype=bool)
        if seen.ndim != 3 or len(seen) != m or (seen.shape[2] and rows % seen.shape[2]):
            raise InvalidInput(f"visible must be (experiments, stations, targets) with "
                               f"{m} experiments and targets that split {rows} rows, got "
                               f"shape {seen.shape}")
        measured = int(np.count_nonzero(seen)) * (rows // max(seen.shape[2], 1))
    total = m * rows if measured is None else measured
    per_trial = (T_TRIAL + T_ROW * total * n * (1 + 0.1 * (repeats - 1))
                 + T_TEST * test_poses * n)
    return SimulationBudget(int(trials), int(m), rows, int(repeats), int(n), int(test_poses),
                            float(per_trial), measured)


__all__ = ["SimulationBudget", "T_ROW", "T_TEST", "T_TRIAL", "simulation_budget"]
