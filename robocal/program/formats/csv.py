"""CSV: one line per stop, joint values in rad/m (URDF) and in deg/mm (controller axes).

Columns: ``stop, kind, experiment`` (1-based, empty for home), ``<joint>_rad`` or ``<joint>_m``
per URDF joint (9 decimals), ``<axis>_deg`` or ``<axis>_mm`` per controller axis (6 decimals,
after the controller's signs, offsets and coupling), ``dwell_s``, ``fx_N, fy_N, fz_N, mx_Nm,
my_Nm, mz_Nm`` (world axes, at the working point), with hung weights ``mass_kg`` (the mass to
hang at a measure stop, 0 for none) and ``load`` (in words). ``#`` lines at the top are
comments. The reader returns the URDF columns.
"""

from __future__ import annotations

import csv as _csv
import io

import numpy as np

from ..controller import ControllerConvention
from ..sequence import Program
from .base import ProgramFormat, ProgramFormatError, comment_lines


class CsvFormat(ProgramFormat):
    name = "csv"
    suffix = ".csv"
    decimals = 9

    def write(self, program: Program) -> str:
        conv = program.controller
        out = io.StringIO()
        for line in comment_lines(program, "# "):
            out.write(line + "\n")
        urdf_cols = [f"J{k + 1}_{'m' if p else 'rad'}" for k, p in enumerate(conv.prismatic)]
        ctrl_cols = [f"{a}_{'mm' if p else 'deg'}" for a, p in zip(conv.axes, conv.prismatic)]
        writer = _csv.writer(out, lineterminator="\n")
        mass_col = ["mass_kg"] if program.hung_weights else []
        writer.writerow(["stop", "kind", "experiment", *urdf_cols, *ctrl_cols, "dwell_s", "fx_N",
                         "fy_N", "fz_N", "mx_Nm", "my_Nm", "mz_Nm", *mass_col, "load"])
        ctrl = program.controller_values()
        for k, (stop, c) in enumerate(zip(program.stops, ctrl)):
            w = stop.wrench_world if stop.wrench_world is not None else np.zeros(6)
            dwell = program.dwell if stop.kind == "measure" else 0.0
            measure = stop.kind == "measure"
            mass = [f"{stop.mass:g}" if measure else ""] if program.hung_weights else []
            writer.writerow([k + 1, stop.kind, "" if stop.experiment is None else stop.experiment + 1,
                             *[f"{x:.9f}" for x in stop.q], *[f"{x:.6f}" for x in c], f"{dwell:g}",
                             *[f"{x:.3f}" for x in w], *mass,
                             program.load_text(k) if measure else ""])
        return out.getvalue()

    def read(self, text: str, controller: ControllerConvention) -> np.ndarray:
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
        rows = list(_csv.reader(lines))
        if not rows:
            raise ProgramFormatError("the CSV program holds no header line")
        n = len(controller.axes)
        cols = [k for k, h in enumerate(rows[0]) if h.startswith("J") and h.endswith(("_rad", "_m"))]
        if len(cols) != n:
            raise ProgramFormatError(f"the CSV program has {len(cols)} URDF joint columns, expected {n}")
        return np.array([[float(r[k]) for k in cols] for r in rows[1:]])
