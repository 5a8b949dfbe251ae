"""Joint errors of known form that a model may lack, fitted to a calibration's residuals.

Two effects make most of what a rigid geometric model cannot express on an industrial arm, and
both are joint errors whose shape in the pose is known (only their sizes are not):

* **sag under the links' weight**: joint j bends by ``c_j tau_j(q)`` (``tau`` the joint loads of
  the arm's weight, :class:`~robocal.models.gravity.GravityTorques`, N·m or N; ``c_j`` rad/(N·m)
  or m/N), largest at full reach;
* **once-per-turn errors** of each revolute joint (gear run-out, encoder eccentricity):
  ``a_j sin q_j + b_j cos q_j`` (rad; a geometric model has the constant offset only).

Each term moves the measured point by ``J_j(q) x_j(q)`` times its size (``J_j`` the tool point's
world-aligned Jacobian column of joint j, m/rad or m/m): the columns of :func:`basis`, (N, 3,
terms) m per unit size. :mod:`.unmodelled` appends them, whitened and in the tracker frame
(:func:`fit_rows`), to the fit's Jacobian: the sizes they take on the residuals tell how large
these errors are everywhere in the workspace (:func:`workspace_columns`: the columns at the
reference poses with what the model and the tracker frame absorb there taken out), not only at
the calibration's poses. A term the model already has (a combined model with ``gravity``: the
sag) or the poses cannot tell from the model's parameters is left out (:func:`independent`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.gravity import GravityTorques, arm_mass
from ..models.kinematics import chain_kinematics, skew

NEGLIGIBLE = 1e-4
"""A term whose column is this small against the largest of its kind is left out."""

RANK_TOLERANCE = 1e-2
"""A term is kept when the part of its (unit-RMS) column outside the span of the model's columns
and of the terms kept before it is at least this large (relative)."""


def terms(robot) -> tuple[str, ...]:
    """Names of the terms, in column order: ``sag.<joint>`` for each joint the arm's weight loads
    (none when the URDF has no masses), ``sin1.<joint>``, ``cos1.<joint>`` for each revolute one."""
    return tuple(_columns(robot, np.zeros((0, robot.dof)))[1])


def basis(robot, q: np.ndarray, target: np.ndarray | None = None) -> np.ndarray:
    """Displacement of tool point ``target`` (default 0) per unit size of each term at the
    configurations ``q`` (N, n), world axes: (N, 3, terms), m per rad/(N·m), m/N or rad."""
    return _columns(robot, np.atleast_2d(q), target)[0]


def _columns(robot, q, target=None):
    n = robot.dof
    names, shapes = [], []
    if arm_mass(robot) > 0:
        scale = np.max(np.abs(GravityTorques.of(robot).load(
            robot.random_configurations(64, np.random.default_rng(0)))), axis=0)
        for j in range(n):
            if scale[j] > 1e-9 * max(float(scale.max()), 1e-300):
                names.append(f"sag.{robot.joint_names[j]}")
                shapes.append(("sag", j))
    for j, kind in enumerate(robot.joint_kinds):
        if kind != "prismatic":
            names += [f"sin1.{robot.joint_names[j]}", f"cos1.{robot.joint_names[j]}"]
            shapes += [("sin", j), ("cos", j)]
    if len(q) == 0:
        return np.zeros((0, 3, len(names))), names
    kin = chain_kinematics(robot, q)
    t = np.zeros(len(q), dtype=int) if target is None else np.asarray(target, dtype=int)
    J = kin.point_jacobian_world[np.arange(len(q)), t, :3, :]          # (N, 3, n)
    tau = GravityTorques.of(robot).load(q) if any(s == "sag" for s, _ in shapes) else None
    out = np.empty((len(q), 3, len(names)))
    for c, (shape, j) in enumerate(shapes):
        x = tau[:, j] if shape == "sag" else (np.sin if shape == "sin" else np.cos)(q[:, j])
        out[:, :, c] = J[:, :, j] * x[:, None]
    return out, names


def fit_rows(R, frames, sigma: float) -> np.ndarray:
    """The terms' columns on the fit's rows (:class:`~.residuals.ResidualModel` ``R``), in the
    tracker frame of each entry's station and whitened by ``sigma`` (m); zero on orientation rows.
    Shape (rows, terms)."""
    table = R.table
    S = basis(R.model.robot, table.q, table.target)                     # (E, 3, terms)
    Rs = np.array([frames[s].rotation for s in R.entry_station])        # tracker -> world
    S = np.einsum("eji,ejc->eic", Rs, S) / sigma
    out = np.zeros((len(table), R.rows_per_entry, S.shape[2]))
    out[:, :3] = S
    return out.reshape(-1, S.shape[2])


def workspace_columns(R, q_ref: np.ndarray) -> np.ndarray:
    """The terms' columns at the working point of the reference configurations ``q_ref`` with
    their least-squares projection on what calibration absorbs there (the model's test rows, a
    rigid tracker frame, tool offsets) removed: (3 N, terms), m per unit size. ``|K x|^2 / N`` is
    the mean square error terms of sizes x leave at those poses after the best fit."""
    model, robot = R.model, R.model.robot
    S = basis(robot, q_ref).reshape(-1, len(terms(robot)))
    kin = chain_kinematics(robot, q_ref)
    p = kin.point_position_world[:, 0]
    cols = [model.test_rows(q_ref), np.repeat(np.eye(3)[None], len(q_ref), axis=0),
            -skew(p)]
    if R.n_tool:
        cols.append(kin.tool_rotation_world)
    Q, _ = np.linalg.qr(np.concatenate(cols, axis=2).reshape(3 * len(q_ref), -1))
    return S - Q @ (Q.T @ S)


def independent(Jw: np.ndarray, S: np.ndarray, kinds=None) -> np.ndarray:
    """Indices of the columns of S kept (module docstring): greedy, in order, each one's unit-RMS
    column outside the span of Jw and of the columns kept before it. With ``kinds`` (one label
    per column), a column below :data:`NEGLIGIBLE` times the largest of its kind is no term (a
    joint whose axis passes through the measured point)."""
    Q, _ = np.linalg.qr(Jw)
    norms = np.linalg.norm(S, axis=0)
    kinds = np.zeros(S.shape[1]) if kinds is None else np.asarray(kinds)
    largest = {k: float(norms[kinds == k].max()) for k in set(kinds.tolist())}
    kept: list[int] = []
    for c in range(S.shape[1]):
        col = S[:, c]
        norm = float(norms[c])
        if norm == 0 or norm <= NEGLIGIBLE * largest[kinds[c].item()]:
            continue
        rest = col / norm - Q @ (Q.T @ (col / norm))
        size = float(np.linalg.norm(rest))
        if size > RANK_TOLERANCE:
            kept.append(c)
            Q = np.concatenate([Q, (rest / size)[:, None]], axis=1)
    return np.array(kept, dtype=int)


MIN_DOF_PER_TERM = 2
"""The terms are fitted only when the position rows left after the model's unknowns and the
terms are at least this many per term (else the sag terms alone, else :mod:`.unmodelled` keeps
its other estimate)."""


@dataclass(frozen=True)
class JointErrorFit:
    """The floor from fitted joint errors (m^2 over the reference poses).

    Attributes:
        floor2, floor2_std: f^2 = the fitted terms' share + 3 u_rem^2 (the rest, scattered from
            pose to pose), and its jackknife standard error over the experiments.
        terms_floor2: the fitted terms' share, bias-corrected (can be slightly negative).
        names: the terms fitted.
    """

    floor2: float
    floor2_std: float
    terms_floor2: float
    names: tuple[str, ...]


def fit_joint_errors(R, Jw, fw, frames, sigma, D0, pos, group, experiment, ids, q_ref, g=None,
                     g_ref=None) -> JointErrorFit | None:
    """Fit the terms with the model's unknowns (one linear step from the fit: ``fw`` its whitened
    residuals, ``Jw`` its whitened Jacobian) and take the floor over ``q_ref``; with too few rows
    for all (:data:`MIN_DOF_PER_TERM`) the sag terms alone; None when no term can be told from
    the model or there are too few rows even for those.

    The terms' share is ``x^T Q x - tr(Q cov x)`` (``Q = K^T K / N``, K from
    :func:`workspace_columns`: unbiased for the square of a noisy x); the rest is the
    hat-corrected residual scatter of the extended fit (repeat groups as in :mod:`.unmodelled`),
    referred to the workspace by ``g`` as there. Standard error: a jackknife over experiments."""
    from .unmodelled import _regression_mean

    S_all = fit_rows(R, frames, sigma)
    names = terms(R.model.robot)
    keep = independent(Jw, S_all, [n.split(".")[0] for n in names])
    rows = float(np.sum(pos)) - Jw.shape[1]
    if rows - len(keep) < MIN_DOF_PER_TERM * len(keep):  # too few rows: the sag terms alone
        keep = np.array([c for c in keep if names[c].startswith("sag.")], dtype=int)
    if len(keep) == 0 or rows - len(keep) < MIN_DOF_PER_TERM * len(keep):
        return None
    norm = np.linalg.norm(S_all[:, keep], axis=0)
    Jx = np.concatenate([Jw, S_all[:, keep] / norm], axis=1)
    K = workspace_columns(R, q_ref)[:, keep] / norm
    Q = K.T @ K / len(q_ref)
    t = len(keep)
    index = {x: i for i, x in enumerate(ids)}
    code = np.array([index[x] for x in experiment])
    full = _extended_fit(Jx, fw, sigma, D0, pos, group, code, len(ids), Q, t)
    if full is None:
        return None
    terms2, u2_terms, _ = full
    u2_rem, _, _ = _regression_mean(u2_terms, g, g_ref)
    values = []
    for i in range(len(ids)):  # jackknife: the same estimate without each experiment
        keep_rows = code != i
        fold = _extended_fit(Jx[keep_rows], fw[keep_rows], sigma, D0[keep_rows],
                             pos[keep_rows], group[keep_rows], code[keep_rows], len(ids), Q, t)
        if fold is not None:
            values.append(fold[0] + 3 * fold[2])
    n = len(values)
    std = float(np.sqrt((n - 1) / n * np.sum((np.array(values) - np.mean(values)) ** 2))) \
        if n >= 3 else 0.0
    return JointErrorFit(terms2 + 3 * u2_rem, std, terms2, tuple(names[c] for c in keep))


def _extended_fit(Jx, fw, sigma, D0, pos, group, code, count, Q, t):
    """One linear least-squares step with the terms' columns (the last t of Jx): (the terms'
    bias-corrected share, the per-experiment terms of u_rem^2 (count of them; an experiment
    without rows has a term u_rem^2), u_rem^2), or None when the rows do not identify every
    unknown."""
    from .unmodelled import _expected_squares

    Ax = Jx.T @ Jx
    try:
        L = np.linalg.cholesky(Ax)
    except np.linalg.LinAlgError:
        return None
    Cx = np.linalg.solve(L.T, np.linalg.solve(L, np.eye(len(Ax))))
    step = Cx @ (Jx.T @ fw)
    fx = fw - Jx @ step
    groups = np.unique(group[pos])
    index = np.searchsorted(groups, group[pos])
    local = np.full(len(group), -1)
    local[pos] = index
    Sg = np.zeros((len(groups), Jx.shape[1]))
    np.add.at(Sg, index, Jx[pos])
    a, b = _expected_squares(Jx, Cx, D0, pos, local, Sg)
    # per experiment (code: each row's index in the full fit's experiments): position row sums
    Y = np.bincount(code[pos], weights=(fx**2 - a)[pos], minlength=count) * sigma**2
    B = np.bincount(code[pos], weights=b[pos], minlength=count)
    if np.sum(B) <= 0:
        return None
    u2 = float(np.sum(Y) / np.sum(B))
    M = Jx.T @ (D0[:, None] * Jx) + max(u2, 0.0) / sigma**2 * (Sg.T @ Sg)
    cov = (Cx @ M @ Cx)[-t:, -t:]
    x = step[-t:]
    terms2 = float(x @ Q @ x - np.sum(Q * cov))
    return terms2, (Y - u2 * B) / np.mean(B) + u2, u2


__all__ = ["MIN_DOF_PER_TERM", "NEGLIGIBLE", "RANK_TOLERANCE", "JointErrorFit", "basis",
           "fit_joint_errors", "fit_rows", "independent", "terms", "workspace_columns"]
