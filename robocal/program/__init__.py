"""Running a plan on a real cell: the order of the experiments, the transitions between them and
robot programs.

- :mod:`.controller`: each controller's joint convention (signs, zero offsets, J2/J3 coupling)
  and axis speeds, from robot.toml's ``[controller]``.
- :mod:`.transitions`: synchronous-PTP travel time, interpolation at a stated resolution and
  the check against a feasibility callback.
- :mod:`.order`: :func:`plan_order`, the shortest tour home -> poses -> home that avoids refused
  moves; :mod:`.tour`: the tour solver.
- :mod:`.sequence` and :mod:`.formats`: the program and one exporter per format (``FORMATS``).
- :mod:`.cli`: ``robocal export``.
"""

from .controller import ControllerConvention, ControllerError, controller_for, parse_controller
from .formats import FORMATS, ProgramFormat, ProgramFormatError, get_format
from .order import HOME, Leg, OrderResult, default_home, fixed_order, plan_order
from .sequence import Program, Stop, build_program, mass_step_text, mass_text, wrench_text
from .tour import solve_tour
from .transitions import (
    Resolution,
    TransitionCheck,
    check_transition,
    feasibility_from_constraints,
    interpolate,
    travel_times,
)

__all__ = [
    "FORMATS",
    "HOME",
    "ControllerConvention",
    "ControllerError",
    "Leg",
    "OrderResult",
    "Program",
    "ProgramFormat",
    "ProgramFormatError",
    "Resolution",
    "Stop",
    "TransitionCheck",
    "build_program",
    "check_transition",
    "controller_for",
    "default_home",
    "feasibility_from_constraints",
    "fixed_order",
    "get_format",
    "interpolate",
    "mass_step_text",
    "mass_text",
    "parse_controller",
    "plan_order",
    "solve_tour",
    "travel_times",
    "wrench_text",
]
