"""The motion sequence a robot program runs: home, the measurement poses in the plan's order (with
any via poses of detours), home.

At each measurement pose the operator applies the calibration wrench the plan asks for (the
program pauses for it when there is one), and the arm stands still for ``dwell`` seconds while
the laser tracker measures. With hung weights (a plan whose ``loads`` are ``weights``) the load
is a mass to hang at the tool instead: the program names it, and pauses where the operator hangs,
swaps, keeps or removes a mass (:meth:`Program.mass_change`, :func:`mass_step_text`); it does not
pause between two unloaded poses. Joint values are URDF values (rad or m); exporters convert
them with the controller convention (:mod:`robocal.program.controller`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
from .controller import ControllerConvention
from .order import HOME, OrderResult


@dataclass(frozen=True, eq=False)
class Stop:
    """One target of the program.

    Attributes:
        q: (n,) URDF joint values, rad or m. kind: ``"home"``, ``"via"`` or ``"measure"``.
        experiment: index into the plan's experiments (measure and via stops), else None.
        wrench_world: (6,) N, N·m at the working point, world axes (measure stops), else None.
        mass: the mass hung at the tool, kg (0: none), for hung weights (measure stops), else None.
    """

    q: np.ndarray
    kind: str
    experiment: int | None = None
    wrench_world: np.ndarray | None = None
    mass: float | None = None


@dataclass(frozen=True, eq=False)
class Program:
    """A measurement program, ready for an exporter.

    Attributes:
        name: program / module name (letters, digits, underscores). robot_name: for comments.
        stops: home, ..., home. controller: the joint convention and axis speeds.
        dwell: s of standstill at each measurement pose. speed: % of the axis maximum speeds.
        pause_for_load: stop for the operator at each pose with a non-zero wrench (hung
            weights: where a mass is hung, kept or removed, :meth:`pauses_at`).
        header: comment lines for the top of the file (plan, order, checks).
        load_com: with hung weights, the masses' centre of mass in the tool frame, m (the
            measure stops then carry their ``mass``); None for a free force.
    """

    name: str
    robot_name: str
    stops: tuple[Stop, ...]
    controller: ControllerConvention
    dwell: float = 2.0
    speed: float = 20.0
    pause_for_load: bool = True
    header: tuple[str, ...] = ()
    load_com: tuple[float, float, float] | None = None

    @property
    def hung_weights(self) -> bool:
        """True: the loads are masses to hang (the measure stops carry ``mass``)."""
        return self.load_com is not None

    @property
    def measure_count(self) -> int:
        return sum(1 for s in self.stops if s.kind == "measure")

    def controller_values(self) -> np.ndarray:
        """(s, n) controller values of every stop, deg or mm."""
        return self.controller.to_controller(np.array([s.q for s in self.stops]))

    def urdf_values(self) -> np.ndarray:
        """(s, n) URDF values of every stop, rad or m."""
        return np.array([s.q for s in self.stops])

    def stop_label(self, k: int) -> str:
        """``home``, ``via (experiment 3)`` or ``pose 2 of 5: experiment 7`` (1-based)."""
        s = self.stops[k]
        if s.kind == "home":
            return "home"
        if s.kind == "via":
            return f"via experiment {s.experiment + 1} (no measurement)"
        done = sum(1 for t in self.stops[:k + 1] if t.kind == "measure")
        return f"pose {done} of {self.measure_count}: experiment {s.experiment + 1}"

    def load_text(self, k: int) -> str:
        """Words for the load of measure stop k: :func:`wrench_text`, or with hung weights
        :func:`mass_text`."""
        s = self.stops[k]
        if self.hung_weights:
            return mass_text(s.mass, self.load_com)
        return wrench_text(s.wrench_world)

    def mass_change(self, k: int) -> tuple[float, float]:
        """(mass hung before, mass to hang) at measure stop k, kg (hung weights): the program
        starts with no mass; the one before is that of the previous measure stop."""
        before = 0.0
        for s in self.stops[:k]:
            if s.kind == "measure":
                before = float(s.mass)
        return before, float(self.stops[k].mass)

    def pause_message(self, k: int, then: str) -> str:
        """The operator's message at the pause of measure stop k, for controllers that show one
        (RAPID's TPWrite, URScript's popup): apply the load, or with hung weights
        :func:`mass_step_text` and ``then`` (what the operator does next, e.g. ``"restart"``)."""
        e = self.stops[k].experiment + 1
        if not self.hung_weights:
            return f"Apply the load of experiment {e}"
        step = mass_step_text(*self.mass_change(k))
        return f"{step[0].upper()}{step[1:]} (experiment {e}), then {then}"

    def pauses_at(self, k: int) -> bool:
        """The program stops for the operator at measure stop k: a free force, when it applies
        one (:func:`has_load`); hung weights, when a mass is to hang there or was hung before
        (to hang, swap, keep or remove it). Never with ``pause_for_load`` off."""
        if not self.pause_for_load:
            return False
        if self.hung_weights:
            return max(self.mass_change(k)) > 0
        return has_load(self.stops[k])


def wrench_text(wrench_world) -> str:
    """Words for the calibration load, ASCII: ``apply 850.0 N along [+0.000, +0.000, -1.000]
    (world)`` plus the moment when there is one; ``no load`` for zero."""
    if wrench_world is None:
        return "no load"
    w = np.asarray(wrench_world, dtype=float)
    f, m = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
    parts = []
    if f > 1e-9:
        d = w[:3] / f
        parts.append(f"apply {f:.1f} N along [{d[0]:+.3f}, {d[1]:+.3f}, {d[2]:+.3f}] (world)")
    if m > 1e-9:
        d = w[3:] / m
        parts.append(f"moment {m:.1f} N.m about [{d[0]:+.3f}, {d[1]:+.3f}, {d[2]:+.3f}] (world)")
    return "; ".join(parts) if parts else "no load"


def mass_text(mass: float, load_com) -> str:
    """Words for a hung mass, ASCII: ``hang the 100 kg mass (its centre of mass at [0.000,
    0.000, 0.100] m in the tool frame)``; ``no mass (unloaded)`` for 0."""
    if mass <= 0:
        return "no mass (unloaded)"
    c = load_com
    return (f"hang the {mass:g} kg mass (its centre of mass at [{c[0]:.3f}, {c[1]:.3f}, "
            f"{c[2]:.3f}] m in the tool frame)")


def mass_step_text(before: float, mass: float) -> str:
    """What the operator does before measuring, in words: ``hang the 100 kg mass``, ``replace
    the 50 kg mass by the 100 kg mass``, ``keep the 100 kg mass hung (unchanged)``, ``remove the
    100 kg mass`` (``nothing to hang`` when neither is hung)."""
    if mass > 0 and before <= 0:
        return f"hang the {mass:g} kg mass"
    if mass > 0 and before == mass:
        return f"keep the {mass:g} kg mass hung (unchanged)"
    if mass > 0:
        return f"replace the {before:g} kg mass by the {mass:g} kg mass"
    if before > 0:
        return f"remove the {before:g} kg mass"
    return "nothing to hang"


def has_load(stop: Stop) -> bool:
    return stop.wrench_world is not None and bool(np.any(np.abs(stop.wrench_world) > 1e-9))


def build_program(q, wrench_world, order: OrderResult, controller: ControllerConvention, *,
                  name: str = "robocal_plan", robot_name: str = "", dwell: float = 2.0,
                  speed: float = 20.0, pause_for_load: bool = True,
                  header=(), masses=None, load_com=None) -> Program:
    """The program of a plan: experiments q (m, n) with wrenches (m, 6), in ``order``'s stops.

    ``masses`` (m,) kg and ``load_com`` ([x, y, z] m, tool frame): the hung weights of a plan
    whose loads are masses (``PlanFile.mass``, ``PlanFile.loads["load_com"]``), both or neither.
    """
    if not (isinstance(dwell, (int, float)) and math.isfinite(dwell) and 0 <= dwell <= 3600):
        raise InvalidInput(f"--dwell takes seconds in [0, 3600], got {dwell!r}")
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0 < speed <= 100):
        raise InvalidInput(f"--speed takes a percentage in (0, 100], got {speed!r}")
    q = np.asarray(q, dtype=float)
    w = np.asarray(wrench_world, dtype=float)
    if (masses is None) != (load_com is None):
        raise InvalidInput("hung weights need both the masses (kg, one per experiment) and "
                           "load_com ([x, y, z], m, tool frame), or neither")
    if masses is not None:
        masses = np.asarray(masses, dtype=float)
        if masses.shape != (len(q),) or not np.all(np.isfinite(masses) & (masses >= 0)):
            raise InvalidInput(f"masses must hold {len(q)} masses >= 0 in kg (one per "
                               f"experiment), got {masses.tolist()!r:.80}")
        load_com = tuple(float(c) for c in load_com)
    stops = []
    for pose, measured in order.stops():
        if pose == HOME:
            stops.append(Stop(np.asarray(order.home, dtype=float), "home"))
        elif measured:
            stops.append(Stop(q[pose], "measure", pose, w[pose],
                              None if masses is None else float(masses[pose])))
        else:
            stops.append(Stop(q[pose], "via", pose))
    return Program(name, robot_name, tuple(stops), controller, float(dwell), float(speed),
                   pause_for_load, tuple(header), load_com)


__all__ = ["Program", "Stop", "build_program", "has_load", "mass_step_text", "mass_text",
           "wrench_text"]
