"""Simulated measurements: what a tracker would read on a robot carrying known parameter values.

Used by the tests, the benchmark and the README walk-through until ``robocal simulate`` exists.
The measured quantity is the applied model's nonlinear measurement
(:meth:`~robocal.models.AppliedModel.measure`: deflection under the wrench included) carried into
the tracker frame, plus i.i.d. Gaussian noise (``sigma`` m per coordinate, ``sigma_rot`` rad per
rotation-vector component) drawn from the caller's generator.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..models import AppliedModel
from .table import MeasurementTable


def simulate_measurements(applied: AppliedModel, q, wrench_world, sigma: float,
                          rng: np.random.Generator, transform_tracker_to_world=None,
                          sigma_rot: float | None = None, repeats: int = 1,
                          experiment_ids=None) -> MeasurementTable:
    """A measurement table of every experiment x repeat x tool point (plan order).

    Args:
        applied: the "true" robot (``model.apply(true_values)``).
        q: experiment configurations (m, n); wrench_world: (m, 6) N, N·m (None: zeros).
        sigma: position noise, m. rng: the generator of the noise.
        transform_tracker_to_world: the tracker frame (``pinocchio.SE3``; default identity);
            ignored for a distance measurement.
        sigma_rot: orientation noise, rad (pose measurement).
        repeats: measurements of every target per experiment.
        experiment_ids: ids of the experiments (default "1", "2", ...).
    """
    robot = applied.robot
    q = np.atleast_2d(np.asarray(q, dtype=float))
    w = np.zeros((len(q), 6)) if wrench_world is None else np.atleast_2d(wrench_world)
    kind = applied.measurement.name
    T = pin.SE3.Identity() if transform_tracker_to_world is None else transform_tracker_to_world
    Tinv = T.inverse()
    reading = applied.measure(q, w)
    k = len(robot.tool_points)
    ids = [str(i + 1) for i in range(len(q))] if experiment_ids is None else list(experiment_ids)
    out = {key: [] for key in ("e", "r", "q", "w", "t", "p", "rv", "d")}
    for a in range(len(q)):
        for rep in range(1, repeats + 1):
            for t in range(k):
                out["e"].append(ids[a])
                out["r"].append(rep)
                out["q"].append(q[a])
                out["w"].append(w[a])
                out["t"].append(t)
                if kind == "distance":
                    out["d"].append(reading[a, t] + sigma * rng.normal())
                    continue
                p, rv = tracker_reading(Tinv, reading[a, t], kind, sigma, sigma_rot, rng)
                out["p"].append(p)
                if rv is not None:
                    out["rv"].append(rv)
    N = len(out["e"])
    return MeasurementTable(
        kind, tuple(robot.joint_names), tuple(out["e"]), out["r"], ("1",) * N, out["q"],
        out["w"], out["t"], position_tracker=out["p"] if kind != "distance" else None,
        rotation_tracker=out["rv"] if kind == "pose" else None,
        distance=out["d"] if kind == "distance" else None, source="simulated")


def tracker_reading(tracker_inverse: pin.SE3, reading, kind: str, sigma: float,
                    sigma_rot: float | None, rng: np.random.Generator):
    """One target's noisy reading in a tracker's frame: (position, m; rotation vector, rad, or
    None for a position measurement).

    Args:
        tracker_inverse: the inverse of the tracker frame (world to tracker).
        reading: the true world reading: a point (3,), or a 4x4 pose for a pose measurement.
        kind: "position" or "pose". sigma, sigma_rot: noise per coordinate, m and rad.
        rng: the generator; a pose draws its rotation noise, then its position noise.
    """
    if kind == "pose":
        M = tracker_inverse * pin.SE3(reading[:3, :3], reading[:3, 3])
        noise_rot = (sigma_rot or 0.0) * rng.normal(size=3)
        rv = pin.log3(pin.exp3(noise_rot) @ M.rotation)
        return M.translation + sigma * rng.normal(size=3), rv
    return tracker_inverse.act(reading) + sigma * rng.normal(size=3), None


def perturbed_values(model, rng: np.random.Generator, length_m: float = 1e-3,
                     angle_rad: float = 1e-3, compliance_rel: float = 0.2) -> np.ndarray:
    """A "true" robot for simulations: values of ``model.parameters`` (physical units).

    Geometric errors are Gaussian with standard deviation ``length_m`` (m) or ``angle_rad``
    (rad); compliances are the nominal ones (the robot's, else 1e-6) off by ``+-compliance_rel``
    (sign drawn); a distance sensor's pivot is off by ``length_m`` per coordinate.
    """
    nominal = model.robot.nominal_compliance
    out = np.empty(len(model.parameters))
    for i, p in enumerate(model.parameters):
        if p.kind == "compliance":
            c = nominal[p.index] if nominal is not None else 1e-6
            out[i] = c * (1.0 + compliance_rel * rng.choice([-1.0, 1.0]))
        elif p.group == "rad":
            out[i] = angle_rad * rng.normal()
        else:
            out[i] = length_m * rng.normal()
    return out


__all__ = ["perturbed_values", "simulate_measurements"]
