"""Universal Robots URScript (.script): movej to joint positions.

Every stop is ``movej([b, s, e, w1, w2, w3], a=.., v=..)`` in rad with 6 decimals (the UR
controller counts the joints as ur_description does); ``v`` is ``--speed`` % of the slowest
axis' maximum speed (rad/s), ``a`` 1.4 rad/s²; ``#`` comments carry the load;
``popup(.., blocking=True)`` waits for the operator to apply it (hung weights: to hang, swap,
keep or remove the mass it names); ``sleep`` is the tracker dwell.
The reader parses the movej lists.
"""

from __future__ import annotations

import re

import numpy as np

from ..controller import ControllerConvention
from ..sequence import Program
from .base import ProgramFormat, ProgramFormatError, comment_lines, numbers


class UrScriptFormat(ProgramFormat):
    name = "urscript"
    suffix = ".script"
    vendors = ("ur",)
    decimals = 6

    def write(self, program: Program) -> str:
        conv = program.controller
        self.check(conv)
        if len(conv.axes) != 6 or np.any(conv.prismatic):
            raise ProgramFormatError(f"URScript movej takes 6 revolute joints; this robot has "
                                     f"{len(conv.axes)} axes")
        v = program.speed / 100.0 * float(conv.max_speed.min())
        lines = [f"def {program.name}():"]
        lines += comment_lines(program, "  # ")
        values = np.radians(program.controller_values())
        for k, (stop, c) in enumerate(zip(program.stops, values)):
            lines.append(f"  # {program.stop_label(k)}")
            if stop.kind == "measure":
                lines.append(f"  # load: {program.load_text(k)}")
            lines.append(f"  movej([{', '.join(f'{x:.6f}' for x in c)}], a=1.4, v={v:.4f})")
            if stop.kind == "measure":
                if program.pauses_at(k):
                    lines.append(f'  popup("{program.pause_message(k, "continue")}", title="robocal", '
                                 'blocking=True)')
                lines.append(f"  sleep({program.dwell:g})")
        lines += ["end", f"{program.name}()"]
        return "\n".join(lines) + "\n"

    def read(self, text: str, controller: ControllerConvention) -> np.ndarray:
        rows = [numbers(m) for m in re.findall(r"^\s*movej\(\[([^\]]*)\]", text, re.MULTILINE)]
        if not rows:
            raise ProgramFormatError("the URScript program holds no movej")
        return controller.from_controller(np.degrees(np.array(rows)))
