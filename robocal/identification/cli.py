"""The ``sheet`` and ``identify`` subcommands (registered by :func:`add_parsers`).

``robocal sheet PLAN.json -o measurements.csv [--repeats N] [--units si|mm-deg]`` writes the
measurement sheet of a plan. ``robocal identify SCENARIO.toml MEASUREMENTS.csv -o calibrated/
[--robust] [--no-cross-validation] [--outlier-k K]`` identifies the robot and writes
``calibrated/robot.urdf``, ``robot.toml``, ``tracker.toml`` and ``report.json``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cli_types import positive_float, positive_int
from ..errors import RobocalError


def cmd_sheet(args) -> int:
    from ..plan_reader import read_plan
    from .sheet import write_sheet

    plan = read_plan(args.plan)
    out = Path(args.output) if args.output else Path(args.plan).with_suffix(".measurements.csv")
    write_sheet(plan, out, repeats=args.repeats, units=args.units)
    m = plan.experiment_count
    k = 1 if plan.tool_points is None else len(plan.tool_points)
    lines = sum(1 for x in out.read_text(encoding="utf-8").splitlines()
                if x and not x.startswith("#")) - 1  # several stations: the pairs each sees
    print(f"measurement sheet written to {out}: {m} experiments x {args.repeats} repeat(s) x "
          f"{k} target(s)" + (f" from {len(plan.tracker['stations'])} stations"
                              if lines != m * args.repeats * k else "")
          + f" = {lines} lines to fill in")
    return 0


def identify_scenario(scenario, table, robust: bool = False, cross_validate: bool = True,
                      outlier_k: float | None = None):
    """:func:`.identify.identify` with the scenario's model, noise and test poses."""
    from .identify import OUTLIER_K, identify

    pb = scenario.problem
    return identify(pb.model, table, pb.sigma, pb.sigma_rot, pb.test_q, pb.test_wrench_world,
                    robust=robust, cross_validate=cross_validate,
                    outlier_k=OUTLIER_K if outlier_k is None else outlier_k)


def identified_compliance(ident) -> np.ndarray | None:
    """Compliance per chain joint: identified where identified, nominal elsewhere (or None)."""
    robot = ident.model.robot
    comp = None if robot.nominal_compliance is None else np.array(robot.nominal_compliance)
    for p, value in zip(ident.model.parameters, ident.values):
        if p.kind == "compliance":
            if comp is None:
                comp = np.zeros(robot.dof)
            comp[p.index] = value
    return comp


def write_identification(ident, folder, robot_source: str, measurements_file: str = "",
                         robust: bool = False) -> dict:
    """Write the calibrated folder and ``report.json``; returns the report dictionary."""
    from ..files import write_atomic
    from ..plan_file import dumps_plan
    from .calibrated import write_calibrated
    from .report import report_dict

    robot = ident.model.robot
    note = (f"robocal identify: {robot_source}, {ident.model.kind} model, "
            f"{ident.table.kind} measurement, {measurements_file or 'measurements'}")
    pivot = getattr(ident.applied.measurement, "pivot_world", None)
    est = ident.unmodelled
    error_terms = None if est is None else (est.unmodelled_error, est.accuracy_floor or 0.0)
    write_calibrated(folder, robot, ident.applied.robot, ident.tool_points,
                     identified_compliance(ident), ident.stations, ident.frames, pivot, note,
                     ident.applied.point_rotation_tool, error_terms)
    data = report_dict(ident, robot_source, measurements_file, robust)
    write_atomic(Path(folder) / "report.json", dumps_plan(data))
    return data


def cmd_identify(args) -> int:
    from ..cli import _load_scenario  # the test paths' IK nodes counted on a terminal
    from .measurements_file import read_measurements
    from .report import format_report

    scenario = _load_scenario(args.scenario)
    out = Path(args.output)
    parent = out.resolve().parent
    if not parent.is_dir():
        raise RobocalError(f"cannot write {out}: folder {parent} does not exist")
    table = read_measurements(args.measurements, scenario.robot,
                              scenario.problem.model.measurement.name)
    ident = identify_scenario(scenario, table, args.robust, not args.no_cross_validation,
                              args.outlier_k)
    write_identification(ident, out, scenario.robot_source, str(args.measurements), args.robust)
    print(format_report(ident, scenario.robot_source))
    print(f"\ncalibrated robot written to {out}/ (robot.urdf, robot.toml, tracker.toml, "
          "report.json)")
    return 0


def add_parsers(sub) -> None:
    """Add ``sheet`` and ``identify`` to the ``robocal`` subcommands."""
    p = sub.add_parser("sheet", help="write the measurement sheet of a plan (CSV to fill in)")
    p.add_argument("plan", metavar="PLAN.json")
    p.add_argument("-o", "--output", metavar="MEASUREMENTS.csv",
                   help="sheet to write (default: PLAN.measurements.csv)")
    p.add_argument("--repeats", type=positive_int, default=1, metavar="N",
                   help="measurements of every target per experiment (default 1)")
    p.add_argument("--units", choices=("si", "mm-deg"), default="si",
                   help="si: m and rad (default); mm-deg: mm and deg, as pendants and trackers show")
    p.set_defaults(func=cmd_sheet)
    p = sub.add_parser("identify", help="identify the robot from measurements and write the "
                                        "calibrated URDF and report")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    p.add_argument("measurements", metavar="MEASUREMENTS.csv")
    p.add_argument("-o", "--output", metavar="FOLDER", default="calibrated",
                   help="folder for robot.urdf, robot.toml, tracker.toml, report.json "
                        "(default: calibrated)")
    p.add_argument("--robust", action="store_true",
                   help="soft-L1 loss: outliers weigh less in the fit")
    p.add_argument("--no-cross-validation", action="store_true",
                   help="skip the leave-one-experiment-out cross-validation")
    p.add_argument("--outlier-k", type=positive_float, default=None, metavar="K",
                   help="report points whose residual exceeds K sigma (default 5)")
    p.set_defaults(func=cmd_identify)


__all__ = ["add_parsers", "cmd_identify", "cmd_sheet", "identified_compliance",
           "identify_scenario", "write_identification"]
