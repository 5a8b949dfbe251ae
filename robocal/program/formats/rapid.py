"""ABB RAPID (IRC5 module, .mod): MoveAbsJ to jointtargets.

Every stop is a ``CONST jointtarget`` ([[rax_1..rax_6] deg, [eax_a..eax_f] mm or deg, 9E9 where
unused], 4 decimals, after the controller's signs and offsets) and ``MoveAbsJ ..\\NoEOffs, v1000,
fine, tool0;`` in ``main``; ``VelSet`` sets the ``--speed`` override; ``!`` comments carry the
load; ``TPWrite`` + ``Stop;`` wait for the operator to apply it (hung weights: to hang, swap,
keep or remove the mass it names); ``WaitTime`` is the tracker dwell.
The reader maps the MoveAbsJ calls to their jointtargets.
"""

from __future__ import annotations

import re

import numpy as np

from ..controller import ControllerConvention
from ..sequence import Program
from .base import ProgramFormat, ProgramFormatError, comment_lines, positional_axes

_AXES = [f"rax_{k}" for k in range(1, 7)] + [f"eax_{c}" for c in "abcdef"]


def _target(c, axes) -> str:
    vals = {a: f"{x:.4f}" for a, x in zip(axes, c)}
    rob = ",".join(vals.get(a, "0") for a in _AXES[:6])
    ext = ",".join(vals.get(a, "9E9") for a in _AXES[6:])
    return f"[[{rob}],[{ext}]]"


class RapidFormat(ProgramFormat):
    name = "rapid"
    suffix = ".mod"
    vendors = ("abb",)
    decimals = 4

    def write(self, program: Program) -> str:
        conv = program.controller
        self.check(conv)
        axes = positional_axes(conv, _AXES, "a RAPID jointtarget")
        lines = [f"MODULE {program.name}"]
        lines += comment_lines(program, "  ! ")
        values = program.controller_values()
        for k, c in enumerate(values):
            lines.append(f"  CONST jointtarget p{k + 1} := {_target(c, axes)};")
        lines += ["", "  PROC main()", f"    VelSet {program.speed:g}, 5000;"]
        for k, stop in enumerate(program.stops):
            lines.append(f"    ! {program.stop_label(k)}")
            if stop.kind == "measure":
                lines.append(f"    ! load: {program.load_text(k)}")
            lines.append(f"    MoveAbsJ p{k + 1}\\NoEOffs, v1000, fine, tool0;")
            if stop.kind == "measure":
                if program.pauses_at(k):
                    message = program.pause_message(k, "restart")[:80]  # TPWrite's limit
                    lines.append(f'    TPWrite "{message}";')
                    lines.append("    Stop;")
                lines.append(f"    WaitTime {program.dwell:g};")
        lines += ["  ENDPROC", "ENDMODULE"]
        return "\n".join(lines) + "\n"

    def read(self, text: str, controller: ControllerConvention) -> np.ndarray:
        axes = positional_axes(controller, _AXES, "a RAPID jointtarget")
        targets = {}
        pattern = r"jointtarget\s+(\w+)\s*:=\s*\[\[([^\]]*)\],\s*\[([^\]]*)\]\]"
        for name, rob, ext in re.findall(pattern, text):
            vals = dict(zip(_AXES, [float(x) for x in (rob + "," + ext).split(",")]))
            targets[name] = [vals[a] for a in axes]
        rows = []
        for name in re.findall(r"^\s*MoveAbsJ\s+(\w+)", text, re.MULTILINE):
            if name not in targets:
                raise ProgramFormatError(f"RAPID MoveAbsJ to undeclared jointtarget {name!r}")
            rows.append(targets[name])
        if not rows:
            raise ProgramFormatError("the RAPID module holds no MoveAbsJ")
        return controller.from_controller(np.array(rows))
