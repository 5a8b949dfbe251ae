"""Evaluate a set of calibration experiments against test poses: every performance measure.

Each criterion of :data:`robocal.criteria.CRITERIA` reports its measure on the scaled, whitened
information matrix (:meth:`robocal.criteria.Criterion.report`); the observability indices O2..O5
and each constraint's margin at every experiment are added. With a laser tracker
(``line_of_sight``) the rows of the targets it does not see are zero
(:mod:`robocal.planning.visibility`); the clearance and the visibility of each experiment are
reported (``cell``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cell.report import CellReport, cell_report
from .checks import check_matrix, check_positive
from .criteria import (
    CRITERIA,
    check_identified,
    information_matrix,
    observability_indices,
    singular_values,
    test_pose_covariances,
    whiten,
)
from .errors import InvalidInput
from .models import IdentificationModel
from .planning.visibility import mask_rows
from .unmodelled_error import check_error_terms, noise_fraction, row_sigma, split_error


@dataclass(frozen=True)
class Evaluation:
    """Every measure of one plan.

    Attributes:
        eta: expected squared position error of the working point at each test pose, m^2 (eq. 12).
        rms_error: sqrt(eta), m.
        max_rms_error: the largest rms_error, m (sqrt of eq. 15).
        covariance: position error covariance at each test pose, (s, 3, 3), m^2.
        criteria: ``test-pose`` (max eta, m^2), ``max_rms_error`` (m), ``test-pose-mean`` (mean
            eta, m^2), ``D``, ``A``, ``E``, ``condition``, ``O1``..``O5`` (on the scaled, whitened
            matrix, see :mod:`robocal.criteria`): one entry per criterion of
            :data:`robocal.criteria.CRITERIA` and more.
        parameters: names of the identified parameters.
        constraint_margins: each constraint's margin at every experiment, by constraint name,
            (m,) arrays in m or rad (negative: the experiment violates it).
        cell: collision clearance and tracker visibility of each experiment
            (:class:`robocal.cell.report.CellReport`), None without collision constraint and
            tracker; rows of targets the tracker does not see were left out of every measure.
        noise_rms_error, unmodelled_rms_error: the parts of rms_error from the tracker's noise
            and from what the model cannot express (its propagation through the
            identification and the accuracy floor), (s,) m; ``rms_error`` is their quadrature
            sum (:mod:`robocal.unmodelled_error`). eta, rms_error and covariance include the
            floor (isotropic); ``criteria`` are the design's measures without it.
        unmodelled_error, accuracy_floor: the values used, m.
    """

    eta: np.ndarray
    rms_error: np.ndarray
    max_rms_error: float
    covariance: np.ndarray
    criteria: dict[str, float] = field(default_factory=dict)
    parameters: tuple[str, ...] = ()
    constraint_margins: dict[str, np.ndarray] = field(default_factory=dict)
    cell: CellReport | None = None
    noise_rms_error: np.ndarray | None = None
    unmodelled_rms_error: np.ndarray | None = None
    unmodelled_error: float = 0.0
    accuracy_floor: float = 0.0
    _quantiles: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def quantile_error(self, level: float = 0.95) -> np.ndarray:
        """The ``level`` quantile of the position error norm at each test pose, (s,) m: the
        radius the working point's error stays within with that probability, exact for the
        predicted Gaussian error (:mod:`robocal.quantile`). Computed once per level (the plan
        file and the printed summary both ask), on one BLAS thread so that its bits do not
        depend on the machine's core count; a read-only array."""
        level = float(level)
        if level not in self._quantiles:
            from threadpoolctl import threadpool_limits

            from .quantile import error_norm_quantile

            with threadpool_limits(limits=1, user_api="blas"):
                q = np.atleast_1d(error_norm_quantile(self.covariance, level))
            q.flags.writeable = False
            self._quantiles[level] = q
        return self._quantiles[level]


def experiment_rows(model: IdentificationModel, q, wrench_world) -> np.ndarray:
    """Checked experiment rows B_i, shape (m, rows, p)."""
    q = check_matrix(q, model.robot.dof, "experiment configurations")
    if wrench_world is None:
        wrench_world = np.zeros((len(q), 6))
    w = check_matrix(wrench_world, 6, "experiment wrenches", rows=len(q))
    return model.rows(q, w)


def evaluate(model: IdentificationModel, q, wrench_world, test_q, test_wrench_world,
             sigma: float, sigma_rot: float | None = None, constraints=(),
             robot=None, line_of_sight=None, unmodelled_error: float = 0.0,
             accuracy_floor: float = 0.0) -> Evaluation:
    """All measures of the experiments (q, wrench_world) for the test poses.

    Args:
        model: identification model.
        q: experiment configurations, (m, n), rad or m.
        wrench_world: wrench applied in each experiment, (m, 6), N and N·m (None: zeros).
        test_q: test pose configurations, (s, n).
        test_wrench_world: machining wrench at each test pose, (s, 6) (None: zeros).
        sigma: tracker position noise, m. sigma_rot: orientation noise, rad (pose measurement).
        constraints: :class:`~robocal.constraints.Constraint` objects whose margin at each
            experiment is reported (``constraint_margins``).
        robot: the robot the constraints are evaluated on (default: the model's).
        line_of_sight: the tracker (:class:`robocal.cell.LineOfSight`): the rows of the targets
            no station sees at an experiment are zero (not measured).
        unmodelled_error, accuracy_floor: what the model cannot express, m
            (:mod:`robocal.unmodelled_error`; default 0).

    Raises:
        UnidentifiableParameters: the experiments do not identify some parameters.
    """
    sigma = check_positive(sigma, "sigma (m)")
    if sigma_rot is not None:
        sigma_rot = check_positive(sigma_rot, "sigma_rot (rad)")
    q = check_matrix(q, model.robot.dof, "experiment configurations")
    for i, qi in enumerate(q):  # InvalidInput naming the experiment and the joint
        model.robot.check_q(qi, f"experiments[{i}].q", within_limits=True)
    rows = experiment_rows(model, q, wrench_world)
    on = model.robot if robot is None else robot
    q_array = np.asarray(q, dtype=float)
    cell = cell_report(constraints, line_of_sight, on, q_array)
    if cell is not None and cell.visibility is not None:
        rows = mask_rows(rows, cell.visibility.visible, getattr(model, "per_station", False))
    test_q = check_matrix(test_q, model.robot.dof, "test pose configurations")
    if len(test_q) == 0:
        raise InvalidInput("at least one test pose is needed")
    if test_wrench_world is None:
        test_wrench_world = np.zeros((len(test_q), 6))
    tw = check_matrix(test_wrench_world, 6, "test pose wrenches", rows=len(test_q))
    scale = model.column_scale
    check_error_terms(unmodelled_error, accuracy_floor)
    Bs = whiten(rows, row_sigma(model, sigma, sigma_rot, unmodelled_error), scale)
    M = information_matrix(Bs)
    L = check_identified(M, model.parameter_names)
    G = model.test_rows(test_q, tw) / scale
    cov = test_pose_covariances(L, G)
    eta = np.trace(cov, axis1=1, axis2=2)
    rms = np.sqrt(eta)
    crit: dict[str, float] = {}
    for cls in CRITERIA.values():
        crit.update(cls().bind(G).report(M, len(rows)))
    for name, value in observability_indices(singular_values(M), len(rows)).items():
        crit.setdefault(name, value)
    margins = {}
    if constraints:
        q_checked = check_matrix(q_array, model.robot.dof, "experiment configurations")
        for c in constraints:
            margin = np.array(c.margin(on, q_checked), dtype=float)
            margin.setflags(write=False)
            margins[c.name] = margin
    split = split_error(L, Bs, noise_fraction(model, sigma, sigma_rot, unmodelled_error), G,
                        accuracy_floor)
    if accuracy_floor:  # isotropic floor: trace grows by accuracy_floor^2
        cov = cov + split.floor / 3.0 * np.eye(3)[None]
        eta = np.trace(cov, axis1=1, axis2=2)
        rms = np.sqrt(eta)
    noise_rms, unmodelled_rms = split.noise_rms_error, split.unmodelled_rms_error
    if not (unmodelled_error or accuracy_floor):  # all noise: exactly the classic prediction
        noise_rms, unmodelled_rms = rms.copy(), np.zeros_like(rms)
    for arr in (eta, rms, cov, noise_rms, unmodelled_rms):
        arr.setflags(write=False)
    return Evaluation(eta, rms, float(rms.max()), cov, crit, model.parameter_names, margins,
                      cell, noise_rms, unmodelled_rms, float(unmodelled_error),
                      float(accuracy_floor))
