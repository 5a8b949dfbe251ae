"""The pieces of the fit: nominal start values, the closed-form start of the tracker frames, the
reduction of the unknowns on the data, the least-squares solve and the robust weights.

See :mod:`robocal.identification.identify` for what is fitted and why.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, RobocalError, UnidentifiableParameters
from ..models import IdentificationModel
from ..models.identifiability import DroppedParameter, base_parameters
from .frame_fit import fit_rigid_transform
from .residuals import ResidualModel

ROBUST_SCALE = 3.0
"""Soft-L1 loss: residuals below this many sigma count quadratically."""

TOLERANCE = 1e-10
"""Relative tolerances of the least-squares fit (cost, step, gradient)."""

ABSORBED_RTOL = 1e-6
"""A column reduced below this fraction by projecting out the frame columns is absorbed by them."""


class IdentificationError(RobocalError):
    """The measurements cannot be identified (too few, inconsistent with the scenario)."""


def start_values(model: IdentificationModel) -> np.ndarray:
    """Nominal values: zero errors, nominal compliances (0 when the robot has none)."""
    comp = model.robot.nominal_compliance
    return np.array([comp[p.index] if p.kind == "compliance" and comp is not None else 0.0
                     for p in model.parameters])


def initial_frames(model, table, v0) -> tuple[pin.SE3, ...]:
    """``transform_tracker_to_world`` of each station in closed form: the measured targets fitted
    to the nominal model's predictions at values ``v0`` (none for a distance measurement)."""
    if table.kind == "distance":
        return ()
    probe = ResidualModel(model, table, 1.0, 1.0, [pin.SE3.Identity()] * len(table.stations))
    world = probe.nominal_world_positions(v0)
    frames = []
    for s in table.stations:
        mask = np.array([x == s for x in table.station])
        try:
            frames.append(fit_rigid_transform(table.position_tracker[mask], world[mask]))
        except InvalidInput as err:
            few = np.count_nonzero(mask) < 3
            raise IdentificationError(
                f"the frame of tracker station {s} in the robot base is fitted to the targets it "
                f"measured: {err}" + ("; it must measure at least 3 (experiments x tool points; a "
                                      "plan of 1 or 2 experiments needs 3 or 2 tool points)"
                                      if few else "")) from err
    return tuple(frames)


def reduce_unknowns(R: ResidualModel, J: np.ndarray) -> tuple[np.ndarray, list[DroppedParameter]]:
    """Free unknowns: every frame column, then the base set of the others with the frame
    columns projected out."""
    nf = R.n_frame
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    F, X = J[:, :nf] / norms[:nf], J[:, nf:]
    if nf:
        Q, _ = np.linalg.qr(F)
        Xp = X - Q @ (Q.T @ X)
    else:
        Xp = X
    names, groups = R.names[nf:], R.groups[nf:]
    base = base_parameters(Xp, names, groups)
    dropped, missing = [], []
    for d in base.dropped:
        i = names.index(d.name)
        if nf and np.linalg.norm(Xp[:, i]) <= ABSORBED_RTOL * np.linalg.norm(X[:, i]):
            dropped.append(DroppedParameter(d.name, (
                "absorbed by the unknown tracker frame (it moves every measured point as a "
                "change of the tracker-to-robot transform does)")))
        else:
            missing.append(d.name)
    if missing:
        raise UnidentifiableParameters(
            missing, "these measurements do not determine them (targets not seen, experiments "
            "missing or too close to each other); measure the plan's experiments")
    free = np.concatenate([np.arange(nf), nf + np.array(base.kept, dtype=int)])
    return free.astype(int), dropped


def solve(R: ResidualModel, theta0, free, loss: str, max_nfev: int):
    """Least squares over the unknowns ``free`` from ``theta0`` (the others fixed): Levenberg-
    Marquardt for ``loss="linear"``, trust region reflective for a robust loss. Returns the full
    unknowns, the residuals and Jacobian (free columns) at the solution, and scipy's result."""
    import scipy.optimize

    theta0 = np.array(theta0, dtype=float)
    cache: dict = {}

    def full(x):
        th = theta0.copy()
        th[free] = x
        return th

    def both(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            f, J = R.evaluate(full(x))
            cache[key] = (f, J[:, free])
        return cache[key]

    x0 = theta0[free]
    J0 = both(x0)[1]
    scale = np.linalg.norm(J0, axis=0)
    scale[scale == 0] = 1.0
    options = dict(x_scale=1.0 / scale, xtol=TOLERANCE, ftol=TOLERANCE, gtol=TOLERANCE,
                   max_nfev=max_nfev)
    if loss == "linear":  # Levenberg-Marquardt (MINPACK, QR-based)
        res = scipy.optimize.least_squares(lambda x: both(x)[0], x0, jac=lambda x: both(x)[1],
                                           method="lm", **options)
    else:  # trust region reflective: the one that takes a robust loss
        res = scipy.optimize.least_squares(lambda x: both(x)[0], x0, jac=lambda x: both(x)[1],
                                           method="trf", loss=loss, f_scale=ROBUST_SCALE,
                                           tr_solver="exact", **options)
    f, J = both(res.x)
    return full(res.x), f, J, res


def robust_weights(f: np.ndarray, loss: str) -> np.ndarray:
    """IRLS weights of each residual at the solution (1 for least squares)."""
    if loss == "linear":
        return np.ones_like(f)
    z = (f / ROBUST_SCALE) ** 2
    return 1.0 / np.sqrt(1.0 + z)  # soft-L1: rho'(z)


__all__ = ["ABSORBED_RTOL", "ROBUST_SCALE", "TOLERANCE", "IdentificationError", "initial_frames",
           "reduce_unknowns", "robust_weights", "solve", "start_values"]
