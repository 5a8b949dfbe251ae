"""Shared fixtures: robots loaded once per test session, and the command line run in-process."""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import sys
import warnings
from pathlib import Path

import pytest

from robocal._cpus import cap_blas_threads

# One BLAS thread for the suite and the processes it starts (before numpy loads): its matrices are
# small, and a CI machine may report far more cores than it grants (robocal._cpus).
cap_blas_threads(1)
if "numpy" in sys.modules:  # a plugin loaded numpy first: limit its pools now
    from threadpoolctl import threadpool_limits

    _BLAS_LIMIT = threadpool_limits(limits=1, user_api="blas")
from problems import launcher_restored  # noqa: E402

import robocal  # noqa: E402
from robocal import _launch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
# the warning filters of a fresh ``python -m robocal`` process (Python's defaults, no -W option)
_FRESH_FILTERS = [("default", None, DeprecationWarning, "__main__", 0),
                  ("ignore", None, DeprecationWarning, None, 0),
                  ("ignore", None, PendingDeprecationWarning, None, 0),
                  ("ignore", None, ImportWarning, None, 0),
                  ("ignore", None, ResourceWarning, None, 0)]


def digest(paths) -> dict:
    """{path: SHA-256 of its bytes} of the paths that are files."""
    return {str(p): hashlib.sha256(Path(p).read_bytes()).hexdigest()
            for p in paths if Path(p).is_file()}


def _show_on_stderr(message, category, filename, lineno, file=None, line=None):
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def run_robocal(args, inputs=(), cwd=ROOT) -> tuple[int, str, str]:
    """``robocal ARGS`` run in this process through the console entry point
    (:func:`robocal._launch.main`, as ``python -m robocal`` runs it), from folder ``cwd``.

    Returns (exit status, stdout, stderr) and asserts what every command line run must keep: an
    exit status of 0, 1, 2 or 130, no traceback on stderr, and the ``inputs`` files byte for byte
    as they were. Warnings reach stderr as they would in a fresh process; the caller's signal
    handlers and working folder are restored afterwards.
    """
    argv = [str(a) for a in args]
    before = digest(inputs)
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with launcher_restored(), warnings.catch_warnings(), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            warnings.filters[:] = _FRESH_FILTERS
            warnings.showwarning = _show_on_stderr
            status = _launch.main(argv)
    finally:
        os.chdir(here)
    out, err = out.getvalue(), err.getvalue()
    assert status in (0, 1, 2, 130), (argv, status, err)
    assert "Traceback" not in err, (argv, err)
    assert digest(inputs) == before, f"{argv}: an input file changed"
    return status, out, err


@pytest.fixture(scope="session")
def cli():
    """``cli(args, inputs=(), cwd=ROOT) -> (status, stdout, stderr)``: see :func:`run_robocal`."""
    return run_robocal


@pytest.fixture(scope="session")
def planar():
    """The reference paper's 2-link planar arm."""
    return robocal.load_robot("planar2r")


@pytest.fixture(scope="session")
def ur10():
    """Universal Robots UR10 from example-robot-data, tool0 flange."""
    return robocal.load_robot("ur10")
