"""Virtual calibration: draw true robots, measure the plan on them, identify, compare.

- :mod:`.source`: the error-source family (base class :class:`ErrorSource`, registry
  :data:`SOURCES`, :func:`register_source`, :class:`TruthDraft`); one file per source in
  :mod:`.sources` (placement, tool_point, compliance, ...).
- :mod:`.truth`: a drawn true robot (:class:`TrueRobot`, :func:`draw_truth`).
- :mod:`.trial`: one trial; :mod:`.virtual`: :func:`simulate` over many (:class:`SimulationResult`);
  :mod:`.stations`: what several tracker stations read (each the targets it sees, in its frame);
  :mod:`.budget`: the work estimated first; :mod:`.dispatch`: here, an executor or Dask.
- :mod:`.settings`: the ``[simulation]`` table (:class:`SimulationSettings`).
- :mod:`.plan_problem`: the problem of a plan file (:mod:`.recorded_sight`: the tracker's view
  it records); :mod:`.result_file`: ``simulation.json``;
  :mod:`.plot`: the PNG; :mod:`.cli`: ``robocal simulate``.
"""

from __future__ import annotations

from .budget import SimulationBudget, simulation_budget
from .plan_problem import problem_from_plan
from .settings import SimulationSettings, simulation_settings
from .source import (
    SOURCES,
    ErrorSource,
    TruthDraft,
    default_sources,
    get_source,
    register_source,
    source_classes,
)
from .truth import TrueRobot, draw_truth, reference_model
from .virtual import SimulationResult, simulate

__all__ = [
    "SOURCES",
    "ErrorSource",
    "SimulationBudget",
    "SimulationResult",
    "SimulationSettings",
    "TrueRobot",
    "TruthDraft",
    "default_sources",
    "draw_truth",
    "get_source",
    "problem_from_plan",
    "reference_model",
    "register_source",
    "simulate",
    "simulation_budget",
    "simulation_settings",
    "source_classes",
]
