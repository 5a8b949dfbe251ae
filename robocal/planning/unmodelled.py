"""What a plan's model cannot express at its test poses, said out loud.

A **geometric** model (B = J) has no compliances: its prediction ignores how far the arm deflects
under the machining wrench, and compensating with it leaves that deflection in the part. When a
test pose carries a non-zero wrench, :func:`unmodelled_effects` reports the nominal deflection of
the working point there (the robot's nominal compliances, ``dq = K J(q + dq)^T W`` by fixed-point
iteration, m) and suggests the combined model. An **elasto-static** model (B = A) assumes the
geometry known: joint placement errors are not identified and come on top of its prediction.

The plan file carries them as ``predicted.unmodelled_deflection`` (m, one per test pose, geometric
plans with wrenches) and ``warnings`` (one sentence each); ``robocal plan`` prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class UnmodelledEffect:
    """An effect present at the test poses that the model does not express.

    Attributes:
        name: ``"deflection"`` (geometric model under wrenches), ``"gravity"`` (geometric model
            with ``gravity`` on: it has no compliances to carry the weight) or ``"geometry"``
            (elasto-static model).
        message: one sentence for people, with the size and what to do.
        per_test_pose: the nominal size of the effect at each test pose, m, or None.
    """

    name: str
    message: str
    per_test_pose: np.ndarray | None = None


def nominal_deflection(model, test_q, test_wrench_world) -> np.ndarray | None:
    """Displacement of the working point under each test wrench with the robot's nominal
    compliances, (s,) m; None when the robot has no nominal compliances."""
    robot = model.robot
    if robot.nominal_compliance is None:
        return None
    applied = model.apply(full_values=_nominal_full(model))
    out = np.zeros(len(test_q))
    for a, (q, w) in enumerate(zip(test_q, test_wrench_world)):
        if np.any(w):
            dq = applied.deflection(q, w)
            p0 = robot.tool_point_positions(q)[0]
            out[a] = np.linalg.norm(robot.tool_point_positions(q + dq)[0] - p0)
    return out


def _nominal_full(model) -> np.ndarray:
    full = np.zeros(len(model.full_parameters))
    K = model.robot.nominal_compliance
    for i, p in enumerate(model.full_parameters):
        if p.kind == "compliance":
            full[i] = K[p.index]
    return full


def unmodelled_effects(problem) -> tuple[UnmodelledEffect, ...]:
    """The effects ``problem``'s model cannot express at its test poses (see the module doc)."""
    model = problem.model
    loaded = np.any(np.asarray(problem.test_wrench_world) != 0, axis=1)
    out = []
    if not model.uses_wrench and np.any(loaded):
        d = nominal_deflection(model, problem.test_q, problem.test_wrench_world)
        if d is None:
            msg = (f"{int(loaded.sum())} test pose(s) carry a machining wrench, but the geometric "
                   "model has no compliances and the robot no nominal ones: the deflection under "
                   "the wrench is not in the prediction; use model = \"combined\"")
        else:
            worst = d[loaded]
            msg = (f"the geometric model ignores the deflection under the machining wrench: "
                   f"{worst.min() * 1e3:.3f}-{worst.max() * 1e3:.3f} mm at the "
                   f"{int(loaded.sum())} loaded test pose(s) with the nominal compliances, on top "
                   f"of the predicted error; use model = \"combined\" to identify and compensate "
                   f"it")
        out.append(UnmodelledEffect("deflection", msg, d))
    if getattr(model, "gravity", False) and model.kind == "geometric":
        out.append(UnmodelledEffect(
            "gravity", "gravity = true does nothing in the geometric model (it has no "
            "compliances): the sag under the arm's weight is not in the prediction, and the fit "
            "absorbs only what of it the geometric parameters can express; use model = "
            "\"combined\" to model it"))
    if model.kind == "elastostatic":
        out.append(UnmodelledEffect(
            "geometry", "the elasto-static model assumes the geometry known: joint placement "
            "errors are not identified and come on top of the predicted error; use model = "
            "\"combined\" to identify them too"))
    return tuple(out)


__all__ = ["UnmodelledEffect", "nominal_deflection", "unmodelled_effects"]
