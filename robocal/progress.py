"""Progress of a planning run: what the planner reports, and one tqdm bar per stage on stderr.

What a ``progress`` callable of :func:`robocal.plan_experiments` receives:

* ``progress(stage, done, total)`` at the stage boundaries, as before this module counted work
  inside the stages: ``("bound", 0, 1)`` and ``("bound", 1, 1)`` around the relaxation bound,
  ``("exchange", k, K)`` after each of the K exchange starts, ``("refine", 0, 1)`` and
  ``("refine", 1, 1)`` around the refinement. A callable of three arguments gets only these.
* A callable that takes a fourth argument (``def progress(stage, done, total, work=None)``, or
  ``*args``) gets every report with it: None at the stage boundaries above and when a stage
  begins (``("exchange", 0, K, None)``, ``("exact", 0, 1, None)``), and a :class:`Work` inside a
  stage (``done`` and ``total`` are then the stage's last boundary values, e.g. the starts
  finished), at most every :data:`MIN_INTERVAL` seconds:

  ========== ============================================================================
  stage      ``work``
  ========== ============================================================================
  pool       configuration: feasible configurations found of those wanted, after each block
             of the Sobol draw is checked against the constraints (collision checks are the
             pool's slow part; a pool without constraints is built in one step)
  bound      iteration: iterations run of the cap ``bound_iterations`` (``upper``: the bound
             usually stops sooner, at its tolerance)
  exchange   position: position j of m in sweep s (``within="sweep s"``) of the running start
             (``done`` + 1 of ``total``); the number of sweeps is not known before they run
             (at most ``max_sweeps``; a start with a surrogate counts its sweeps anew)
  exact      subset: subsets enumerated of all C(N, m), after each batch; or, by branch and
             bound, node: nodes bounded of the cap ``BRANCH_MAX_NODES`` (``upper``; ``within``:
             the completions enumerated of their cap, the search stops at either)
  refine     iteration: SLSQP iterations of the cap (``upper``); on large designs refined one
             experiment at a time, experiment i of m per pass (``upper``: 2 passes at most)
  ========== ============================================================================

The scenario's loading reports too (:func:`robocal.scenario.load_scenario` with a ``progress``):
``("path", 0, K, None)`` when the IK of its K test paths begins, ``("path", k, K)`` after each
(every callable), and between them work ``node``: the nodes of the running path solved of all
its nodes (:func:`robocal.ik.follow_path`). Just before, a ``progress`` with an ``expect(stage,
seconds)`` method (as :class:`StageProgress`) gets the IK's estimate
(:func:`robocal.planning.budget.check_path_budget`), shown beside the bar.

The counts come from the loops themselves through :func:`tick`, which does nothing unless the
planner installed a :class:`Reporter` (:func:`reporting`, a context variable of the planner's
thread); it reads a clock and returns on most calls (0.3 microseconds measured, against 0.3 ms
or more per position or iteration) and changes no arithmetic. Starts run on an ``executor``
(another process or thread) report only when they finish. :func:`begin` and :func:`boundary`
report a stage's beginning and boundaries the same way, from code that has no reporter in hand.

:class:`StageProgress` draws them on a terminal: the bar of the running stage shows the count
and its fraction where the total is known (``140/3000 iterations, at most``: a cap; the exchange's
``2/4 starts, start 3: sweep 2, position 12/30``), the seconds spent and the estimate of
:mod:`robocal.planning.budget` (``3 s of ~5 s est.``: wall-clock seconds against an estimate
of one thread's CPU time, which a loaded machine exceeds); a heartbeat thread
refreshes it every half second between reports. Nothing is drawn when stderr is not a
terminal, so logs and pipes stay clean.
"""

from __future__ import annotations

import contextlib
import contextvars
import inspect
import shutil
import sys
import threading
import time
from dataclasses import dataclass

STAGES = ("pool", "bound", "exchange", "refine")
UNITS = {"pool": "pool", "bound": "bound", "exchange": "starts", "exact": "search",
         "refine": "step", "path": "paths"}
BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} {unit}{postfix}"
"""A stage's bar: the count and its unit, then what it is and the seconds (no rate)."""
MIN_INTERVAL = 0.1
"""Seconds between two in-stage reports at least (at most 10 a second)."""


@dataclass(frozen=True)
class Work:
    """Work done inside a stage.

    Attributes:
        unit: what is counted ("configuration", "iteration", "position", "experiment").
        done: units done.
        total: units in all, or None if not known.
        upper: ``total`` is a cap the work may stop short of (iterations of an optimiser).
        within: the enclosing loops, for people ("start 1 of 2, sweep 3"), or "".
    """

    unit: str
    done: int
    total: int | None = None
    upper: bool = False
    within: str = ""

    def describe(self) -> str:
        """``"start 1 of 2, sweep 3, position 12/30"``, ``"iteration 140 of <= 3000"``."""
        if self.total is None:
            count = f"{self.unit} {self.done}"
        elif self.upper:
            count = f"{self.unit} {self.done} of <= {self.total}"
        else:
            count = f"{self.unit} {self.done}/{self.total}"
        return f"{self.within}, {count}" if self.within else count


def _takes_work(progress) -> bool:
    """Whether ``progress`` accepts a fourth positional argument."""
    try:
        inspect.signature(progress).bind("stage", 0, 1, None)
    except (TypeError, ValueError):
        return False
    return True


class Reporter:
    """The planner's side of a ``progress`` callable: stage boundaries always, :class:`Work`
    to a callable that takes it at most every :data:`MIN_INTERVAL` seconds.

    Args:
        progress: the caller's ``progress(stage, done, total[, work])``, or None.
    """

    def __init__(self, progress=None):
        self.progress = progress
        self.takes_work = progress is not None and _takes_work(progress)
        self.stage: tuple[str, int, int] = ("pool", 0, 1)
        self._last = -float("inf")

    def __call__(self, stage: str, done: int, total: int) -> None:
        """A stage boundary (every callable gets it)."""
        self.stage = (stage, done, total)
        if self.takes_work:
            self.progress(stage, done, total, None)
        elif self.progress is not None:
            self.progress(stage, done, total)

    def begin(self, stage: str, done: int, total: int) -> None:
        """A stage begins (only a callable that takes work hears of it)."""
        self.stage = (stage, done, total)
        if self.takes_work:
            self.progress(stage, done, total, None)

    def expect(self, stage: str, seconds: float) -> None:
        """The estimated seconds of a stage the caller's bars did not know (the test paths' IK),
        for a ``progress`` that shows estimates (:meth:`StageProgress.expect`)."""
        show = getattr(self.progress, "expect", None)
        if callable(show):
            show(stage, seconds)

    def tick(self, unit: str, done: int, total: int | None = None, upper: bool = False,
             within: str = "") -> None:
        """Work inside the running stage; dropped if the last one was under MIN_INTERVAL ago."""
        if not self.takes_work:
            return
        now = time.monotonic()
        if now - self._last < MIN_INTERVAL:
            return
        self._last = now
        self.progress(*self.stage, Work(unit, int(done), total, upper, within))


_REPORTER: contextvars.ContextVar[Reporter | None] = contextvars.ContextVar(
    "robocal_progress_reporter", default=None)


@contextlib.contextmanager
def reporting(reporter: Reporter):
    """Install ``reporter`` for the :func:`tick` calls of this thread's loops inside the block."""
    token = _REPORTER.set(reporter)
    try:
        yield reporter
    finally:
        _REPORTER.reset(token)


def tick(unit: str, done: int, total: int | None = None, upper: bool = False,
         within: str = "") -> None:
    """Report work inside the running stage (:meth:`Reporter.tick`); nothing without one."""
    reporter = _REPORTER.get()
    if reporter is not None:
        reporter.tick(unit, done, total, upper, within)


def begin(stage: str, done: int, total: int) -> None:
    """A stage begins (:meth:`Reporter.begin`); nothing without a reporter."""
    reporter = _REPORTER.get()
    if reporter is not None:
        reporter.begin(stage, done, total)


def expect(stage: str, seconds: float) -> None:
    """A stage's estimated seconds (:meth:`Reporter.expect`); nothing without a reporter."""
    reporter = _REPORTER.get()
    if reporter is not None:
        reporter.expect(stage, seconds)


def boundary(stage: str, done: int, total: int) -> None:
    """A stage boundary (:meth:`Reporter.__call__`); nothing without a reporter."""
    reporter = _REPORTER.get()
    if reporter is not None:
        reporter(stage, done, total)


def _where(stage: str, bar, work: Work | None) -> str:
    """What the bar's count does not say: the running start of the exchange and its sweep and
    position, that an iteration count is a cap, or a count whose total is not known."""
    if work is None:
        return ""
    if stage == "exchange":  # the bar counts starts
        return f"start {min(int(bar.n) + 1, int(bar.total or 1))}: {work.describe()}; "
    if work.total is None:
        return f"{work.describe()}; "
    return (f"{work.within}, " if work.within else "") + ("at most; " if work.upper else "")


class StageProgress:
    """A ``progress(stage, done, total, work=None)`` callable drawing one bar per stage.

    Args:
        stage_seconds: estimated seconds per stage (:class:`~robocal.planning.budget.Budget`).
        enabled: draw at all (the CLI's ``-q`` turns it off).
        stream: where to draw (default stderr; nothing unless it is a terminal).
        first: the stage whose bar is drawn before the first report (the planner's pool), or
            None (none until a report).
    """

    def __init__(self, stage_seconds: dict | None = None, enabled: bool = True, stream=None,
                 first: str | None = "pool"):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = bool(enabled) and isatty()
        self.estimates = dict(stage_seconds or {})
        self.bars: dict = {}
        self.work: dict[str, Work] = {}
        self.active: tuple[str, float] | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        if self.enabled:
            if first is not None:  # the planner's first report comes after the pool is built
                self._start(first, 1)
            self._thread = threading.Thread(target=self._beat, daemon=True)
            self._thread.start()

    def expect(self, stage: str, seconds: float) -> None:
        """Show ``seconds`` as the estimate of ``stage`` (one thread's CPU time, as the others)."""
        with self._lock:
            self.estimates[stage] = float(seconds)

    def _start(self, stage: str, total: int):
        from tqdm import tqdm

        size = shutil.get_terminal_size()  # 0 x 0 on a pseudo-terminal without a size
        bar = tqdm(total=total, desc=f"{stage:>9}", unit=UNITS.get(stage, "it"), leave=False,
                   file=self.stream, ncols=size.columns or 100, nrows=size.lines or 24,
                   bar_format=BAR_FORMAT)
        self.bars[stage] = bar
        self.active = (stage, time.monotonic())
        return bar

    def __call__(self, stage: str, done: int, total: int, work: Work | None = None) -> None:
        if not self.enabled:
            return
        with self._lock:
            for name in [name for name in self.bars if name != stage]:  # earlier stages are over
                self.bars.pop(name).close()  # (an open bar would push the next one down a line)
            bar = self.bars.get(stage) or self._start(stage, total)
            if not self.active or self.active[0] != stage:
                self.active = (stage, time.monotonic())
            if work is not None:
                self.work[stage] = work
            elif done >= total:
                self.work.pop(stage, None)
            if work is not None and work.total and stage != "exchange":
                bar.total, bar.n, bar.unit = work.total, work.done, f"{work.unit}s"  # real fraction
            else:
                bar.total, bar.n, bar.unit = total, done, UNITS.get(stage, "it")
            self._postfix(bar, stage)
            bar.refresh()
            if done >= total and work is None:  # finished: no more heartbeat for it
                self.active = None

    def _postfix(self, bar, stage: str) -> None:
        spent = time.monotonic() - self.active[1] if self.active else 0.0
        est = self.estimates.get(stage)
        work = self.work.get(stage)
        text = f"{spent:.0f} s" + (f" of ~{est:.0f} s est." if est and est >= 1 else "")
        bar.set_postfix_str(_where(stage, bar, work) + text, refresh=False)

    def _beat(self) -> None:
        while not self._stop.wait(0.5):
            with self._lock:
                if self.active and self.active[0] in self.bars:
                    bar = self.bars[self.active[0]]
                    self._postfix(bar, self.active[0])
                    bar.refresh()

    def close(self) -> None:
        """Stop the heartbeat and remove the bars."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1)
        with self._lock:
            for bar in self.bars.values():
                bar.close()
            self.bars.clear()


__all__ = ["MIN_INTERVAL", "STAGES", "Reporter", "StageProgress", "Work", "begin", "boundary",
           "expect", "reporting", "tick"]
