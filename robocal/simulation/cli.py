"""``robocal simulate PLAN.json --trials N [--scenario S.toml] [-o DIR] [-j N | --scheduler URL]``.

Virtual calibration of a plan (:func:`robocal.simulate`): the plan file gives the robot, model,
noise, experiments, test poses and, planned with a tracker, what it sees at each experiment
(:mod:`.recorded_sight`; ``--scenario`` instead takes them from the scenario, and its
``[simulation]`` table the trials, sources and sizes); ``--sources`` picks the error sources
(default sizes, or the scenario's). Prints predicted against empirical errors; ``-o DIR`` writes
``DIR/simulation.json`` (:mod:`.result_file`) and ``DIR/simulation.png`` (:mod:`.plot`).
``-j N`` runs the trials in N processes, ``--scheduler tcp://HOST:8786`` on a Dask cluster
(:mod:`.dispatch`; the same file). The work is estimated first (:mod:`.budget`): printed when it
is over 10 s, and the progress bar shows it.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from dataclasses import replace
from pathlib import Path

from ..cli_types import positive_int
from ..errors import RobocalError


@contextlib.contextmanager
def trial_executor(jobs: int = 1, scheduler: str | None = None, timeout: float | None = None):
    """``(executor, workers)`` for :func:`robocal.simulate`: a Dask client with a scheduler
    (reached within ``timeout`` s, :func:`robocal.batch.dask_client`), a process pool with
    ``jobs > 1``, else (None, 1)."""
    if scheduler:
        from ..batch import dask_session
        from .dispatch import executor_workers

        with dask_session(scheduler, timeout) as client:
            yield client, executor_workers(client)
    else:
        from ..batch import process_pool

        with process_pool(jobs) as executor:
            yield executor, max(1, jobs)


def _progress(quiet: bool, budget, workers: int):
    """The progress bar of the trials (with the estimate) and its close; the estimate is printed
    first when it is over 10 s."""
    if quiet:
        return None, lambda: None
    from ..progress import StageProgress

    if budget.wall_seconds(workers) > 10:
        print(f"robocal: {budget.describe(workers)}", file=sys.stderr, flush=True)
    bars = StageProgress({"trials": budget.wall_seconds(workers)}, enabled=True)
    return bars, bars.close


def cmd_simulate(args) -> int:
    from ..files import check_output
    from ..models.stations import robot_model
    from ..plan_reader import read_plan
    from .budget import simulation_budget
    from .plan_problem import problem_from_plan
    from .plot import plot_simulation
    from .result_file import simulation_table, write_simulation
    from .settings import SimulationSettings
    from .source import get_source
    from .stations import trial_visibility
    from .virtual import simulate

    folder = None
    if args.output:
        folder = Path(args.output)
        if folder.exists() and not folder.is_dir():
            raise RobocalError(f"-o {folder} is a file; give a folder for simulation.json and "
                               "simulation.png")
        parent = folder.parent if str(folder.parent) else Path(".")
        if not parent.is_dir():
            raise RobocalError(f"cannot write {folder}: folder {parent} does not exist")
    if args.scenario:
        from ..cli import _load_scenario  # the test paths' IK nodes counted on a terminal

        scenario = _load_scenario(args.scenario, args.quiet)
        plan = read_plan(args.plan, robot=scenario.robot)
        problem = scenario.problem
        settings = scenario.simulation or SimulationSettings()
    else:
        plan = read_plan(args.plan)
        problem = problem_from_plan(plan)
        settings = SimulationSettings()
    if args.sources is not None:
        by_name = {s.name: s for s in settings.sources}
        names = [n.strip() for n in args.sources.split(",") if n.strip()]
        settings = replace(settings, sources=tuple(
            by_name.get(n) or get_source(n, None, "--sources") for n in names))
    if args.trials is not None:
        settings = replace(settings, trials=args.trials)
    if args.repeats is not None:
        settings = replace(settings, repeats=args.repeats)
    seed = args.seed if args.seed is not None else (
        settings.seed if settings.seed is not None else (plan.seed or 0))
    if folder is not None:
        folder.mkdir(exist_ok=True)
        check_output(folder / "simulation.json", [args.plan, args.scenario], kind="plan")
        check_output(folder / "simulation.png", [args.plan, args.scenario], kind="plot")
    budget = simulation_budget(robot_model(problem.model), plan.q, settings.trials,
                               settings.repeats, len(problem.test_q),
                               trial_visibility(problem, plan.q))
    with trial_executor(args.jobs, args.scheduler) as (executor, workers):
        progress, close = _progress(args.quiet, budget, workers)
        try:
            result = simulate(problem, plan.q, plan.wrench_world, settings, executor=executor,
                              progress=progress, seed=seed)
        finally:
            close()
    print(simulation_table(result))
    print(f"{result.trials} trials in {result.seconds:.1f} s")
    if folder is not None:
        write_simulation(result, folder / "simulation.json", plan=str(args.plan))
        plot_simulation(result, folder / "simulation.png")
        print(f"written {folder / 'simulation.json'} and {folder / 'simulation.png'}")
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from ..cli_types import jobs as _jobs

    p = subparsers.add_parser("simulate", help="virtual calibration of a plan: draw true robots, "
                              "identify, compare the errors with the prediction")
    p.add_argument("plan", metavar="PLAN.json")
    p.add_argument("--trials", type=positive_int, default=None, metavar="N",
                   help="true robots to draw (default: [simulation] trials, else 100)")
    p.add_argument("--scenario", metavar="SCENARIO.toml",
                   help="take the problem and the [simulation] table from the scenario")
    p.add_argument("--sources", metavar="A,B", default=None,
                   help="error sources, comma-separated (default: placement, tool_point, "
                        "compliance, and station_frame with several [[tracker]]; link_sag, "
                        "joint_periodic, gravity_backlash and thermal_scale draw errors no "
                        "model has; robocal.simulation.sources)")
    p.add_argument("--repeats", type=positive_int, default=None, metavar="N",
                   help="measurements of every target per experiment (default 1)")
    p.add_argument("--seed", type=int, default=None, help="seed of every draw (default: the "
                   "[simulation] seed, else the plan's)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="write DIR/simulation.json and DIR/simulation.png")
    p.add_argument("-j", "--jobs", type=_jobs, default=1, metavar="N",
                   help="run the trials in N processes (same result)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run the trials on this Dask scheduler (robocal[dask]; same result)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)
    return p


__all__ = ["add_parser", "cmd_simulate", "trial_executor"]
