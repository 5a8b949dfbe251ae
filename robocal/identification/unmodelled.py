"""Estimating ``unmodelled_error`` and ``accuracy_floor`` from one calibration's residuals and
cross-validation (see :mod:`robocal.unmodelled_error` for what they mean in the predictions).

What the model cannot express is a function of the pose, d(q) (link sag, gear and encoder
errors...): the same at every repeat of a target, different from pose to pose. Over poses it acts
like noise of variance u^2 per measured coordinate (``unmodelled_error``), and at a new pose it is
an error of mean square f^2 = E|d|^2 (``accuracy_floor``, 3-D) that no parameter value removes.
With the fit's whitened Jacobian ``Jw`` (rows whitened by the scenario's sigma), ``C = (Jw^T
Jw)^-1`` and the hat matrix ``H = Jw C Jw^T``:

* **the tracker's scatter** r: the pooled scatter of repeated measurements of a target when the
  table has repeats; else the scenario's sigma, but not above the residual scatter (without repeats
  the data cannot tell the tracker's noise from pose-to-pose errors).
* **unmodelled_error** u (m per coordinate): the residuals ``e = (I - H) eps`` of the position rows
  P have, exactly for a linear fit, ``E|P e|^2 = tr(P (I-H) D0 (I-H) P) + u^2/sigma^2 tr(P (I-H) B
  (I-H) P)``, D0 the whitened noise variance of each row (``r^2/sigma^2`` on position rows, 1 on
  orientation rows), B the correlation of d (1 between the repeats of one target's coordinate: d
  does not change between repeats, so the fit absorbs a repeated error more than a white one).
  Both traces, and their share per experiment, cost O(rows x unknowns^2). Solved for u^2; for
  positions without repeats this is ``s^2 - r^2`` with ``s^2 = chi^2/dof sigma^2``.
* **accuracy_floor** f (m, 3-D RMS at a pose): leave-one-experiment-out (exact for the linearised
  fit: the one Gauss-Newton step of :func:`.validation.cross_validation_errors`), each held-out
  point misses by noise (k r^2, k measured coordinates), by the fold's propagated estimation error
  (``sigma^2 tr(P_e J_e C_e M_-e C_e J_e^T P_e)``, ``C_e`` the fold's inverse information and
  ``M_-e`` the covariance of its whitened data, noise and d) and by d at that pose: what remains,
  averaged over the experiments and scaled by 3/k, is f^2.
* **workspace reference**: u^2 and f^2 are means over the calibration's poses, and |d(q)|^2
  varies several-fold between poses (an arm at full reach sags most): 30 random poses give f with
  some 10-15 % scatter. The tool point's sensitivity to joint errors, ``g(q) = |dp/dq|_F^2``, is
  known at every pose and follows |d|^2 (correlation 0.65-0.8 on the simulated FANUC): the
  regression estimator ``mean(y) - beta (mean(g) - g_ref)`` (beta >= 0 fitted over the
  experiments, g_ref the mean of g over ``REFERENCE_POSES`` configurations drawn uniformly inside
  the joint limits) removes that share of the scatter and refers both values to poses spread over
  the joint ranges (a property of the robot, which is what robot.toml stores) instead of to the
  calibration's own poses. Only when those poses could be a sample of the joint ranges
  (``REFERENCE_Z``): planned poses all at full reach, or all folded, keep their own mean (on the
  simulated FANUC f is 0.15 mm at the 30 most extended of 300 random poses, 0.05 mm at the 30
  most folded, 0.10 mm over the joint ranges: one number per robot is a simplification).
* **joint errors of known form** (:mod:`.joint_errors`; with cross-validation, the workspace
  reference, position or pose measurements and enough rows): both ways above see d only at the
  calibration's poses and only the part the fit does not absorb there, and both vary from one
  set of 30 poses to the next (on the simulated FANUC and ABB: f at the poses against f over the
  joint ranges, sd 9-10 %; the share of d the fit absorbs at them, invisible in its residuals,
  another 7 %; with the next calibration's own scatter, 7 % and 5 %, that put 2-3 of 30
  predictions outside 25 %). Most of d on an arm is joint sag under the links' weight and
  once-per-turn joint errors, whose shape in the pose is known: fitted with the model's unknowns
  (one linear step), their sizes give their error at every reference pose after what the model
  absorbs there, ``x^T Q x - tr(Q cov x)``; the rest is the hat-corrected scatter of that
  extended fit (3 u_rem^2, referred as above). Then ``accuracy_floor`` is f, ``unmodelled_error``
  f / sqrt(3), both with a jackknife standard error over the experiments (each fold refitted).
  Against the truth's own floor (scripts/bench_unmodelled.py --oracle, 30 seeds) it is then
  1.00 sd 0.058 on the simulated FANUC, 0.97 sd 0.052 on the ABB (sd 0.11 and 0.13 before).
  Errors of other forms (bench ``--variant``: a twice-per-turn error, gear backlash flipping with
  the sign of the gravity torque, link expansion drifting from pose to pose; 30 seeds each, a
  tenth to a half of f^2 at realistic sizes) are caught by the rest and by what the terms absorb
  of them: f against the truth's own 0.96-1.01, sd 0.05-0.09, next calibration within 25 % in 29
  or 30 of 30 (the route without the terms: 27-30). Where such an error is most of d and is no
  smooth function of the pose (thermal drift, 40-57 % of f^2) the terms gain nothing: sd 0.13 as
  without them. With the calibration's poses all extended (not a sample of the joint ranges) the
  rest is not referred to the workspace: f is 10-12 % high when a twice-per-turn error is large.

Standard errors treat the experiments as the sample (so they include the pose-to-pose scatter,
not only the noise): u^2's is a jackknife over the experiments (each fold refitted by one
Gauss-Newton step with its own hat matrix: how much the fit absorbs of d changes with the poses
too; the scatter of the per-experiment terms alone understated it 1.5-fold), f^2's the scatter of
its per-experiment terms (regression residuals); with the fitted joint errors, a jackknife of
the whole estimate. Against the truth's own unmodelled error on 30 simulated robots the errors
of f are, in stated standard errors, mean -0.06 sd 0.78 (FANUC) and -0.66 sd 1.00 (ABB)
(scripts/bench_unmodelled.py --oracle; 1.13 RMS on the FANUC before the fitted joint errors).
``significant``: u^2 above twice its standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .joint_errors import fit_joint_errors

REFERENCE_POSES = 512
"""Configurations (uniform inside the joint limits, seed 0) the workspace reference is taken over."""

REFERENCE_Z = 3.0
"""The workspace reference applies when the calibration's mean sensitivity is within this many
standard errors of the reference mean (its poses could be a sample of the joint ranges); else
the values are for poses like the calibration's (a regression does not extrapolate)."""


@dataclass(frozen=True)
class UnmodelledEstimate:
    """Estimated error terms (m) with their standard errors.

    Attributes:
        unmodelled_error, unmodelled_error_std: u and its standard error, m per coordinate.
        accuracy_floor, accuracy_floor_std: f and its standard error, m (None without
            cross-validation).
        residual_std: residual scatter per coordinate after the fit (position rows), m.
        repeatability: the tracker's scatter used, m; from_repeats: measured from repeats.
        significant: the residuals exceed the repeatability beyond their uncertainty.
        experiments: the number of experiments the estimate is a mean over.
        workspace: the values refer to poses spread over the joint ranges (the workspace
            reference of the module docstring was applied).
        fit_unmodelled_error: u at this calibration's own poses (no workspace reference): what
            drives this fit's parameter error (:func:`covariance_parts`), m.
        joint_error_floor: the share of the floor from the fitted joint errors of known form
            (:mod:`.joint_errors`), m, or None when they were not fitted; joint_error_terms:
            the terms fitted.
    """

    unmodelled_error: float
    unmodelled_error_std: float
    accuracy_floor: float | None
    accuracy_floor_std: float | None
    residual_std: float
    repeatability: float
    from_repeats: bool
    significant: bool
    experiments: int = 0
    workspace: bool = False
    fit_unmodelled_error: float = 0.0
    joint_error_floor: float | None = None
    joint_error_terms: tuple[str, ...] = ()


def _root(value: float, std: float) -> tuple[float, float]:
    """sqrt of an estimate of a square (clipped at 0) and its standard error."""
    x = math.sqrt(max(value, 0.0))
    return x, (std / (2 * x) if x > 0 else math.sqrt(max(std, 0.0)))


def sensitivity(robot, q: np.ndarray) -> np.ndarray:
    """g(q) = mean over the tool points of |d p / d q|_F^2 (position part), (N,), m^2/rad^2."""
    from ..models.kinematics import chain_kinematics

    J = chain_kinematics(robot, np.atleast_2d(q)).point_jacobian_world[:, :, :3, :]
    return np.einsum("nkij,nkij->n", J, J) / J.shape[1]


def _regression_mean(y: np.ndarray, g: np.ndarray | None, g_ref: float | None
                     ) -> tuple[float, float, bool]:
    """Mean of y (per-experiment terms) and its standard error; with g, the regression
    estimator referred to g_ref (beta >= 0; module docstring)."""
    n = len(y)
    if n < 2:
        return float(np.mean(y)), 0.0, False
    plain, plain_std = float(np.mean(y)), float(np.std(y, ddof=1) / math.sqrt(n))
    if g is None or n < 4 or np.ptp(g) <= 0 or abs(float(g.mean()) - g_ref) > \
            REFERENCE_Z * float(np.std(g, ddof=1)) / math.sqrt(n):
        return plain, plain_std, False  # not a sample of the joint ranges: no extrapolation
    gc = g - g.mean()
    beta = max(float(gc @ (y - plain) / (gc @ gc)), 0.0)
    value = plain - beta * (float(g.mean()) - g_ref)
    rest = y - beta * gc
    return value, float(np.sqrt(np.sum((rest - rest.mean()) ** 2) / (n - 2) / n)), True


def estimate_unmodelled(R, Jw: np.ndarray, A: np.ndarray, fw: np.ndarray,
                        cv_errors: np.ndarray | None, sigma: float,
                        repeatability: tuple[float, int] | None, workspace: bool = True,
                        frames=None) -> UnmodelledEstimate:
    """The estimate (module docstring).

    Args:
        R: the fit's :class:`~robocal.identification.residuals.ResidualModel`.
        Jw: Jacobian of the free unknowns whitened by sigma (robust weights applied), (rows, u);
            A = Jw^T Jw. fw: the whitened (weighted) residuals, (rows,).
        cv_errors: leave-one-experiment-out error of every entry in experiment order, m
            (3-D; |distance| for a distance measurement; None: not run).
        sigma: the scenario's tracker noise, m. repeatability: (std m, groups) or None.
        workspace: refer the values to poses spread over the joint ranges (module docstring).
        frames: each station's ``transform_tracker_to_world`` at the fit (position and pose
            measurements): with them, cross-validation and ``workspace``, the floor comes from
            the joint errors of known form fitted to the residuals (:mod:`.joint_errors`).
    """
    table = R.table
    rows = R.rows_per_entry
    k = 1 if table.kind == "distance" else 3
    pos, group, D1, Sg = _structure(R, Jw, 1.0)
    C = np.linalg.inv(A)
    h = np.einsum("iu,uv,iv->i", Jw, C, Jw)         # leverages
    ss_p = float(np.sum(fw[pos] ** 2))
    dof_p = float(np.sum(pos)) - float(np.sum(h[pos]))
    residual2 = sigma**2 * ss_p / max(dof_p, 1e-12)
    if repeatability is not None:
        rep = float(repeatability[0])
    else:
        rep = min(float(sigma), math.sqrt(residual2))
    D0 = np.where(pos, (rep / sigma) ** 2, D1)
    M0 = Jw.T @ (D0[:, None] * Jw)
    Mb = Sg.T @ Sg
    a, b = _expected_squares(Jw, C, D0, pos, group, Sg)
    entry_exp = np.array(table.experiment, dtype=object)  # each entry's experiment
    experiment = np.repeat(entry_exp, rows)  # each row's
    ids = table.experiments
    Y = np.array([np.sum((fw**2 - a)[pos & (experiment == x)]) for x in ids]) * sigma**2
    B = np.array([np.sum(b[pos & (experiment == x)]) for x in ids])
    g = g_ref = q_ref = None
    if workspace and len(ids) >= 4:
        robot = R.model.robot
        first = [int(np.flatnonzero(entry_exp == x)[0]) for x in ids]
        g = sensitivity(robot, table.q[first])
        q_ref = robot.random_configurations(REFERENCE_POSES, np.random.default_rng(0))
        g_ref = float(np.mean(sensitivity(robot, q_ref)))
    # u^2 = sum Y / sum B as a mean of per-experiment terms (ratio estimator)
    u2_plain = float(np.sum(Y) / np.sum(B)) if np.sum(B) > 0 else 0.0
    terms = (Y - u2_plain * B) / np.mean(B) + u2_plain
    u2, u2_std, used = _regression_mean(terms, g, g_ref)
    # the standard error: a jackknife over experiments (each fold refitted by one Gauss-Newton
    # step, its own hat matrix), which also counts how much the fit absorbs of d varying with
    # the poses; the workspace regression scales it by the variance it removes
    jack = _jackknife_u2(Jw, A, fw, pos, group, D0, Sg, experiment, ids, sigma)
    if jack is not None and len(terms) > 1:
        plain_std = float(np.std(terms, ddof=1) / math.sqrt(len(terms)))
        u2_std = jack * (u2_std / plain_std if plain_std > 0 else 1.0)
    u, u_std = _root(u2, u2_std)
    significant = u2_plain > 2 * max(jack if jack is not None else u2_std, 1e-300)
    floor = floor_std = None
    joint = (None, ())
    if cv_errors is not None:
        u2_fold = max(u2_plain, 0.0) / sigma**2  # d at these poses drives the folds' error
        rest, keep, start = [], [], 0
        for x in ids:
            entries = np.flatnonzero(entry_exp == x)
            err = cv_errors[start : start + len(entries)]
            start += len(entries)
            idx = (entries[:, None] * rows + np.arange(rows)).ravel()
            Je, pe = Jw[idx], pos[idx]
            groups_e = np.unique(group[idx][pe])
            M = (M0 - Je.T @ (D0[idx][:, None] * Je)
                 + u2_fold * (Mb - Sg[groups_e].T @ Sg[groups_e]))
            try:  # a fold that does not identify every unknown says nothing: left out
                Lc = np.linalg.cholesky(A - Je.T @ Je)
            except np.linalg.LinAlgError:
                keep.append(False)
                continue
            Wp = np.linalg.solve(Lc.T, np.linalg.solve(Lc, Je[pe].T)).T   # J_e C_e
            propagated = sigma**2 * float(np.einsum("iu,uv,iv->", Wp, M, Wp))
            keep.append(bool(np.all(np.isfinite(err))))
            if keep[-1]:
                rest.append((float(np.mean(err**2)) - k * rep**2 - propagated / len(entries))
                            * 3.0 / k)
        kept = np.array(keep)
        f2, f2_std, used_f = (_regression_mean(np.array(rest), None if g is None else g[kept],
                                               g_ref) if rest else (0.0, 0.0, False))
        used = used and used_f
        fit = None
        if q_ref is not None and frames is not None and table.kind != "distance":
            fit = fit_joint_errors(R, Jw, fw, frames, sigma, D0, pos, group, experiment, ids,
                                   q_ref, g, g_ref)
        if fit is not None:  # the floor from the fitted joint errors; u^2 = f^2 / 3 there
            f2, f2_std, used = fit.floor2, fit.floor2_std, True
            u, u_std = _root(f2 / 3, f2_std / 3)
            joint = (math.sqrt(max(fit.terms_floor2, 0.0)), fit.names)
        floor, floor_std = _root(f2, f2_std)
    return UnmodelledEstimate(u, u_std, floor, floor_std, math.sqrt(residual2), rep,
                              repeatability is not None, bool(significant), len(ids),
                              bool(used), math.sqrt(max(u2_plain, 0.0)), *joint)


def _expected_squares(Jw, C, D0, pos, group, Sg) -> tuple[np.ndarray, np.ndarray]:
    """Per row of a fit (Jacobian Jw, C its inverse information): E e_i^2 of its residual from the
    noise (``diag((I-H) D0 (I-H))``) and per unit u^2/sigma^2 (``diag((I-H) B (I-H))``, position
    rows; module docstring)."""
    W = Jw @ C
    h = np.sum(W * Jw, axis=1)
    a = D0 * (1 - 2 * h) + np.sum((W @ (Jw.T @ (D0[:, None] * Jw))) * W, axis=1)
    cross = np.zeros(len(Jw))
    cross[pos] = np.sum(W[pos] * Sg[group[pos]], axis=1)
    b = 1 - 2 * cross + np.sum((W @ (Sg.T @ Sg)) * W, axis=1)
    return a, b


def _jackknife_u2(Jw, A, fw, pos, group, D0, Sg, experiment, ids, sigma) -> float | None:
    """Jackknife standard error of u^2 over the experiments (None with fewer than 3 folds)."""
    gradient = Jw.T @ fw
    values = []
    for x in ids:
        out = experiment == x
        keep = ~out
        Je = Jw[out]
        try:
            Lc = np.linalg.cholesky(A - Je.T @ Je)
        except np.linalg.LinAlgError:
            continue
        Ce = scipy.linalg.cho_solve((Lc, True), np.eye(len(A)))
        step = Ce @ (Je.T @ fw[out] - gradient)
        Jf = Jw[keep]
        ff = fw[keep] + Jf @ step
        Sf = Sg.copy()
        Sf[np.unique(group[out & pos])] = 0.0
        a, b = _expected_squares(Jf, Ce, D0[keep], pos[keep], group[keep], Sf)
        pf = pos[keep]
        if np.sum(b[pf]) > 0:
            values.append(sigma**2 * float(np.sum((ff**2 - a)[pf]) / np.sum(b[pf])))
    n = len(values)
    if n < 3:
        return None
    v = np.array(values)
    return float(np.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))


def covariance_parts(R, Jw: np.ndarray, A: np.ndarray, est: UnmodelledEstimate, sigma: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """This fit's parameter covariance split into the tracker's noise (``C M0 C``) and the
    unmodelled error at its poses (``u^2/sigma^2 C Mb C``, u = ``est.fit_unmodelled_error``),
    free unknowns, whitened units as ``noise_ratio^2 A^-1`` (module docstring)."""
    pos, group, D0, Sg = _structure(R, Jw, (est.repeatability / sigma) ** 2)
    C = np.linalg.inv(A)
    noise = C @ (Jw.T @ (D0[:, None] * Jw)) @ C
    unmodelled = (est.fit_unmodelled_error / sigma) ** 2 * (C @ (Sg.T @ Sg) @ C)
    return noise, unmodelled


def _structure(R, Jw: np.ndarray, rho: float):
    """Position-row mask, the d group of each position row (-1 elsewhere), D0 and the group
    sums of Jw's rows."""
    table = R.table
    rows, E = R.rows_per_entry, len(table)
    k = 1 if table.kind == "distance" else 3
    pos = np.zeros((E, rows), dtype=bool)
    pos[:, :k] = True
    pos = pos.ravel()
    key: dict = {}
    group = np.full(len(pos), -1)
    for e in range(E):
        for c in range(k):
            group[e * rows + c] = key.setdefault(
                (table.experiment[e], int(table.target[e]), table.station[e], c), len(key))
    Sg = np.zeros((len(key), Jw.shape[1]))
    np.add.at(Sg, group[pos], Jw[pos])
    return pos, group, np.where(pos, rho, 1.0), Sg


def _term_kinds(names) -> str:
    kinds = [text for keys, text in ((("sag.",), "sag under the links' weight"),
                                     (("sin1.", "cos1."), "once-per-turn joint errors"))
             if any(n.startswith(keys) for n in names)]
    return " and ".join(kinds)


def describe_estimate(est: UnmodelledEstimate) -> list[str]:
    """Lines of the printed report."""
    where = ("measured repeatability" if est.from_repeats else "the scenario's sigma (no "
             "repeated measurements)")
    over = ("poses spread over the joint ranges" if est.workspace else
            "poses like the calibration's")
    lines = [f"unmodelled error: {est.unmodelled_error * 1e3:.4f} +- "
             f"{est.unmodelled_error_std * 1e3:.4f} mm per coordinate (residual scatter "
             f"{est.residual_std * 1e3:.4f} mm against {where} {est.repeatability * 1e3:.4f} mm)"]
    if est.accuracy_floor is not None and est.joint_error_floor is not None:
        lines.append(f"accuracy floor: {est.accuracy_floor * 1e3:.4f} +- "
                     f"{est.accuracy_floor_std * 1e3:.4f} mm RMS at a pose, of which "
                     f"{est.joint_error_floor * 1e3:.4f} mm from joint errors of known form "
                     f"fitted to the residuals ({_term_kinds(est.joint_error_terms)}), the rest "
                     "from the residual scatter left beyond them")
    elif est.accuracy_floor is not None:
        lines.append(f"accuracy floor: {est.accuracy_floor * 1e3:.4f} +- "
                     f"{est.accuracy_floor_std * 1e3:.4f} mm RMS at a pose (held-out error "
                     "left after propagating noise and estimation error)")
    lines.append(f"  both for {over}; the +- is the scatter of a mean over "
                 f"{est.experiments} experiments (poses differ: a new calibration's figure "
                 "varies by about that much)")
    if est.significant:
        lines.append("the data show errors the model does not have (gravity sag, gear or "
                     "encoder errors, temperature...): the residuals exceed the tracker's "
                     "scatter. robot.toml carries unmodelled_error and accuracy_floor, so the "
                     "next plan for this robot predicts them")
    else:
        lines.append("the residuals are consistent with the tracker's noise: no error beyond "
                     "the model is visible in these data")
    return lines


__all__ = ["REFERENCE_POSES", "UnmodelledEstimate", "covariance_parts", "describe_estimate",
           "estimate_unmodelled", "sensitivity"]
