"""Gravity backlash: each joint rests against one flank of its gear's backlash, the one the arm's
weight pushes it to, and so jumps by the backlash when the gravity torque changes sign.

Joint j sits at ``dq_j = b_j sign(w_j(q))`` (rad or m) off the command, ``w(q)`` the joint loads of
the links' weight (:class:`~robocal.models.gravity.GravityTorques`, at the command) and ``b_j =
angle * |N(0, 1)|`` half the joint's backlash (lost motion of a serviced RV or strain-wave reducer:
0.3-1 arcmin, i.e. b some 0.05-0.15 mrad). A joint the weight does not load (a vertical first axis)
gets none. A step in the pose is neither the sag (smooth in the torque) nor a once-per-turn error
that :mod:`robocal.identification.joint_errors` fits: outside that family.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...models.gravity import GravityTorques
from ..source import ErrorSource, register_source

SAMPLES = 64
"""Random configurations a joint's largest gravity load is taken over (a joint loaded less than
1e-6 of the largest joint's is not loaded)."""


@register_source
@dataclass(frozen=True)
class GravityBacklash(ErrorSource):
    """Backlash taken up by the arm's weight. angle: scale of each joint's half backlash, rad
    (or m for a prismatic joint)."""

    name: ClassVar[str] = "gravity_backlash"
    description: ClassVar[str] = "gear backlash taken up by the weight, sign of the gravity torque"
    enabled_by_default: ClassVar[bool] = False
    angle: float = 5e-5

    def draw(self, draft, rng) -> None:
        robot = draft.robot
        weight = GravityTorques.of(robot)
        peak = np.max(np.abs(weight.load(robot.random_configurations(SAMPLES, rng))), axis=0)
        loaded = peak > 1e-6 * max(float(peak.max()), 1e-300)
        b = self.angle * np.abs(rng.normal(size=robot.dof)) * loaded

        def backlash(q_command, b=b, weight=weight):
            return b * np.sign(weight.load_one(q_command))

        draft.joint_errors.append(backlash)
        draft.notes[self.name] = {"half_backlash": b.tolist()}
