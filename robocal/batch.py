"""Many plans at once, on this machine or a Dask cluster: ``robocal batch`` and ``--scheduler``.

``robocal batch scenarios/*.toml [-o DIR] [-j N | --scheduler tcp://HOST:8786]`` plans every
scenario and writes ``DIR/<name>.plan.json`` (default: next to each scenario). With a scheduler
each scenario is one task on the cluster (Dask distributed, optional extra ``robocal[dask]``):
the scenario is read here and sent to a worker (robot, model and test poses travel with it, so
workers need robocal installed, not the files), the worker returns the plan file's text and it
is written here, atomically. ``robocal plan --scheduler ...`` runs the starts of one plan on the
cluster instead (``client.get_executor()``, the API's ``executor=`` argument), and
``robocal simulate --scheduler ...`` the trials of a virtual calibration
(:mod:`robocal.simulation.dispatch`). Plans are the same bytes as local runs: every start is
seeded, the candidate blocks are fixed.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

from .errors import RobocalError

INSTALL_HINT = "pip install 'robocal[dask]'"
CONNECT_TIMEOUT = 20.0
"""Seconds to wait for the scheduler before giving up (``dask_client``'s default)."""


def dask_client(scheduler: str, timeout: float | None = None):
    """A ``distributed.Client`` connected to ``scheduler`` (``tcp://HOST:8786``), waiting at most
    ``timeout`` s (default :data:`CONNECT_TIMEOUT`).

    Raises:
        RobocalError: Dask distributed is not installed, or the scheduler does not answer.
    """
    timeout = CONNECT_TIMEOUT if timeout is None else float(timeout)
    try:
        from distributed import Client
    except ImportError as err:
        raise RobocalError(f"--scheduler needs Dask distributed, which is not installed: "
                           f"{INSTALL_HINT}") from err
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as err:
        raise RobocalError(f"cannot reach the Dask scheduler at {scheduler!r} ({err}); start one "
                           "with 'dask scheduler' and workers with 'dask worker "
                           f"{scheduler}'") from err


@contextlib.contextmanager
def dask_session(scheduler: str, timeout: float | None = None):
    """:func:`dask_client` as a context: the client, closed on leaving."""
    client = dask_client(scheduler, timeout)
    try:
        yield client
    finally:
        client.close()


@contextlib.contextmanager
def plan_executor(jobs: int = 1, scheduler: str | None = None, timeout: float | None = None):
    """``(executor, workers)`` for :func:`robocal.plan_experiments`: the cluster's executor for
    the starts with a scheduler (reached within ``timeout`` s, :func:`dask_client`); with
    ``jobs > 1`` a process pool for the starts after the first and ``jobs`` threads over
    candidate blocks in the stages run here (the bound, the first start); else (None, 1)."""
    if scheduler:
        with dask_session(scheduler, timeout) as client:
            yield client.get_executor(), max(1, jobs)
    else:
        with process_pool(jobs) as executor:
            if executor is not None:  # a fork pool starts every worker at its first task:
                executor.submit(int)  # now, before the planner's block threads exist
            yield executor, max(1, jobs)


@contextlib.contextmanager
def process_pool(jobs: int):
    """A pool of ``jobs`` processes with one BLAS thread each (None for ``jobs <= 1``), shut down
    without waiting for work left when the block ends (an interrupt)."""
    if jobs <= 1:
        yield None
        return
    from concurrent.futures import ProcessPoolExecutor

    from .cli import _one_blas_thread

    executor = ProcessPoolExecutor(max_workers=jobs, initializer=_one_blas_thread)
    try:
        yield executor
    finally:
        executor.shutdown(wait=False, cancel_futures=True)


def plan_text(scenario) -> tuple[str, float, float]:
    """Plan a loaded scenario here; the plan file's text, its max RMS error (m) and seconds."""
    from .plan_file import dumps_plan, plan_to_dict
    from .planning.planner import plan_experiments

    t = time.perf_counter()
    plan = plan_experiments(scenario.problem, scenario.options, candidates=scenario.candidates)
    text = dumps_plan(plan_to_dict(plan, scenario.robot_source))
    return text, float(plan.evaluation.max_rms_error), time.perf_counter() - t


def plan_text_on_worker(scenario) -> tuple[str, float, float]:
    """:func:`plan_text` on a Dask worker: BLAS on one thread for the whole worker first.

    Workers may be threads of one process (``LocalCluster(processes=False)``); the planner's own
    ``threadpool_limits`` context is process-wide, so two plans leaving their contexts at
    different times could let the other one run on a multi-threaded BLAS and round differently.
    """
    from .cli import _one_blas_thread

    _one_blas_thread()
    return plan_text(scenario)


def run_batch(paths, output: str | Path | None = None, scheduler: str | None = None,
              jobs: int = 1, echo=print) -> list[Path]:
    """Plan every scenario file of ``paths``; returns the plan files written."""
    from .files import write_atomic
    from .plan_output import plan_output
    from .scenario import load_scenario

    if not paths:
        raise RobocalError("robocal batch needs at least one scenario file")
    folder = None if output is None else Path(output)
    if folder is not None and not folder.is_dir():
        raise RobocalError(f"-o {folder}: not a folder (create it first)")
    scenarios, outs = [], []
    for p in paths:
        path = Path(p)
        scenario = load_scenario(path)
        out = plan_output(scenario, None if folder is None
                          else str(folder / f"{path.stem}.plan.json"))
        if out in outs:
            raise RobocalError(f"two scenarios named {path.stem!r} would both write {out}")
        scenarios.append(scenario)
        outs.append(out)
    if scheduler:
        with dask_session(scheduler) as client:
            futures = client.map(plan_text_on_worker, scenarios, key=[f"robocal-plan-{o.stem}-{k}"
                                                            for k, o in enumerate(outs)])
            results = client.gather(futures)
    elif jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        from .cli import _one_blas_thread

        with ProcessPoolExecutor(max_workers=jobs, initializer=_one_blas_thread) as pool:
            results = list(pool.map(plan_text, scenarios))
    else:
        results = [plan_text(s) for s in scenarios]
    for out, (text, rms, seconds) in zip(outs, results):
        write_atomic(out, text)
        echo(f"{out}: max RMS error {rms * 1e3:.4f} mm ({seconds:.1f} s)")
    return outs


def cmd_batch(args) -> int:
    run_batch(args.scenarios, args.output, args.scheduler, args.jobs)
    return 0


def add_parser(subparsers) -> None:
    """``robocal batch``."""
    from .cli_types import jobs as _jobs

    p = subparsers.add_parser("batch", help="plan many scenarios (here or on a Dask cluster)")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.toml")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="folder of the plan files (default: next to each scenario)")
    p.add_argument("-j", "--jobs", type=_jobs, default=1, metavar="N",
                   help="plan N scenarios at once in processes")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run each scenario as a task on this Dask scheduler (robocal[dask])")
    p.set_defaults(func=cmd_batch)


__all__ = ["CONNECT_TIMEOUT", "add_parser", "cmd_batch", "dask_client", "dask_session",
           "plan_executor", "plan_text", "run_batch"]
