"""``robocal export PLAN.json --format FORMAT -o FILE``: the plan as a robot program.

The order of the plan file (``order``, ``home`` and, when there are detours, ``transitions``) is
used as written. A plan without ``order`` is ordered here (:func:`~robocal.program.order.
plan_order`, home = :func:`~robocal.program.order.default_home`, moves not checked: the program
says so). ``--scenario`` orders anew from the scenario's home pose and checks every move against
its constraints (the collision constraint among them); ``--file-order`` keeps the file's order.
The file is written atomically and never over the plan.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from .._version import __version__
from ..cli_types import real_number
from ..errors import InvalidInput, RobocalError, ScenarioError
from ..files import write_atomic
from .controller import controller_for
from .formats import FORMATS, get_format
from .order import HOME, Leg, OrderResult, default_home, fixed_order, order_from_file, plan_order
from .sequence import build_program
from .transitions import DEFAULT_RESOLUTION, feasibility_from_constraints

_seconds = real_number(lambda x: 0 <= x <= 3600, "--dwell takes seconds in [0, 3600], got {value}")
_percent = real_number(lambda x: 0 < x <= 100, "--speed takes a percentage in (0, 100], got {value}")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``export`` on the ``robocal`` subparsers."""
    p = subparsers.add_parser("export", help="write the plan as a robot program (KRL, RAPID, ...)")
    p.add_argument("plan", metavar="PLAN.json")
    p.add_argument("--format", required=True, choices=list(FORMATS), metavar="FORMAT",
                   help=f"program format: {', '.join(FORMATS)}")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="program file to write")
    p.add_argument("--dwell", type=_seconds, default=2.0, metavar="SECONDS",
                   help="standstill at each measurement pose for the tracker (default 2 s)")
    p.add_argument("--speed", type=_percent, default=20.0, metavar="PERCENT",
                   help="axis speed, percent of each axis' maximum (default 20)")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--scenario", metavar="SCENARIO.toml",
                     help="order the poses anew from this scenario's home pose, checking every "
                          "move against its constraints (default: the plan's order, if any)")
    how.add_argument("--file-order", action="store_true",
                     help="keep the experiments in the plan file's order")
    p.add_argument("--no-pause", action="store_true",
                   help="no stop for the operator at poses with a calibration load")
    p.set_defaults(func=cmd_export)
    return p


def _read(path: Path):
    """(raw dict, q (m, n), wrench_world (m, 6), robot, plan) of a plan file (checked by
    read_plan)."""
    from ..plan_reader import read_plan

    plan = read_plan(path)
    robot = plan.load_robot()
    raw = json.loads(path.read_text(encoding="utf-8-sig"))
    return raw, np.asarray(plan.q), np.asarray(plan.wrench_world), robot, plan


def _hung_weights(plan, where: str):
    """(masses (m,) kg, load_com m) of a plan with hung weights, else (None, None)."""
    if plan.loads is None and plan.mass is None:
        return None, None
    if plan.loads is None or plan.mass is None:
        raise ScenarioError(f"{where}: hung weights need both the top-level loads (kind, masses, "
                            "load_com) and a mass per experiment; the file has only "
                            + ("loads" if plan.mass is None else "the masses"))
    return np.asarray(plan.mass), tuple(plan.loads["load_com"])


def _order_of_file(raw: dict, q, robot, conv, where: str) -> OrderResult | None:
    if "order" not in raw:
        return None
    try:
        order = order_from_file(raw["order"], len(q), where)
        home = raw.get("home")
        home = default_home(robot) if home is None else robot.check_q(home, f"{where} home",
                                                                       within_limits=True)
    except InvalidInput as err:
        raise ScenarioError(str(err)) from err
    result = fixed_order(q, robot, order, home, conv)
    legs = raw.get("transitions")
    if not legs:
        return result
    if not isinstance(legs, list) or len(legs) != len(result.legs):
        raise ScenarioError(f"{where}: transitions must hold {len(result.legs)} legs (one per move "
                            f"home -> ... -> home), got {legs!r:.80}")
    out = []
    for k, (leg, entry) in enumerate(zip(result.legs, legs)):
        via = entry.get("via", []) if isinstance(entry, dict) else None
        if not isinstance(via, list) or not all(isinstance(v, int) and -1 <= v < len(q) for v in via):
            raise ScenarioError(f"{where}: transitions[{k}].via must list experiment indices, got {via!r}")
        out.append(Leg(leg.start, leg.end, tuple(via), float(entry.get("time", leg.time)),
                       entry.get("feasible")))
    return OrderResult(result.order, result.home, tuple(out), sum(leg.time for leg in out),
                       result.file_order_time, "plan file", checked=any(leg.feasible for leg in out))


def _scenario_inputs(path: str, robot):
    """(home, feasibility callback, what was checked) of a scenario."""
    from ..cli import _load_scenario  # with the test paths' IK bar on a terminal

    scenario = _load_scenario(path)
    problem = scenario.problem
    problem = problem() if callable(problem) else problem
    home = getattr(scenario, "home", None)
    if home is None:
        home = getattr(problem, "home", None)
    moves = getattr(problem, "transition_constraints", None)  # the floor itself, no clearance
    constraints = tuple(getattr(problem, "constraints", ()) if moves is None else moves)
    names = ", ".join(getattr(c, "name", type(c).__name__) for c in constraints) or "joint limits"
    return home, feasibility_from_constraints(robot, constraints), names


def _header(args, robot, conv, result: OrderResult, checked_against: str | None) -> list[str]:
    lines = [f"robocal {__version__} calibration program: {len(result.order)} measurement poses of "
             f"{Path(args.plan).name}, robot {robot.name}",
             f"controller {conv.family}, axes {' '.join(conv.axes)}: deg (mm for linear axes), "
             f"after the controller's joint signs and offsets "
             f"({conv.source or 'robot.toml [controller], cited in the robot README'})",
             f"order: {result.method}; travel {result.total_time:.1f} s at 100 % axis speed "
             f"(file order {result.file_order_time:.1f} s)",
             f"dwell {args.dwell:g} s at each pose; speed {args.speed:g} % of the axis maximum"]
    if checked_against is not None:
        lines.append(f"moves checked against {checked_against} at {DEFAULT_RESOLUTION.describe()}")
    elif result.checked:
        lines.append("moves checked when the plan was ordered (see the plan's transitions)")
    else:
        lines.append("moves NOT checked for collisions: run in T1 at low speed first")
    for k in result.refused:
        lines.append(f"WARNING: {_stop_name(k)} itself is refused by the cell's checks")
    for a, b in result.blocked:
        lines.append(f"WARNING: the move {_stop_name(a)} -> {_stop_name(b)} is refused by the "
                     "cell's checks and has no detour")
    return lines


def _stop_name(k: int) -> str:
    return "home" if k == HOME else f"experiment {k + 1}"


def cmd_export(args) -> int:
    plan_path, out = Path(args.plan), Path(args.output)
    if out.exists() and plan_path.exists() and os.path.samefile(out, plan_path):
        raise RobocalError(f"-o {out} is the plan file itself; choose another output file")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise RobocalError(f"cannot write {out}: folder {folder} does not exist")
    fmt = get_format(args.format)
    raw, q, w, robot, plan = _read(plan_path)
    masses, load_com = _hung_weights(plan, str(plan_path))
    conv = controller_for(robot)
    fmt.check(conv)
    checked_against = None
    result = None if (args.scenario or args.file_order) else _order_of_file(raw, q, robot, conv,
                                                                             str(plan_path))
    note = None
    if result is None:
        if args.file_order:
            result = fixed_order(q, robot, range(len(q)), None, conv)
        elif args.scenario:
            home, feasible, checked_against = _scenario_inputs(args.scenario, robot)
            result = plan_order(q, robot, home, feasible, controller=conv)
        else:
            result = plan_order(q, robot, None, None, controller=conv)
            note = ("note: the plan has no order; ordered here from the default home pose "
                    "without collision checks (give --scenario to check the moves)")
    if not np.any(w):
        w = np.zeros_like(w)
    name = "".join(ch if ch.isalnum() else "_" for ch in out.stem) or "robocal_plan"
    name = name if name[0].isalpha() else "p_" + name
    header = _header(args, robot, conv, result, checked_against)
    if masses is not None:
        c = load_com
        header.append("loads: hung weights of " + ", ".join(f"{m:g}" for m in plan.loads["masses"])
                      + f" kg, centre of mass at [{c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}] m in the "
                      "tool frame; the program starts with no mass hung")
    program = build_program(q, w, result, conv, name=name, robot_name=robot.name,
                            dwell=args.dwell, speed=args.speed, pause_for_load=not args.no_pause,
                            header=header, masses=masses, load_com=load_com)
    write_atomic(out, fmt.write(program))
    if note:
        print(note)
    for k in result.refused:
        print(f"warning: {_stop_name(k)} itself is refused by the cell's checks")
    for a, b in result.blocked:
        print(f"warning: the move {_stop_name(a)} -> {_stop_name(b)} is refused by the cell's "
              "checks and has no detour")
    print(f"{fmt.name} program with {program.measure_count} measurement poses "
          f"({len(program.stops)} moves incl. home and via poses), order {result.method}, "
          f"travel {result.total_time:.1f} s at full speed (file order "
          f"{result.file_order_time:.1f} s), written to {out}")
    return 0


__all__ = ["add_parser", "cmd_export"]
