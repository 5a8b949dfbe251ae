"""Identification: the parameters of an identification model from measured targets.

:func:`identify` fits, by nonlinear least squares (``scipy.optimize.least_squares``, trust region
with exact linear algebra, iterated to convergence) on the applied model
(:class:`~robocal.models.AppliedModel`, :mod:`.residuals`):

1. each tracker station's frame, started from the closed-form fit of the measured targets to the
   nominal model's predictions (:func:`.frame_fit.fit_rigid_transform`: no initial guess);
2. the model's identified parameters, reduced once more on the data: a parameter the unknown
   tracker frame absorbs (the base frame's errors) is fixed at its nominal value and reported as
   dropped, with the reason (the same QR with column
   pivoting as the planner's reduction, :func:`robocal.models.identifiability.base_parameters`,
   on the measurement Jacobian with the frame columns projected out); a parameter the data do not
   determine otherwise raises :class:`~robocal.errors.UnidentifiableParameters`;
3. tool-point offsets for models without them (elasto-static).

``before`` is the fit of only the tracker frames and tool points (and a distance sensor's pivot) on
the nominal model; ``after`` the full fit. Standard deviations come from the Jacobian and the
residual variance, ``cov = s^2 (J^T J)^-1`` (J whitened by the scenario's noise, ``s`` =
``noise_ratio``, the residual standard deviation over sigma). Leave-one-experiment-out
cross-validation refits without each experiment by one Gauss-Newton step from the full solution with
the information matrix updated by the held-out rows (exact for a linear model; the folds move the
parameters by about their standard deviation, so the neglected curvature is of second order in the
noise), then predicts the held-out experiment with the nonlinear model. ``robust=True`` uses the
soft-L1 loss (quadratic within ``ROBUST_SCALE`` sigma) and weights the covariance and the folds with
its weights. The outlier report (:mod:`.outliers`) always comes from a robust fit: when least
squares shows suspicious points, a soft-L1 refit names them (least squares spreads a gross error
over its neighbours).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..models import AppliedModel, IdentificationModel
from ..models.identifiability import DroppedParameter
from .fit import (
    ROBUST_SCALE,
    IdentificationError,
    initial_frames,
    reduce_unknowns,
    robust_weights,
    solve,
    start_values,
)
from .outliers import Outlier, find_outliers, repeatability
from .residuals import ResidualModel
from .table import MeasurementTable
from .unmodelled import UnmodelledEstimate, covariance_parts, estimate_unmodelled
from .validation import cross_validation_errors, predicted_covariance

OUTLIER_K = 5.0
"""A measured point is an outlier when its 3-D residual exceeds this many sigma."""


@dataclass(frozen=True)
class FitStatistics:
    """Residual size over the measured points: RMS and max of the 3-D distance (m) per point
    (the absolute distance residual for a distance measurement)."""

    rms: float
    max: float


@dataclass(frozen=True)
class IdentifiedParameter:
    """An identified parameter: value and standard deviation in its unit."""

    name: str
    value: float
    std: float
    unit: str


@dataclass(frozen=True)
class Identification:
    """Outcome of :func:`identify` (SI units; see the module docstring).

    Attributes:
        applied: the identified robot and measurement.
        parameters: identified model parameters (and tool offsets), value and std.
        dropped: parameters fixed at nominal, with the reason.
        stations, frames: tracker station ids and ``transform_tracker_to_world`` of each.
        frame_std: standard deviation of each station's ``[tx, ty, tz, rx, ry, rz]`` (m, rad).
        before, after, cross_validated: residual statistics (cross_validated None if not run).
        point_errors: 3-D residual of every entry after the fit, m.
        noise_ratio: residual standard deviation / sigma; chi_square, dof, p_value: its test.
        correlations: the 10 strongest parameter correlations ``(a, b, rho)`` (tracker frame
            coordinates included), |rho| descending.
        outliers: suspicious points and why.
        repeatability: pooled per-coordinate std of repeated measurements (m) and the number of
            repeated groups, or None.
        predicted_rms_error, predicted_covariance: position accuracy of the working point now
            predicted at the test poses (m; m^2), or None without test poses: in the tracker's
            frame (where the part is registered) for models with geometric parameters; the
            compliances' share only for an elasto-static model (its plan assumes the geometry
            known). The total: the parameter error from the tracker's noise and from the
            unmodelled error at the calibration's poses, plus the accuracy floor (isotropic).
        predicted_noise_rms_error, predicted_unmodelled_rms_error: its parts, (s,) m, in
            quadrature (the unmodelled part includes the floor), as a plan's
            ``predicted.noise_rms_error`` / ``predicted.unmodelled_rms_error``.
        values: identified values of ``model.parameters`` (physical units; dropped ones nominal).
        tool_points: identified tool points, (k, 3), m, tool frame.
        seconds: wall time of the stages. sigma, sigma_rot: the noise the fit was whitened with.
        unmodelled: unmodelled_error and accuracy_floor estimated from the residuals and the
            cross-validation (:mod:`.unmodelled`).
    """

    model: IdentificationModel
    table: MeasurementTable
    applied: AppliedModel
    parameters: tuple[IdentifiedParameter, ...]
    dropped: tuple[DroppedParameter, ...]
    stations: tuple[str, ...]
    frames: tuple[pin.SE3, ...]
    frame_std: np.ndarray
    before: FitStatistics
    after: FitStatistics
    cross_validated: FitStatistics | None
    point_errors: np.ndarray
    noise_ratio: float
    chi_square: float
    dof: int
    p_value: float
    correlations: tuple[tuple[str, str, float], ...]
    outliers: tuple[Outlier, ...]
    repeatability: tuple[float, int] | None
    predicted_rms_error: np.ndarray | None
    predicted_covariance: np.ndarray | None
    values: np.ndarray = field(repr=False, default=None)
    tool_points: np.ndarray = field(repr=False, default=None)
    seconds: dict = field(default_factory=dict)
    sigma: float = 0.0
    sigma_rot: float | None = None
    unmodelled: UnmodelledEstimate | None = None
    predicted_noise_rms_error: np.ndarray | None = None
    predicted_unmodelled_rms_error: np.ndarray | None = None

    @property
    def predicted_max_rms_error(self) -> float | None:
        return None if self.predicted_rms_error is None else float(self.predicted_rms_error.max())


def _stats(errors: np.ndarray) -> FitStatistics:
    return FitStatistics(float(np.sqrt(np.mean(errors**2))), float(np.max(errors)))


def identify(model: IdentificationModel, table: MeasurementTable, sigma: float,
             sigma_rot: float | None = None, test_q=None, test_wrench_world=None,
             robust: bool = False, cross_validate: bool = True, outlier_k: float = OUTLIER_K,
             max_nfev: int = 100, workspace_reference: bool = True) -> Identification:
    from threadpoolctl import threadpool_limits

    from ..models.stations import robot_model

    model = robot_model(model)  # several stations: the frames are this fit's own unknowns
    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: 1 thread is faster
        return _identify(model, table, sigma, sigma_rot, test_q, test_wrench_world, robust,
                         cross_validate, outlier_k, max_nfev, workspace_reference)


def _identify(model, table, sigma, sigma_rot, test_q, test_wrench_world, robust, cross_validate,
              outlier_k, max_nfev, workspace_reference) -> Identification:
    import scipy.stats

    """Identify ``model``'s parameters and the tracker frame(s) from ``table`` (see module doc).

    Args:
        model: the scenario's identification model (its robot is the nominal one).
        table: measured targets (:func:`.measurements_file.read_measurements`).
        sigma: tracker position noise the plan assumed, m; sigma_rot: orientation noise, rad.
        test_q, test_wrench_world: test poses (s, n) and wrenches (s, 6) for the predicted accuracy.
        robust: soft-L1 loss instead of least squares.
        cross_validate: run leave-one-experiment-out cross-validation.
        outlier_k: threshold of the outlier report, in sigma.
        workspace_reference: refer unmodelled_error and accuracy_floor to poses spread over
            the joint ranges (:mod:`.unmodelled`); False: to the calibration's own poses.

    Raises:
        IdentificationError: fewer measured rows than unknowns, the wrong measurement kind, a
            station with targets on one line.
    """
    t_start = time.perf_counter()
    if table.kind != model.measurement.name:
        raise IdentificationError(f"the measurements are {table.kind} data, the model expects "
                                  f"{model.measurement.name} measurements")
    if list(table.joint_names) != list(model.robot.joint_names):
        raise IdentificationError(f"the measurements' joints {list(table.joint_names)} are not "
                                  f"the robot's {list(model.robot.joint_names)}")
    if table.kind == "pose" and not (sigma_rot and sigma_rot > 0):
        raise IdentificationError("pose measurements need sigma_rot (rad), the orientation noise")
    loss = "soft_l1" if robust else "linear"
    v0 = start_values(model)
    frames0 = initial_frames(model, table, v0)
    tool_offsets = not any(p.kind == "tool_point" for p in model.full_parameters)
    R = ResidualModel(model, table, sigma, sigma_rot, frames0, tool_offsets)
    theta0 = np.concatenate([np.zeros(R.n_frame), v0, np.zeros(R.n_tool)])
    f0, J0 = R.evaluate(theta0)
    unknowns = R.size - min(R.n_frame, 6)  # the frame absorbs at most 6 (the base frame)
    if len(f0) <= unknowns:
        raise IdentificationError(
            f"{len(table)} measured points give {len(f0)} rows for {unknowns} unknowns "
            f"({R.size - R.n_frame} parameters and {R.n_frame} tracker frame coordinates): "
            "measure more targets or experiments")
    free, dropped = reduce_unknowns(R, J0)
    seconds = {"setup": time.perf_counter() - t_start}
    # before: only the frames and the tool points on the nominal model
    t = time.perf_counter()
    is_tool = np.array([n.startswith(("tool_point", "pivot.")) for n in R.names])
    before_free = np.array([c for c in free if c < R.n_frame or is_tool[c]], dtype=int)
    theta_b, f_b, _, _ = solve(R, theta0, before_free, "linear", max_nfev)
    before = _stats(R.point_errors(f_b))
    theta, f, J, res = solve(R, theta_b, free, loss, max_nfev)
    if not res.success:
        raise IdentificationError(f"the least-squares fit did not converge: {res.message}")
    seconds["fit"] = time.perf_counter() - t
    w = robust_weights(f, loss)
    Jw, fw = J * np.sqrt(w)[:, None], f * np.sqrt(w)
    A = Jw.T @ Jw
    dof = len(f) - len(free)
    chi2 = float(fw @ fw)
    s2 = chi2 / dof
    try:
        A_inv = np.linalg.inv(A)
    except np.linalg.LinAlgError as err:  # pragma: no cover - excluded by the reduction
        raise IdentificationError("the information matrix of the fit is singular") from err
    cov = s2 * A_inv
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    d = np.where(std > 0, std, 1.0)
    corr = cov / np.outer(d, d)
    names = [R.names[c] for c in free]
    pairs = [(names[a], names[b], float(corr[a, b])) for a in range(len(free))
             for b in range(a + 1, len(free))]
    pairs.sort(key=lambda x: (-abs(x[2]), x[0], x[1]))
    point_errors = R.point_errors(f)
    t = time.perf_counter()
    cv_errors = (cross_validation_errors(R, theta, free, f, Jw, np.sqrt(w), A)
                 if cross_validate else None)
    cv = None if cv_errors is None else _stats(cv_errors)
    unmodelled = estimate_unmodelled(R, Jw, A, fw, cv_errors, sigma, repeatability(table),
                                     workspace_reference, R.frames(theta))
    seconds["cross_validation"] = time.perf_counter() - t
    applied = R.applied(theta)
    frames = R.frames(theta)
    outliers = find_outliers(R, f, applied, sigma, outlier_k)
    if outliers and not robust:
        # least squares spreads a gross error over its neighbours: name the outliers from a
        # robust refit (the reported parameters stay the least-squares ones)
        _, f_robust, _, _ = solve(R, theta, free, "soft_l1", max_nfev)
        outliers = find_outliers(R, f_robust, applied, sigma, outlier_k)
    params = []
    unit = {p.name: p.unit for p in model.parameters}
    for k, c in enumerate(free):
        if c >= R.n_frame:
            params.append(IdentifiedParameter(R.names[c], float(theta[c]), float(std[k]),
                                              unit.get(R.names[c], "m")))
    frame_std = np.zeros((len(frames), 6))
    for k, c in enumerate(free):
        if c < R.n_frame:
            frame_std[c // 6, c % 6] = std[k]
    pred_rms = pred_cov = pred_parts = None
    if test_q is not None:
        noise_cov, unmodelled_cov = covariance_parts(R, Jw, A, unmodelled, sigma)
        pred_noise = predicted_covariance(R, theta, free, noise_cov, test_q, test_wrench_world)
        pred_unmodelled = predicted_covariance(R, theta, free, unmodelled_cov, test_q,
                                               test_wrench_world)
        floor2 = (unmodelled.accuracy_floor or 0.0) ** 2
        pred_cov = pred_noise + pred_unmodelled + floor2 / 3 * np.eye(3)  # isotropic floor
        pred_rms = np.sqrt(np.trace(pred_cov, axis1=1, axis2=2))
        pred_parts = (np.sqrt(np.trace(pred_noise, axis1=1, axis2=2)),
                      np.sqrt(np.trace(pred_unmodelled, axis1=1, axis2=2) + floor2))
    seconds["total"] = time.perf_counter() - t_start
    _, v, _ = R.split(theta)
    return Identification(
        model, table, applied, tuple(params), tuple(dropped), R.stations, frames, frame_std,
        before, _stats(point_errors), cv, point_errors, float(np.sqrt(s2)), chi2, int(dof),
        float(scipy.stats.chi2.sf(chi2, dof)), tuple(pairs[:10]), outliers,
        repeatability(table), pred_rms, pred_cov, v.copy(), np.array(applied.robot.tool_points),
        seconds, float(sigma), sigma_rot, unmodelled, *(pred_parts or (None, None)))


__all__ = ["OUTLIER_K", "ROBUST_SCALE", "FitStatistics", "Identification", "IdentificationError",
           "IdentifiedParameter", "identify"]
