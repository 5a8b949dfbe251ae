"""What several tracker stations read of a true robot, and the station set-up of a problem.

With k >= 2 stations (a :class:`~robocal.models.stations.StationModel` problem) a trial measures
each target from the stations that see it at that experiment (the plan's visibility, (m, k, t)
bool: the same row masks as the prediction, :mod:`robocal.planning.visibility`), each station in
its own frame (:meth:`~robocal.simulation.truth.TrueRobot.station_frames`), with the noise of
:func:`robocal.identification.simulate_measurements` (``sigma`` m per coordinate, ``sigma_rot``
rad per rotation-vector component). The table lists experiment x repeat x station x target, the
station ids ``"1"``, ``"2"``... as a measurement sheet's (:mod:`robocal.identification.sheet`).

One station (any other problem) with a line of sight: a trial measures the targets some station
sees at each experiment, as the plan (:func:`trial_visibility`; the rows of the others are zero
in the plan's information matrix), the others are left out of its table.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInput


def problem_stations(problem):
    """The ``[[tracker]]`` places (k, 3), m, world, of a problem measured from k >= 2 stations
    (a :class:`~robocal.models.stations.StationModel`); None with one station (or a distance
    measurement)."""
    from ..models.stations import StationModel

    model = problem.model
    if not isinstance(model, StationModel):
        return None
    return np.array(model.station_xyz, dtype=float)


def station_visibility(problem, q) -> np.ndarray:
    """(m, k, t) bool: which station sees which target at each experiment (the problem's
    ``line_of_sight``, as the planner and ``robocal evaluate``; without one every station sees
    every target; k = 1 without a tracker)."""
    model = problem.model
    q = np.atleast_2d(np.asarray(q, dtype=float))
    los = getattr(problem, "line_of_sight", None)
    if los is None:
        stations = getattr(model, "stations", 1)
        return np.ones((len(q), stations, len(model.robot.tool_points)), dtype=bool)
    return np.asarray(los.check(model.robot, q).visible, dtype=bool)


def trial_visibility(problem, q) -> np.ndarray | None:
    """What a trial of ``problem`` measures at the experiments q (m, n), as the plan:

    * several stations (:func:`problem_stations`): (m, k, t) bool, :func:`station_visibility`;
    * one station (or a distance measurement) with a line of sight that hides a target at some
      experiment: (m, 1, t) bool, the targets some station sees (the plan's measured targets,
      :func:`robocal.planning.visibility.measured_targets`);
    * None: one station and every target of every experiment measured (no tracker, or one that
      sees them all): the trial of a plan without a tracker.
    """
    from ..planning.visibility import measured_targets

    visible = station_visibility(problem, q)
    if problem_stations(problem) is not None:
        return visible
    seen = measured_targets(visible)[:, None]
    return None if seen.all() else seen


def station_measurements(truth, q, wrench_world, frames, visible, sigma: float,
                         rng: np.random.Generator, sigma_rot: float | None = None,
                         repeats: int = 1):
    """The :class:`~robocal.identification.table.MeasurementTable` of the targets each station
    sees (see the module docstring).

    Args:
        truth: the true robot (:class:`~robocal.simulation.truth.TrueRobot`).
        q: (m, n) rad or m; wrench_world: (m, 6) N, N·m.
        frames: ``transform_tracker_to_world`` of each station (k ``pinocchio.SE3``).
        visible: (m, k, t) bool.
        sigma: m; rng: the noise generator; sigma_rot: rad (pose); repeats: >= 1.
    """
    from ..identification.simulate import tracker_reading
    from ..identification.table import MeasurementTable

    q = np.atleast_2d(np.asarray(q, dtype=float))
    w = np.atleast_2d(np.asarray(wrench_world, dtype=float))
    kind = truth.measurement.name
    if kind not in ("position", "pose"):
        raise InvalidInput(f"a {kind} measurement is not taken from tracker stations")
    seen = np.asarray(visible, dtype=bool)
    k_t = len(truth.robot.tool_points)
    if seen.shape != (len(q), len(frames), k_t):
        raise InvalidInput(f"visibility must be (experiments, stations, targets) = "
                           f"{(len(q), len(frames), k_t)}, got {seen.shape}")
    reading = truth.measure(q, w)
    inverse = [T.inverse() for T in frames]
    out = {key: [] for key in ("e", "r", "s", "q", "w", "t", "p", "rv")}
    for a in range(len(q)):
        for rep in range(1, repeats + 1):
            for s, t in np.argwhere(seen[a]):
                p, rv = tracker_reading(inverse[s], reading[a, t], kind, sigma, sigma_rot, rng)
                out["p"].append(p)
                if rv is not None:
                    out["rv"].append(rv)
                out["e"].append(str(a + 1))
                out["r"].append(rep)
                out["s"].append(str(int(s) + 1))
                out["q"].append(q[a])
                out["w"].append(w[a])
                out["t"].append(int(t))
    return MeasurementTable(
        kind, tuple(truth.robot.joint_names), tuple(out["e"]), out["r"], tuple(out["s"]),
        out["q"], out["w"], out["t"], position_tracker=out["p"],
        rotation_tracker=out["rv"] if kind == "pose" else None, source="simulated")


__all__ = ["problem_stations", "station_measurements", "station_visibility",
           "trial_visibility"]
