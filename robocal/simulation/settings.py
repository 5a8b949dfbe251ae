"""The ``[simulation]`` table of a scenario: how many true robots, which error sources, how big.

Keys (SI units; every one optional)::

    [simulation]
    trials = 100                     # true robots drawn (each one measured and identified)
    seed = 0                         # default: [calibration] seed
    repeats = 1                      # measurements of every target per experiment
    sources = ["compliance", "placement", "tool_point"]   # default: every source enabled by
                                     # default (robocal.simulation.sources), in name order;
                                     # station_frame only counts with several [[tracker]]
    [simulation.placement]           # one table per source: its sizes (robocal.simulation.sources)
    length = 5e-4                    # m, standard deviation of each placement translation
    angle = 5e-4                     # rad, standard deviation of each placement rotation
    [simulation.tool_point]
    length = 5e-4                    # m, tool-point offsets
    [simulation.compliance]
    relative = 0.2                   # relative standard deviation of each joint compliance
    [simulation.station_frame]       # several [[tracker]]: the frames of stations 2..k
    length = 5e-4                    # m, angle = 1e-4 rad, per component

A table for a source not in ``sources`` is refused (it would be silently ignored).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ScenarioError
from .source import ErrorSource, default_sources, get_source, source_classes

SIMULATION_KEYS = ("trials", "seed", "repeats", "sources")
DEFAULT_TRIALS = 100


@dataclass(frozen=True)
class SimulationSettings:
    """What a virtual calibration draws.

    Attributes:
        trials: true robots drawn (>= 2).
        seed: seed every draw derives from (None: the plan's seed).
        repeats: measurements of every target per experiment (>= 1).
        sources: the error sources (:mod:`robocal.simulation.sources`) with their sizes.
    """

    trials: int = DEFAULT_TRIALS
    seed: int | None = None
    repeats: int = 1
    sources: tuple[ErrorSource, ...] | None = None

    def __post_init__(self):
        for key, low in (("trials", 2), ("repeats", 1)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ScenarioError(f"[simulation] {key} must be a whole number >= {low}, "
                                    f"got {value!r}")
        if self.seed is not None and (isinstance(self.seed, bool) or not isinstance(self.seed, int)
                                      or self.seed < 0):
            raise ScenarioError(f"[simulation] seed must be a whole number >= 0, got {self.seed!r}")
        if self.sources is None:
            object.__setattr__(self, "sources", default_sources())
        bad = [s for s in self.sources if not isinstance(s, ErrorSource)]
        if bad:
            raise ScenarioError(f"sources must be robocal.simulation.ErrorSource objects, got "
                                f"{bad[0]!r}")
        object.__setattr__(self, "sources", tuple(self.sources))


def simulation_settings(table: dict | None, where: str = "[simulation]") -> SimulationSettings:
    """The settings of a ``[simulation]`` table (None or {}: the defaults).

    Raises:
        ScenarioError: an unknown key or source, a bad value.
    """
    table = dict(table or {})
    classes = source_classes()
    valid = SIMULATION_KEYS + tuple(classes)
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown}; valid keys: "
                            f"{', '.join(SIMULATION_KEYS)} and one table per source "
                            f"({', '.join(classes)})")
    names = table.get("sources")
    if names is None:
        names = [name for name, cls in classes.items() if cls.enabled_by_default]
    elif not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"{where} sources must be a list of source names "
                            f"({', '.join(classes)}), got {names!r}")
    for name in classes:
        if name in table and name not in names:
            raise ScenarioError(f"{where}.{name} sets the sizes of a source that is not in "
                                f"sources = {names}: add it there or remove the table")
    sources = []
    for name in dict.fromkeys(names):
        sub = table.get(name)
        if sub is not None and not isinstance(sub, dict):
            raise ScenarioError(f"{where}.{name} must be a table of sizes")
        sources.append(get_source(name, sub, where))
    return SimulationSettings(table.get("trials", DEFAULT_TRIALS), table.get("seed"),
                              table.get("repeats", 1), tuple(sources))


__all__ = ["DEFAULT_TRIALS", "SIMULATION_KEYS", "SimulationSettings", "simulation_settings"]
