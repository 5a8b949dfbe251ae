"""KUKA KRL (.src, KR C4 / KSS 8): PTP moves to axis-specific targets.

Each stop is ``PTP {AXIS: A1 .., A6 ..}`` (``E6AXIS`` with the external axes ``E1``.. of a track),
in deg and mm with 4 decimals, after the controller's signs and offsets; the load to apply and
the stop's role are ``;`` comments; ``HALT`` waits for the operator to apply the load (hung weights:
to hang, swap, keep or remove the mass, named in the comment after it), ``WAIT SEC`` is the
tracker dwell. Axis speeds are set to the ``--speed`` percentage with ``$VEL_AXIS`` /
``$VEL_EXTAX``; ``BAS(#INITMOV, 0)`` initialises the motion parameters first. The reader parses
the PTP aggregates.
"""

from __future__ import annotations

import re

import numpy as np

from ..controller import ControllerConvention
from ..sequence import Program, mass_step_text
from .base import NUMBER, ProgramFormat, ProgramFormatError, comment_lines, positional_axes

_AXES = [f"A{k}" for k in range(1, 7)] + [f"E{k}" for k in range(1, 7)]


class KrlFormat(ProgramFormat):
    name = "krl"
    suffix = ".src"
    vendors = ("kuka",)
    decimals = 4

    def write(self, program: Program) -> str:
        conv = program.controller
        self.check(conv)
        axes = positional_axes(conv, _AXES, "a KRL E6AXIS")
        external = any(a.startswith("E") for a in axes)
        kind = "E6AXIS" if external else "AXIS"
        name = program.name[:24]
        lines = ["&ACCESS RVP", "&REL 1", f"DEF {name}( )"]
        lines += comment_lines(program, "; ")
        lines += ["BAS (#INITMOV, 0)"]
        arm = [k for k, a in enumerate(axes) if a.startswith("A")]
        for k in arm:
            lines.append(f"$VEL_AXIS[{axes[k][1:]}] = {program.speed:g}")
        for a in axes:
            if a.startswith("E"):
                lines.append(f"$VEL_EXTAX[{a[1:]}] = {program.speed:g}")
        values = program.controller_values()
        for k, (stop, c) in enumerate(zip(program.stops, values)):
            lines.append(f"; {program.stop_label(k)}")
            if stop.kind == "measure":
                lines.append(f"; load: {program.load_text(k)}")
            order = sorted(range(len(axes)), key=lambda j: _AXES.index(axes[j]))
            agg = ", ".join(f"{axes[j]} {c[j]:.4f}" for j in order)
            lines.append(f"PTP {{{kind}: {agg}}}")
            if stop.kind == "measure":
                if program.pauses_at(k) and program.hung_weights:
                    lines.append(f"HALT ; {mass_step_text(*program.mass_change(k))}, then restart")
                elif program.pauses_at(k):
                    lines.append("HALT ; apply the load above, then restart")
                lines.append(f"WAIT SEC {program.dwell:g} ; tracker measurement")
        lines.append("END")
        return "\n".join(lines) + "\n"

    def read(self, text: str, controller: ControllerConvention) -> np.ndarray:
        axes = positional_axes(controller, _AXES, "a KRL E6AXIS")
        rows = []
        for line in text.splitlines():
            m = re.match(r"\s*PTP\s*\{(?:E6AXIS:|AXIS:)?(.*)\}", line, re.IGNORECASE)
            if not m:
                continue
            found = dict((a.upper(), float(v)) for a, v in re.findall(rf"([AE]\d)\s+({NUMBER})", m.group(1)))
            try:
                rows.append([found[a] for a in axes])
            except KeyError as err:
                raise ProgramFormatError(f"KRL line {line.strip()!r} lacks axis {err}") from err
        return controller.from_controller(np.array(rows))
