"""``robocal compensate CALIBRATED/ SCENARIO.toml -o corrected.csv [--format krl]``.

The scenario gives the machining path (its test poses: nominal commands, targets, wrenches) and
the nominal robot (the controller's model); the calibrated folder (``robocal identify -o``) the
robot to compensate for and, in ``report.json``, the predicted remaining error at those nodes.
``--format`` writes a robot program through ``robocal export``'s exporters instead of the table
(joint moves node to node from and back to the home pose, no pause, no dwell).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..errors import RobocalError

TABLE = "table"


def _predicted_covariance(folder: Path, nodes: int):
    """report.json's predicted covariance when it has one per node, else None (and why)."""
    report = folder / "report.json"
    if not report.is_file():
        return None, f"{report} not found: no predicted remaining error"
    try:
        data = json.loads(report.read_text(encoding="utf-8"))
        cov = (data.get("predicted") or {}).get("covariance")
    except (OSError, ValueError, AttributeError) as err:
        return None, f"cannot read {report}: {err}"
    if cov is None:
        return None, f"{report} has no prediction (identified without test poses)"
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (nodes, 3, 3):
        return None, (f"{report} predicts {len(cov)} test poses, the scenario has {nodes}: no "
                      "predicted remaining error (identify with this scenario)")
    return cov, None


def cmd_compensate(args) -> int:
    from ..cli import _load_scenario
    from ..files import check_output, write_atomic
    from ..program import controller_for, fixed_order, get_format
    from ..program.sequence import build_program
    from ..robot import load_robot
    from .compensate import compensate
    from .table_file import write_compensated_csv

    folder = Path(args.calibrated)
    if not folder.is_dir():
        raise RobocalError(f"{folder} is not a calibrated robot folder (robocal identify -o DIR)")
    out = check_output(args.output, [args.scenario, folder / "robot.urdf", folder / "robot.toml",
                                     folder / "report.json"], kind="report", option="-o")
    scenario = _load_scenario(args.scenario)  # with the test paths' IK bar on a terminal
    pb = scenario.problem
    nominal = pb.model.robot
    calibrated = load_robot(folder, tool_frame=nominal.tool_frame)  # a Path: "cal" is no robot name
    cov, note = _predicted_covariance(folder, len(pb.test_q))
    result = compensate(calibrated, nominal, pb.test_q, pb.test_wrench_world,
                        pb.test_position_world, predicted_covariance=cov,
                        quantile=getattr(pb, "quantile", 0.95),
                        gravity=bool(getattr(pb.model, "gravity", False)))
    comments = [f"robocal compensate {folder} {args.scenario}: {len(result.q_command)} nodes, "
                f"robot {nominal.name}",
                "targets in the robot base (world) frame; commands for the nominal controller "
                "model, geometric and compliance errors compensated"
                + (" (and the sag under the arm's weight)" if pb.model.gravity else "")]
    if args.format == TABLE:
        write_compensated_csv(result, out, nominal.joint_names, comments)
    else:
        fmt = get_format(args.format)
        conv = controller_for(nominal)
        fmt.check(conv)
        order = fixed_order(result.q_command, nominal, range(len(result.q_command)), None, conv)
        name = "".join(ch if ch.isalnum() else "_" for ch in out.stem) or "compensated"
        name = name if name[0].isalpha() else "p_" + name
        program = build_program(result.q_command, result.wrench_world, order, conv, name=name,
                                robot_name=nominal.name, dwell=0.0, speed=args.speed,
                                pause_for_load=False, header=comments)
        write_atomic(out, fmt.write(program))
    mm = 1e3
    print(f"{len(result.q_command)} nodes compensated for {folder} ({nominal.name}): correction "
          f"{result.correction.min() * mm:.3f}-{result.correction.max() * mm:.3f} mm, of which "
          f"deflection under the machining wrench up to {result.deflection.max() * mm:.3f} mm")
    print(f"  without compensation the calibrated robot would miss by up to "
          f"{result.uncompensated_error.max() * mm:.3f} mm; solver residual "
          f"{result.residual.max() * mm:.2e} mm")
    if result.predicted_rms_error is not None:
        print(f"  predicted remaining error: RMS up to {result.predicted_rms_error.max() * mm:.4f}"
              f" mm, {result.quantile:.0%} quantile up to "
              f"{result.predicted_quantile_error.max() * mm:.4f} mm")
    else:
        print(f"  note: {note}")
    print(f"written to {out}" + ("" if args.format == TABLE else f" ({args.format} program)"))
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from ..program import FORMATS

    p = subparsers.add_parser(
        "compensate", help="joint commands that put the calibrated robot on the machining path")
    p.add_argument("calibrated", metavar="CALIBRATED/", help="folder written by robocal identify")
    p.add_argument("scenario", metavar="SCENARIO.toml", help="the path (test poses) and wrenches")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="corrected.csv (the table), or the program file with --format")
    p.add_argument("--format", default=TABLE, choices=(TABLE, *FORMATS),
                   help="table (CSV, SI units; default) or a robot program format")
    p.add_argument("--speed", type=float, default=20.0, metavar="PERCENT",
                   help="program speed, %% of the axis maximum (programs only)")
    p.set_defaults(func=cmd_compensate)
    return p


__all__ = ["add_parser", "cmd_compensate"]
