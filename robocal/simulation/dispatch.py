"""Where the trials of :func:`~robocal.simulation.simulate` run: here, on an executor, on Dask.

The trials are cut into chunks of consecutive trial numbers (:func:`chunk_size`), one executor
task each; every trial is seeded by ``(seed, trial)`` and the results are put back in trial
order, so neither the chunking nor the place or order the tasks run in changes a bit of the
result.

* ``executor=None``: the chunks run here, one after the other (the chunks only pace the
  progress report).
* a Dask ``distributed.Client`` (``robocal simulate --scheduler``): the
  :class:`~robocal.simulation.trial.TrialSetup` (robot, models, experiments, test poses: some
  tens of kB) is scattered once to every worker and each task names it; a worker runs BLAS on
  one thread (:func:`~robocal.simulation.trial.run_trials_on_worker`).
* any other ``concurrent.futures`` executor (a process pool, ``client.get_executor()``): the
  setup travels with each task, one per chunk (never one per trial).

Chunks that travel are long enough (:data:`MIN_TASK_SECONDS` by the estimate of
:mod:`.budget`) that a task's overhead (a few ms on a cluster) stays small, and there are
:data:`TASKS_PER_WORKER` per worker, and at least :data:`PROGRESS_TASKS`, when the trials allow.
"""

from __future__ import annotations

import math

MIN_TASK_SECONDS = 0.5
"""Shortest estimated task (s) when tasks go to an executor."""
TASKS_PER_WORKER = 4
"""Tasks per worker (load balance: workers differ in speed)."""
PROGRESS_TASKS = 64
"""Tasks at least, when the trials allow (the progress report's steps)."""


def is_dask_client(executor) -> bool:
    """True for a ``distributed.Client`` (it scatters; executors do not)."""
    return all(callable(getattr(executor, a, None)) for a in ("scatter", "submit", "nthreads"))


def executor_workers(executor) -> int | None:
    """The workers of an executor (a Dask client's threads over all workers); None: here."""
    if executor is None:
        return None
    if is_dask_client(executor):
        return max(1, sum(executor.nthreads().values()))
    return max(1, int(getattr(executor, "_max_workers", 2) or 2))


def chunk_size(budget, workers: int | None) -> int:
    """Trials per task for ``workers`` (None: the trials run here); ``budget`` is the run's
    :class:`~robocal.simulation.budget.SimulationBudget`."""
    n = budget.trials
    size = math.ceil(n / max(PROGRESS_TASKS, TASKS_PER_WORKER * (workers or 1)))
    if workers is not None:
        size = max(size, math.ceil(MIN_TASK_SECONDS / max(budget.seconds_per_trial, 1e-6)))
    return max(1, min(size, n))


def run_chunks(setup, chunks, executor=None, report=None) -> list:
    """The :class:`~robocal.simulation.trial.TrialResult` of every trial of ``chunks`` (lists of
    trial numbers), in chunk order; ``report(done, total)`` after each finished chunk."""
    from .trial import run_trials

    report = report or (lambda done, total: None)
    total = sum(len(c) for c in chunks)
    done = 0
    report(0, total)
    if executor is None:
        out = []
        for chunk in chunks:
            out += run_trials(setup, chunk)
            done += len(chunk)
            report(done, total)
        return out
    if is_dask_client(executor):
        from distributed import as_completed

        from .trial import run_trials_on_worker

        remote = executor.scatter(setup, broadcast=True, hash=False)
        futures = [executor.submit(run_trials_on_worker, remote, list(c), pure=False)
                   for c in chunks]

        def cancel():
            executor.cancel(futures + [remote])
    else:
        from concurrent.futures import as_completed

        futures = [executor.submit(run_trials, setup, list(c)) for c in chunks]

        def cancel():
            for fut in futures:
                fut.cancel()
    index = {id(fut): k for k, fut in enumerate(futures)}
    parts: list = [None] * len(chunks)
    try:
        for fut in as_completed(futures):
            k = index[id(fut)]
            parts[k] = fut.result()
            done += len(chunks[k])
            report(done, total)
    finally:
        cancel()
    return [r for part in parts for r in part]


__all__ = ["MIN_TASK_SECONDS", "PROGRESS_TASKS", "TASKS_PER_WORKER", "chunk_size",
           "executor_workers", "is_dask_client", "run_chunks"]
