"""Candidate blocks on several threads: the in-stage parallelism of ``-j N``.

The pool is split into fixed blocks [a, b) whose boundaries do not depend on the number of
workers, and each block's numbers are computed by the same operations: results are identical
for any ``workers``. numpy and the BLAS release the GIL in the products that dominate, so threads
share one copy of the pool (no pickling). The calling thread works too: it and ``workers - 1``
helpers take the next block not yet taken, and the call returns as soon as every block is done,
without waiting for a helper that never got a core (a map of the bound or of the screened
exchange is a few ms; handing each block to the pool and waiting for it lost the second core to
hand-offs, and on a loaded machine to the helper's wait for a core). :func:`aside` runs one
independent computation on a helper meanwhile (the bound's test-pose values beside its
quadratic forms). One shared pool of helpers per worker count.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_POOLS: dict[int, ThreadPoolExecutor] = {}
_LOCK = threading.Lock()


def _executor(workers: int) -> ThreadPoolExecutor:
    """The ``workers - 1`` helper threads that work beside the calling thread."""
    with _LOCK:
        if workers not in _POOLS:
            _POOLS[workers] = ThreadPoolExecutor(max_workers=workers - 1,
                                                 thread_name_prefix="robocal-block")
        return _POOLS[workers]


def _helpers_free(workers: int) -> bool:
    """Whether this thread may hand work to helpers (a helper's own work stays on it)."""
    return workers > 1 and "robocal-block" not in threading.current_thread().name


class Aside:
    """``fn(*args)`` on a helper thread while the caller goes on (:func:`aside`)."""

    def __init__(self, workers: int, fn, *args):
        self.fn, self.args = fn, args
        self.future = _executor(workers).submit(fn, *args) if _helpers_free(workers) else None

    def result(self):
        """fn's value: from the helper, or computed here if no helper had started it."""
        if self.future is None or self.future.cancel():
            return self.fn(*self.args)
        return self.future.result()


def aside(workers: int, fn, *args) -> Aside:
    """Start ``fn(*args)`` beside the caller (on a helper with ``workers > 1``; else it runs
    when its result is asked for): the same value either way, queued before any later map's
    help, so that a helper that finishes it joins the map's blocks."""
    return Aside(workers, fn, *args)


class _Blocks:
    """The blocks of one map, taken in turn by the threads that run :meth:`work`."""

    def __init__(self, fn, bounds):
        self.fn, self.bounds = fn, bounds
        self.parts: list = [None] * len(bounds)
        self.taken = self.finished = 0
        self.error: BaseException | None = None
        self.lock = threading.Lock()
        self.all_done = threading.Event()

    def work(self) -> None:
        while True:
            with self.lock:
                i = self.taken
                if i >= len(self.bounds) or self.error is not None:
                    return
                self.taken += 1
            try:
                self.parts[i] = self.fn(*self.bounds[i])
            except BaseException as err:  # noqa: BLE001 (re-raised by the caller)
                with self.lock:
                    self.error = err
            with self.lock:
                self.finished += 1
                if self.finished == self.taken and (self.taken == len(self.bounds)
                                                    or self.error is not None):
                    self.all_done.set()


def map_blocks(fn, n: int, block: int, workers: int = 1):
    """``fn(a, b)`` -> tuple of arrays for each block of ``block`` items out of n; returns the
    tuple of their concatenations along axis 0 (or one array if fn returns an array).

    With ``workers > 1`` the calling thread and ``workers - 1`` helper threads take the blocks
    in turn (a block is computed the same way by any thread; a helper's map runs serially)."""
    bounds = [(a, min(a + block, n)) for a in range(0, n, block)]
    if len(bounds) > 1 and _helpers_free(workers):
        blocks = _Blocks(fn, bounds)
        pool = _executor(workers)
        for _ in range(min(workers, len(bounds)) - 1):
            pool.submit(blocks.work)
        blocks.work()
        blocks.all_done.wait()
        if blocks.error is not None:
            raise blocks.error
        parts = blocks.parts
    else:
        parts = [fn(a, b) for a, b in bounds]
    if isinstance(parts[0], np.ndarray):
        return np.concatenate(parts, axis=0)
    return tuple(np.concatenate([p[k] for p in parts], axis=0) for k in range(len(parts[0])))
