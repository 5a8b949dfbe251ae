"""Station frame errors: with several tracker stations, where stations 2..k really stand.

A ``[[tracker]]`` entry gives a station's nominal place ``c_s`` (world, m, world-aligned axes);
after the cell is set up the station stands at ``transform_tracker_to_world = T0_s exp6(xi_s)``,
``T0_s = (I, c_s)``, ``xi_s = [t; r]`` (the convention of :mod:`robocal.models.stations`), each
component of ``t`` Gaussian with standard deviation ``length`` (m) and of ``r`` with ``angle``
(rad). The defaults, 0.5 mm and 0.1 mrad, are a station moved between two tracker set-ups and
located again against a few cell reference nests. The first station's frame is the world (the
frame the robot's base is registered in: its errors are the base placement errors): it gets none.
Identification fits every station's frame (:mod:`robocal.identification.residuals`); the
prediction carries the 6 frame parameters of stations 2..k. A problem with one station has no
such errors: :func:`robocal.simulate` leaves this source out of it (``min_stations``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..source import ErrorSource, register_source


@register_source
@dataclass(frozen=True)
class StationFrameErrors(ErrorSource):
    """Frame errors of tracker stations 2..k. length: m, standard deviation of each translation
    component; angle: rad, standard deviation of each rotation component."""

    name: ClassVar[str] = "station_frame"
    description: ClassVar[str] = "frames of tracker stations 2..k, Gaussian per component"
    min_stations: ClassVar[int] = 2
    length: float = 5e-4
    angle: float = 1e-4

    def draw(self, draft, rng) -> None:
        xi = draft.station_errors  # (stations - 1, 6): [t; r] of stations 2..k
        if not len(xi):
            return
        xi[:, :3] += self.length * rng.normal(size=(len(xi), 3))
        xi[:, 3:] += self.angle * rng.normal(size=(len(xi), 3))
        draft.notes[self.name] = {"frame_errors": xi.tolist()}
