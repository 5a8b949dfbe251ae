"""FANUC TP program (.ls, R-30iA/R-30iB ASCII source): joint moves to positions in joint
representation.

Every stop is a position ``P[k]`` in ``/POS`` with ``J1..J6`` in deg (extended axes ``E1``.. in
mm) with 3 decimals, in the controller's convention (signs, offsets and the J2/J3 interaction:
the controller's J3 is measured from the horizontal), moved to by ``J P[k] <speed>% FINE``;
``!`` remarks (32 characters at most) name the stop and the load; ``PAUSE`` waits for the
operator to apply the load (hung weights: the remark before it says to hang, swap, keep or
remove the mass); ``WAIT <dwell>(sec)`` is the tracker dwell. Convert to .tp with
FANUC's tools (ROBOGUIDE or the controller's ASCII upload option). The reader parses ``/POS``
in the order of the ``J P[k]`` lines.
"""

from __future__ import annotations

import re
import textwrap

import numpy as np

from ..controller import ControllerConvention
from ..sequence import Program
from .base import NUMBER, ProgramFormat, ProgramFormatError, positional_axes

_AXES = [f"J{k}" for k in range(1, 7)] + [f"E{k}" for k in range(1, 4)]


def _remark(text: str) -> str:
    return "!" + text.replace(";", ",")[:32] + " ;"


def _load_remark(stop) -> str:
    if stop.mass is not None:
        return f"mass {stop.mass:g}kg" if stop.mass > 0 else "no mass"
    w = stop.wrench_world
    f = float(np.linalg.norm(w[:3]))
    if f <= 1e-9:
        return "no force"
    d = w[:3] / f
    return f"{f:.0f}N {d[0]:+.2f},{d[1]:+.2f},{d[2]:+.2f}"


def _pause_remark(program: Program, k: int) -> str:
    """The remark before the pause at measure stop k (32 characters)."""
    if not program.hung_weights:
        return "apply the load, then resume"
    before, mass = program.mass_change(k)
    if mass <= 0:
        return f"remove {before:g}kg, then resume"
    if before <= 0:
        return f"hang {mass:g}kg, then resume"
    if before == mass:
        return f"keep {mass:g}kg hung, resume"
    return f"swap {before:g}kg for {mass:g}kg, resume"


class FanucLsFormat(ProgramFormat):
    name = "fanuc-ls"
    suffix = ".ls"
    vendors = ("fanuc",)
    decimals = 3

    def write(self, program: Program) -> str:
        conv = program.controller
        self.check(conv)
        axes = positional_axes(conv, _AXES, "a FANUC joint position")
        name = re.sub(r"[^A-Z0-9_]", "_", program.name.upper())[:36]
        body = [_remark(part) for line in program.header for part in textwrap.wrap(line, 32)]
        values = program.controller_values()
        speed = max(1, int(round(program.speed)))
        for k, stop in enumerate(program.stops):
            label = "HOME" if stop.kind == "home" else (
                f"VIA E{stop.experiment + 1}" if stop.kind == "via" else f"E{stop.experiment + 1}")
            body.append(_remark(label + (" " + _load_remark(stop) if stop.kind == "measure" else "")))
            body.append(f"J P[{k + 1}] {speed}% FINE ;")
            if stop.kind == "measure":
                if program.pauses_at(k):
                    body.append(_remark(_pause_remark(program, k)))
                    body.append("PAUSE ;")
                body.append(f"WAIT {program.dwell:.2f}(sec) ;")
        lines = [f"/PROG  {name}", "/ATTR", "OWNER\t\t= MNEDITOR;",
                 f'COMMENT\t\t= "{"robocal calibration"[:16]}";', "PROG_SIZE\t= 0;",
                 "FILE_NAME\t= ;", "VERSION\t\t= 0;", f"LINE_COUNT\t= {len(body)};",
                 "MEMORY_SIZE\t= 0;", "PROTECT\t\t= READ_WRITE;",
                 "TCD:  STACK_SIZE\t= 0,", "      TASK_PRIORITY\t= 50,", "      TIME_SLICE\t= 0,",
                 "      BUSY_LAMP_OFF\t= 0,", "      ABORT_REQUEST\t= 0,", "      PAUSE_REQUEST\t= 0;",
                 "DEFAULT_GROUP\t= 1,*,*,*,*;", "CONTROL_CODE\t= 00000000 00000000;", "/MN"]
        lines += [f"{k + 1:4d}:  {text}" for k, text in enumerate(body)]
        lines.append("/POS")
        for k, c in enumerate(values):
            units = ["mm" if p else "deg" for p in conv.prismatic]
            fields = [f"{a}={x:10.3f} {u}" for a, x, u in zip(axes, c, units)]
            rows = [",\t".join(fields[i:i + 3]) for i in range(0, len(fields), 3)]
            lines += [f"P[{k + 1}]{{", "   GP1:", "\tUF : 0, UT : 1,\t", "\t" + ",\n\t".join(rows), "};"]
        lines.append("/END")
        return "\n".join(lines) + "\n"

    def read(self, text: str, controller: ControllerConvention) -> np.ndarray:
        axes = positional_axes(controller, _AXES, "a FANUC joint position")
        mn, _, pos = text.partition("/POS")
        points = {}
        for idx, block in re.findall(r"P\[(\d+)\]\s*\{(.*?)\};", pos, re.DOTALL):
            vals = dict(re.findall(rf"\b([JE]\d)\s*=\s*({NUMBER})", block))
            try:
                points[int(idx)] = [float(vals[a]) for a in axes]
            except KeyError as err:
                raise ProgramFormatError(f"FANUC position P[{idx}] lacks axis {err}") from err
        rows = []
        for idx in re.findall(r":\s*J\s+P\[(\d+)\]", mn):
            if int(idx) not in points:
                raise ProgramFormatError(f"FANUC program moves to P[{idx}], which /POS lacks")
            rows.append(points[int(idx)])
        if not rows:
            raise ProgramFormatError("the FANUC program holds no joint move")
        return controller.from_controller(np.array(rows))
