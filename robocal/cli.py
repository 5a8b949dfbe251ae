"""The ``robocal`` command line: ``main(argv=None)`` over argparse subcommands.

User mistakes (a :class:`~robocal.errors.RobocalError`) print one line ``robocal: error: ...``
and exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from ._version import __version__
from .cli_types import jobs as jobs_argument
from .cli_types import real_number
from .criteria import CRITERIA
from .errors import RobocalError

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


def _progress_bar(enabled: bool, scenario=None):
    """A ``progress(stage, done, total, work=None)`` callback drawing one bar per stage on stderr
    (TTY only, :mod:`robocal.progress`: the work done inside each stage, the seconds spent), and
    its ``close``. With a scenario, the resource estimate of :mod:`robocal.planning.budget` is
    printed first when the run will take more than 10 s or 1 GB, and the bars show it."""
    if not enabled:
        return None, lambda: None
    from .progress import StageProgress

    stages = None
    if scenario is not None:
        from .planning.budget import estimate

        try:
            budget = estimate(scenario.problem, scenario.options, scenario.candidates)
        except Exception:  # the planner's own checks say what is wrong
            budget = None
        if budget is not None:
            stages = budget.stage_seconds
            if budget.seconds > 10 or budget.memory_bytes > 1e9:
                print(f"robocal: {budget.describe()}; Ctrl-C keeps the best plan found so far",
                      file=sys.stderr, flush=True)
    bars = StageProgress(stages, enabled=True)
    return bars, bars.close


def _load_scenario(path, quiet: bool = False):
    """:func:`robocal.scenario.load_scenario` with a bar counting the test paths' IK nodes on a
    terminal (:mod:`robocal.progress`, stage ``path``)."""
    from .progress import StageProgress
    from .scenario import load_scenario

    bars = StageProgress(enabled=not quiet, first=None)
    try:
        return load_scenario(path, progress=bars if bars.enabled else None)
    finally:
        bars.close()


def _mm(x: float) -> str:
    if not math.isfinite(x):
        return "n/a"
    return f"{x * 1e3:.4f}" if x == 0 or abs(x) >= 1e-6 else f"{x * 1e3:.3g}"  # never "0.0000"


def _plan(scenario, criterion=None, quiet: bool = False, jobs: int = 1, scheduler=None):
    from dataclasses import replace

    from .batch import plan_executor
    from .planning.planner import plan_experiments

    options = scenario.options if criterion is None else replace(scenario.options,
                                                                  criterion=criterion)
    progress, close = _progress_bar(not quiet, replace(scenario, options=options))
    try:
        with plan_executor(jobs, scheduler) as (executor, workers):
            return plan_experiments(scenario.problem, options, executor=executor,
                                    progress=progress, candidates=scenario.candidates,
                                    workers=workers)
    finally:
        close()


def _plan_for_target(scenario, target: float, out: Path, quiet: bool = False, jobs: int = 1):
    """Plan the fewest experiments reaching ``target`` (m), write the plan with its ``target``
    key, print the summary and the search (robocal.planning.target)."""
    from concurrent.futures import ProcessPoolExecutor

    from .files import write_atomic
    from .plan_file import dumps_plan, plan_to_dict
    from .plan_output import destination
    from .planning.target import plan_for_target, target_lines

    progress, close = _progress_bar(not quiet)
    executor = (ProcessPoolExecutor(max_workers=jobs, initializer=_one_blas_thread)
                if jobs > 1 else None)
    try:
        search = plan_for_target(scenario.problem, scenario.options, target, executor=executor,
                                 progress=progress, candidates=scenario.candidates)
    finally:
        close()
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
    data = plan_to_dict(search.plan, scenario.robot_source)
    data["target"] = search.to_dict()
    written = destination(out, search.plan.diagnostics.interrupted, scenario.input_files)
    write_atomic(written, dumps_plan(data))
    print(_summary(search.plan))
    print("\n".join(target_lines(search)))
    return search.plan, written


_target_error = real_number(lambda x: 0 < x < 1, "--target-error takes metres, a number between 0 "
                            "and 1 (2e-5 for 0.02 mm), got {value}")


def _one_blas_thread() -> None:
    """Worker initialiser: one BLAS thread per process (the planner's small matrices)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def _summary(plan) -> str:
    from .cell.text import cell_columns, cell_header, cell_lines, tour_lines

    ev, problem, model = plan.evaluation, plan.problem, plan.problem.model
    robot = model.robot
    lines = [
        f"robot {robot.name} ({robot.dof} joints, tool frame {robot.tool_frame}); "
        f"{model.kind} calibration, {model.measurement.name} measurement, "
        f"sigma = {problem.sigma * 1e3:g} mm",
        f"{len(model.parameter_names)} identified parameters"
        + (f", {len(model.dropped)} dropped (see the plan file)" if model.dropped else ""),
        f"{len(plan.q)} experiments for criterion {plan.options.criterion.name}"
        + (" chosen among the user's candidate poses" if plan.diagnostics.user_pool else "")
        + ":",
    ]
    names = "  ".join(f"{n[:10]:>10}" for n in robot.joint_names)
    width = 0 if ev.cell is None else 28 if model.uses_wrench else 9  # align the cell columns
    lines.append(f"    #  {names}   {'force [N]':<{width}}" + cell_header(ev.cell))
    order = range(len(plan.q)) if plan.order is None else plan.order.order
    for k in order:  # in execution order, numbered as in the plan file (from 1)
        q, w = plan.q[k], plan.wrench_world[k]
        vals = "  ".join(f"{(np.degrees(v) if kind != 'prismatic' else v * 1e3):10.2f}"
                         for v, kind in zip(q, robot.joint_kinds))
        force = f"[{w[0]:8.1f} {w[1]:8.1f} {w[2]:8.1f}]" if model.uses_wrench else "-"
        lines.append(f"  {k + 1:3d}  {vals}   {force:<{width}}" + cell_columns(ev.cell, k))
    lines.append("  (angles in deg, prismatic joints in mm"
                 + ("; in execution order" if plan.order is not None else "") + ")")
    lines += tour_lines(plan.order) + cell_lines(ev.cell)
    for constraint in problem.constraints:
        lines.append(f"constraint {constraint.name} ({constraint.requirement()}): smallest "
                     f"margin {np.min(ev.constraint_margins[constraint.name]):.4g}")
    lines.append(f"predicted RMS position error at the {len(ev.rms_error)} test pose(s): "
                 f"max {_mm(ev.max_rms_error)} mm, mean {_mm(float(np.mean(ev.rms_error)))} mm")
    from .planning.prediction_keys import prediction_lines

    lines += prediction_lines(ev, problem)
    from .unmodelled_error import summary_lines

    lines += summary_lines(ev)
    lb = plan.lower_bound
    pool = "the user's candidate poses" if plan.diagnostics.user_pool else "the candidate pool"
    if lb is not None:
        if lb.below_pool_bound:
            lines.append(f"no plan drawn from {pool} can do better than {_mm(lb.max_rms_error)} mm "
                         f"(certified bound); refinement moved the poses off the pool, where "
                         f"that bound does not apply, and gained {-lb.gap:.1%} more")
        else:
            lines.append(f"certified lower bound over {pool}: {_mm(lb.max_rms_error)}"
                         f" mm (plan within {lb.gap:.1%} of it)")
    d = plan.diagnostics
    lines.append(f"searched {d.pool_size} candidates, {d.starts_run} starts, {d.sweeps} sweeps"
                 + (", refined" if d.refined else "") + f" in {d.seconds:.1f} s")
    if d.optimality_note:
        lines.append(d.optimality_note)
    if d.interrupted:
        lines.append("interrupted: this is the best plan found before Ctrl-C")
    return "\n".join(lines)


def cmd_plan(args) -> int:
    from dataclasses import replace

    from .errors import as_scenario_error
    from .plan_file import write_plan
    from .plan_output import destination, kept_message, plan_output

    scenario = _load_scenario(args.scenario, args.quiet)
    out = plan_output(scenario, args.output)  # inputs, kind, folder: checked before planning
    if args.criterion is not None:
        scenario = replace(scenario, options=as_scenario_error(lambda: replace(
            scenario.options, criterion=args.criterion), "--criterion"))
    target = args.target_error if args.target_error is not None else scenario.target_rms_error
    if target is None:
        plan = _plan(scenario, quiet=args.quiet, jobs=args.jobs, scheduler=args.scheduler)
        written = destination(out, plan.diagnostics.interrupted, scenario.input_files)
        write_plan(plan, scenario.robot_source, written)
        print(_summary(plan))
    else:
        plan, written = _plan_for_target(scenario, target, out, quiet=args.quiet, jobs=args.jobs)
    print(kept_message(out, written) or f"plan written to {out}")
    return EXIT_INTERRUPTED if plan.diagnostics.interrupted else 0


def cmd_evaluate(args) -> int:
    from .cell.text import evaluate_cell_lines
    from .evaluation import evaluate
    from .plan_match import compare_plan
    from .plan_reader import read_plan

    scenario = _load_scenario(args.scenario)
    problem = scenario.problem
    model = problem.model
    robot = model.robot
    plan = read_plan(args.plan)
    match = compare_plan(plan, scenario)
    if match.refusals:
        raise RobocalError(f"{plan.where} does not belong to scenario {args.scenario}: "
                           + "; ".join(match.refusals)
                           + "; evaluate it with a scenario for the robot it was made for")
    plan = plan.with_robot(robot)  # joint limits
    for note in match.notes:
        print(f"note: the plan differs from the scenario: {note}")
    w = plan.wrench_world if model.uses_wrench else np.zeros_like(plan.wrench_world)
    ev = evaluate(model, plan.q, w, problem.test_q, problem.test_wrench_world, problem.sigma,
                  problem.sigma_rot, constraints=problem.constraints, robot=robot,
                  line_of_sight=problem.line_of_sight, unmodelled_error=problem.unmodelled_error,
                  accuracy_floor=problem.accuracy_floor)
    print(f"{plan.experiment_count} experiments of {args.plan} on {robot.name}, {model.kind} "
          f"calibration, sigma = {problem.sigma * 1e3:g} mm, {len(ev.rms_error)} test poses")
    print(f"  max RMS position error   {_mm(ev.max_rms_error)} mm")
    print(f"  mean RMS position error  {_mm(float(np.mean(ev.rms_error)))} mm")
    from .planning.prediction_keys import prediction_lines
    from .unmodelled_error import summary_lines

    for line in prediction_lines(ev, problem) + summary_lines(ev):
        print(f"  {line}")
    for key, value in ev.criteria.items():
        if key != "max_rms_error":
            unit = CRITERIA[key].unit if key in CRITERIA else ""
            print(f"  {key:<24} {value:.6g}" + (f" {unit}" if unit else ""))
    for constraint in problem.constraints:
        low = ev.constraint_margins[constraint.name]
        bad = np.flatnonzero(low < -1e-9)
        if bad.size:
            print(f"  warning: experiment(s) {', '.join(str(k + 1) for k in bad)} violate the "
                  f"{constraint.name} constraint ({constraint.requirement()}); smallest margin "
                  f"{low.min():.4g}")
    for line in evaluate_cell_lines(plan, ev.cell):
        print(line)
    force = np.linalg.norm(w[:, :3], axis=1)
    if model.uses_wrench and np.any(force > scenario.options.force_max * (1 + 1e-9)):
        print(f"  warning: forces up to {force.max():.1f} N exceed force_max = "
              f"{scenario.options.force_max:g} N")
    return 0


def cmd_compare(args) -> int:
    names = args.criteria or list(CRITERIA)
    for name in names:
        if name not in CRITERIA:
            raise RobocalError(f"unknown criterion {name!r}; valid: {', '.join(CRITERIA)}")
    scenario = _load_scenario(args.scenario, args.quiet)
    target = args.target_error if args.target_error is not None else scenario.target_rms_error
    if target is not None:
        return _compare_for_target(scenario, names, target, quiet=args.quiet)
    problem = scenario.problem
    rows = []
    for name in names:
        t = time.perf_counter()
        plan = _plan(scenario, name, quiet=args.quiet, jobs=args.jobs)
        rows.append((name, plan, time.perf_counter() - t))
    ref = next((p.evaluation.max_rms_error for c, p, _ in rows if c == "test-pose"), None)
    from .unmodelled_error import summary_lines

    terms = summary_lines(rows[0][1].evaluation)[0].split(" (")[0] if rows else ""
    print(f"{problem.model.robot.name}, {problem.model.kind} calibration, "
          f"{scenario.options.experiments} experiments, sigma = {problem.sigma * 1e3:g} mm, "
          f"{len(problem.test_q)} test poses; {terms}")
    print(f"{'criterion':<14} {'max RMS [mm]':>13} {'mean RMS [mm]':>14} {'vs test-pose':>13} "
          f"{'time [s]':>9}")
    for name, plan, dt in rows:
        ev = plan.evaluation
        rel = f"{ev.max_rms_error / ref - 1:+.1%}" if ref else ""
        print(f"{name:<14} {_mm(ev.max_rms_error):>13} {_mm(float(np.mean(ev.rms_error))):>14} "
              f"{rel:>13} {dt:>9.1f}")
    return 0


def _compare_for_target(scenario, names, target: float, quiet: bool = False) -> int:
    """``compare`` of a scenario with a target accuracy: the fewest experiments each criterion's
    plan needs to reach ``target`` (m) at every test pose (robocal.planning.target)."""
    from dataclasses import replace

    from .planning.target import TargetUnreachable, plan_for_target

    problem = scenario.problem
    print(f"{problem.model.robot.name}, {problem.model.kind} calibration, target max RMS error "
          f"{_mm(target)} mm, sigma = {problem.sigma * 1e3:g} mm, {len(problem.test_q)} test "
          "poses: the fewest experiments each criterion needs")
    print(f"{'criterion':<14} {'experiments':>11} {'max RMS [mm]':>13} {'mean RMS [mm]':>14} "
          f"{'time [s]':>9}")
    for name in names:
        options = replace(scenario.options, criterion=name)
        progress, close = _progress_bar(not quiet, replace(scenario, options=options))
        t = time.perf_counter()
        try:
            search = plan_for_target(problem, options, target, progress=progress,
                                     candidates=scenario.candidates)
        except TargetUnreachable as err:
            close()
            print(f"{name:<14} {'not reached':>11}   ({err})")
            continue
        close()
        ev = search.plan.evaluation
        print(f"{name:<14} {len(search.plan.q):>11} {_mm(ev.max_rms_error):>13} "
              f"{_mm(float(np.mean(ev.rms_error))):>14} {time.perf_counter() - t:>9.1f}")
    return 0


def cmd_robots(args) -> int:
    from .registry import available_robots
    from .robot import load_robot

    print(f"{'name':<24} {'DOF':>3} {'reach [m]':>9}  source")
    for name, entry in available_robots().items():
        try:
            robot = load_robot(name)
            dof, reach = str(robot.dof), f"{robot.reach(samples=400):.3f}"
        except RobocalError as err:
            dof, reach = "?", f"unloadable: {err}"
        print(f"{name:<24} {dof:>3} {reach:>9}  {entry.origin}: {entry.description}")
    print("reach: largest distance of the tool point from the first revolute axis' origin, sampled "
          "inside the joint limits (data sheets quote the wrist centre's)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robocal",
        description="Plan calibration experiments (measurement poses and forces) for robot arms.")
    parser.add_argument("--version", action="version", version=f"robocal {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("plan", help="plan the experiments of a scenario and write the plan file")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    p.add_argument("-o", "--output", metavar="PLAN.json",
                   help="plan file to write (default: SCENARIO.plan.json)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument("-j", "--jobs", type=jobs_argument, default=1, metavar="N",
                   help="run the exchange starts in N processes and the bound and exchange "
                        "on N threads (same plan, faster on N cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run the exchange starts on this Dask scheduler (robocal[dask])")
    p.add_argument("--criterion", metavar="NAME", choices=list(CRITERIA),
                   help="plan for this criterion instead of [calibration] criterion "
                        f"({', '.join(CRITERIA)})")
    p.add_argument("--target-error", type=_target_error, default=None, metavar="M",
                   help="plan the fewest experiments whose max predicted RMS error is at most M "
                        "metres (e.g. 2e-5 = 0.02 mm) instead of [calibration] experiments")
    p.set_defaults(func=cmd_plan)
    p = sub.add_parser("evaluate", help="recompute every measure of a plan for a scenario")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    p.add_argument("plan", metavar="PLAN.json")
    p.set_defaults(func=cmd_evaluate)
    p = sub.add_parser("compare", help="plan with every criterion and compare the accuracy")
    p.add_argument("scenario", metavar="SCENARIO.toml")
    p.add_argument("--criteria", nargs="+", metavar="CRITERION",
                   help=f"criteria to compare (default: all of {', '.join(CRITERIA)})")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument("-j", "--jobs", type=jobs_argument, default=1, metavar="N",
                   help="run the exchange starts in N processes")
    p.add_argument("--target-error", type=_target_error, metavar="M",
                   help="compare the fewest experiments each criterion needs to reach this max RMS "
                        "error (m; default: [calibration] target_rms_error, if the scenario has it)")
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser("robots", help="list the available robots")
    p.set_defaults(func=cmd_robots)
    from .viz import add_plot_parser, add_view_parser

    add_view_parser(sub)
    add_plot_parser(sub)
    from .program.cli import add_parser as add_export_parser

    add_export_parser(sub)
    from .identification.cli import add_parsers as add_identification_parsers

    add_identification_parsers(sub)
    from .simulation.cli import add_parser as add_simulate_parser

    add_simulate_parser(sub)
    from .batch import add_parser as add_batch_parser

    add_batch_parser(sub)
    from .compensation.cli import add_parser as add_compensate_parser

    add_compensate_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RobocalError as err:
        print(f"robocal: error: {err}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("robocal: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
