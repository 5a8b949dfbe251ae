"""Thermal scale: the links expand with their temperature, which drifts while the robot works.

The tool frame the tracker sees at a command is the true one with its origin ``p`` (world, m)
scaled about the base origin by ``1 + s(q_command)``: it moves by ``s p``, an error that grows with
the distance from the base (the frame's rotation, and so a tool point's offset from the frame, a
few cm, unchanged). ``s =
scale * N(0, 1)`` is drawn afresh for every pose (the temperature at the moment it is measured;
the repeats of a pose are taken at once and see the same s), from a generator seeded by the
source's draw and the command's bits, so a truth is the same at every call. Steel links expand
1.2e-5 per kelvin: ``scale = 2e-5`` is a 1.7 K RMS drift, 40 um at 2 m reach. A constant s would
be a change of the link lengths that a geometric model absorbs; a drifting one is no function of
the pose at all, outside every fitted family (:mod:`robocal.identification.joint_errors`).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ..source import ErrorSource, register_source


@register_source
@dataclass(frozen=True)
class ThermalScale(ErrorSource):
    """Link expansion drifting from pose to pose. scale: relative RMS expansion (1)."""

    name: ClassVar[str] = "thermal_scale"
    description: ClassVar[str] = "link expansion drifting between poses, grows with the reach"
    enabled_by_default: ClassVar[bool] = False
    scale: float = 2e-5

    def draw(self, draft, rng) -> None:
        key = int(rng.integers(2**62))
        scale = self.scale

        def expansion(q_command, oMt, key=key, scale=scale):
            bits = np.ascontiguousarray(q_command, dtype=np.float64).tobytes()
            s = scale * np.random.default_rng([key, zlib.crc32(bits)]).normal()
            return pin.SE3(oMt.rotation, (1.0 + s) * oMt.translation)

        draft.frame_errors.append(expansion)
        draft.notes[self.name] = {"scale": scale, "key": key}
